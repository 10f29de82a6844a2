// `parallax slam --dataset DIR --out DIR` / `parallax slam --scenario FILE [--agent NAME] --out DIR`:
// the robot's inverse-depth EKF on a monocular sequence (a TUM or EuRoC folder, or a robot of a synthetic
// scenario rendered on the fly), without DDS. Writes the SLAM output folder of docs/run_folder.md.
//
// Scale: a scenario robot with a `known_target` starts from it (its world points, with their
// pixels in the first frame projected from the first true pose, enter the state as XYZ features
// with tiny covariance; the first camera pose is the true one, i.e. the target defines the world
// frame). Otherwise (datasets, --no-known-target) the first camera is the world origin and
// the scale is arbitrary: evaluate with Sim(3) alignment (`parallax eval`).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/config/ekf_config.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/open_source.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/slam/known_points.hpp"
#include "parallax/slam/mono_slam.hpp"
#include "parallax/slam/recorder.hpp"

namespace parallax::cli {
namespace {

namespace fs = std::filesystem;

struct SlamArgs {
  std::string dataset;
  std::string scenario;
  std::string agent;
  std::string out;
  std::string config;
  int frames = -1;
  bool no_known_target = false;
};

/// Progress on stderr: redrawn in place on a terminal, a plain line every 2 s otherwise.
class Progress {
 public:
  explicit Progress(std::int64_t total) : total_(total), tty_(::isatty(::fileno(stderr)) == 1) {}
  void update(std::int64_t frame, int features, double ms, bool force = false) {
    ++since_;
    ms_sum_ += ms;
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last_).count();
    if (!force && dt < (tty_ ? 0.2 : 2.0)) return;
    const double fps = dt > 0 ? since_ / dt : 0.0;
    const double mean_ms = since_ > 0 ? ms_sum_ / since_ : 0.0;
    char bar[32] = {0};
    const int width = 24;
    const int fill = total_ > 0 ? static_cast<int>(width * std::min<double>(1.0, (frame + 1.0) / total_)) : 0;
    for (int i = 0; i < width; ++i) bar[i] = i < fill ? '#' : '.';
    const std::string of = total_ > 0 ? "/" + std::to_string(total_) : "";
    if (tty_) {
      std::fprintf(stderr, "\r\033[2K[%s] frame %lld%s  %.1f fps  %.2f ms/frame (EKF)  %d features", bar,
                   static_cast<long long>(frame + 1), of.c_str(), fps, mean_ms, features);
    } else {
      std::fprintf(stderr, "slam: frame %lld%s  %.1f fps  %.2f ms/frame (EKF)  %d features\n",
                   static_cast<long long>(frame + 1), of.c_str(), fps, mean_ms, features);
    }
    std::fflush(stderr);
    last_ = now;
    since_ = 0;
    ms_sum_ = 0;
  }
  void done() {
    if (tty_) std::fprintf(stderr, "\n");
  }

 private:
  std::int64_t total_;
  bool tty_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  int since_ = 0;
  double ms_sum_ = 0;
};

int run_slam(const SlamArgs& a) {
  if (a.dataset.empty() == a.scenario.empty())
    throw ConfigError("parallax slam", "give exactly one of --dataset or --scenario");
  if (a.frames == 0 || a.frames < -1)
    throw ConfigError("--frames", "must be > 0 (got " + std::to_string(a.frames) + ")");
  std::unique_ptr<dataset::FrameSource> source;
  std::unique_ptr<config::ScenarioFile> scenario;
  ekf::EkfOptions options;
  std::vector<Vec3> target_w;
  std::string agent_name = "robot";
  if (!a.dataset.empty()) {
    if (!fs::is_directory(a.dataset)) throw ConfigError(a.dataset, "dataset folder does not exist");
    source = dataset::open_dataset_folder(a.dataset);
    agent_name = fs::path(a.dataset).filename().string();
  } else {
    scenario = std::make_unique<config::ScenarioFile>(config::load_scenario(a.scenario));
    int idx = -1;
    if (!a.agent.empty()) {
      idx = scenario->require_agent(a.agent);
    } else {
      for (std::size_t i = 0; i < scenario->scenario.agents.size(); ++i) {
        if (scenario->scenario.agents[i].role == AgentRole::kRobot) {
          idx = static_cast<int>(i);
          break;
        }
      }
      if (idx < 0) throw ConfigError(a.scenario, "the scenario has no robot agent");
    }
    const auto& spec = scenario->scenario.agents[idx];
    if (spec.role != AgentRole::kRobot) {
      throw ConfigError(a.scenario, "agent '" + spec.name + "' is not a robot");
    }
    agent_name = spec.name;
    options.frame_rate_hz = spec.frame_rate_hz;
    const auto& ao = scenario->options[idx];
    if (a.config.empty() && !ao.ekf_config.empty()) options = config::load_ekf_config(ao.ekf_config.string());
    if (!a.no_known_target) target_w = ao.known_target.points_w;
    source = std::make_unique<dataset::SyntheticSource>(*scenario, idx, nullptr, a.frames);
  }
  if (!a.config.empty()) options = config::load_ekf_config(a.config);
  log().info("slam: {}", source->describe());
  log().info("slam: effective EKF options:\n{}", config::ekf_config_text(options));

  slam::SlamRecorder recorder(a.out);
  std::unique_ptr<slam::MonoSlam> slam;
  const auto& intrinsics = source->camera().intrinsics;
  const geometry::Camera cam(intrinsics);
  const std::int64_t total =
      a.frames > 0 ? std::min<std::int64_t>(a.frames, source->size().value_or(a.frames)) : source->size().value_or(-1);
  Progress progress(total);
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t n = 0, skipped = 0;
  auto on_skip = [](const std::string& why) { log().warn("skipped a frame: {}", why); };
  while (auto f = dataset::next_readable(*source, &skipped, on_skip)) {
    if (a.frames > 0 && n >= a.frames) break;
    ++n;
    if (!slam) {
      geometry::SE3 T0;
      std::vector<slam::KnownPoint> known;
      if (!target_w.empty()) {
        if (!f->T_w_c) throw ConfigError(a.scenario, "known target needs the first frame's ground-truth pose");
        T0 = *f->T_w_c;
        known = slam::known_points_in_view(cam, T0, target_w, options);
        log().info("slam: known target: {} of {} points in the first frame", known.size(), target_w.size());
      }
      slam = std::make_unique<slam::MonoSlam>(intrinsics, options, T0, known);
    }
    const slam::FrameStats st = slam->process_frame(f->stamp, f->gray);
    recorder.on_frame(*slam, st, f->T_w_c, f->depth);
    if (st.accepted) progress.update(st.frame, st.predicted, st.time_ms);
  }
  progress.done();
  if (!slam)
    throw ConfigError(
        a.dataset.empty() ? a.scenario : a.dataset,
        skipped > 0 ? "no frame could be read (" + std::to_string(skipped) + " unreadable)" : "no frames");
  slam::RunSummary summary;
  summary.agent = agent_name;
  summary.mode = "solo";
  summary.duration_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  recorder.write(*slam, summary, {{"frames_skipped", skipped}});
  const auto& k = slam->counters();
  if (skipped > 0) log().warn("slam: {} unreadable frames skipped", skipped);
  log().info("slam: {} frames ({} rejected), {} landmarks created, {} in the map, {:.1f} s → {}", k.frames_accepted,
             k.frames_rejected, k.features_created, slam->state().feature_count(), summary.duration_s, a.out);
  return kExitOk;
}

const CommandRegistrar kSlam{Command{
    "slam",
    "Inverse-depth monocular EKF SLAM on a TUM or EuRoC folder or a synthetic scenario robot; writes a SLAM output "
    "folder",
    [](CLI::App& sub) -> std::function<int()> {
      auto args = std::make_shared<SlamArgs>();
      sub.add_option("--dataset", args->dataset,
                     "dataset folder: TUM RGB-D convention (rgb.txt, rgb/, camera.pbtxt, [groundtruth.txt]) or EuRoC "
                     "MAV (mav0/cam0/data.csv, data/, sensor.yaml, [mav0/state_groundtruth_estimate0/])");
      sub.add_option("--scenario", args->scenario, "scenario file; runs on its robot rendered on the fly");
      sub.add_option("--agent", args->agent, "robot of the scenario (default: the first robot)");
      sub.add_option("--out", args->out, "output folder (trajectory.txt, map.csv, landmarks.csv, ...)")->required();
      sub.add_option("--config", args->config, "EKF options (protobuf text, idl/ekf.proto)");
      sub.add_option("--frames", args->frames, "process at most N frames");
      sub.add_flag("--no-known-target", args->no_known_target,
                   "ignore the scenario's known target (scale unobservable)");
      return [args]() { return run_slam(*args); };
    }}};

}  // namespace
}  // namespace parallax::cli
