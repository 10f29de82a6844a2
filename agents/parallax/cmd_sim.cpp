// `parallax sim --scenario FILE --out DIR [--format tum|euroc] [--depth] [--frames N] [--agent NAME]...`:
// render every camera of a scenario and write each as a dataset folder DIR/<agent-name>/:
//  * tum (default): rgb.txt, rgb/, groundtruth.txt, camera.pbtxt, [depth.txt, depth/];
//  * euroc: mav0/cam0/{data.csv, data/, sensor.yaml}, mav0/state_groundtruth_estimate0/
//    (EuRoC MAV layout; the body frame is the camera, T_BS = identity; no depth);
// and for a human reported_pose.txt — the pose its sensors report, named as its known pose in
// camera.pbtxt (docs/formats.md); a world with markers also gives DIR/markers.pbtxt, its marker
// map (idl/markers.proto).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/config/marker_map.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/euroc.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/sim/renderer.hpp"

namespace parallax::cli {
namespace {

namespace fs = std::filesystem;

struct SimArgs {
  std::string scenario;
  std::string out;
  std::string format = "tum";
  bool depth = false;
  std::string depth_format = "png16";
  int frames = -1;
  std::vector<std::string> agents;
};

/// Every frame of `src` into `writer` (a TUM or EuRoC writer), with a progress line.
template <class Writer>
std::int64_t write_all(dataset::SyntheticSource& src, Writer& writer) {
  const std::int64_t total = src.size().value_or(0);
  auto last_print = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  while (auto f = src.next()) {
    writer.write(*f);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_print > std::chrono::milliseconds(500) || writer.frames_written() == total) {
      std::fprintf(stderr, "\r[%s] %lld/%lld frames", src.agent().name.c_str(),
                   static_cast<long long>(writer.frames_written()), static_cast<long long>(total));
      std::fflush(stderr);
      last_print = now;
    }
  }
  writer.close();
  std::fprintf(stderr, "\n");
  return writer.frames_written();
}

int run_sim(const SimArgs& a) {
  if (a.frames == 0 || a.frames < -1)
    throw ConfigError("--frames", "must be > 0 (got " + std::to_string(a.frames) + ")");
  if (a.format == "euroc" && a.depth)
    throw ConfigError("--depth", "the EuRoC layout has no depth images (use --format tum)");
  const config::ScenarioFile s = config::load_scenario(a.scenario);
  log().info("scenario {} ('{}'): {} agents", a.scenario, s.scenario.name, s.scenario.agents.size());
  log().debug("effective scenario:\n{}", s.effective_text);

  std::vector<int> selected;
  if (a.agents.empty()) {
    for (std::size_t i = 0; i < s.scenario.agents.size(); ++i) selected.push_back(static_cast<int>(i));
  } else {
    for (const auto& name : a.agents) selected.push_back(s.require_agent(name));
  }

  const auto t0 = std::chrono::steady_clock::now();
  auto renderer = std::make_shared<const sim::Renderer>(s.scenario.world);  // textures built once
  log().info("world: {} polygons", renderer->num_polygons());

  dataset::TumDatasetWriter::Options wopt;
  wopt.write_depth = a.depth;
  wopt.depth_format = a.depth_format == "tiff" ? dataset::DepthFormat::kTiff32f : dataset::DepthFormat::kPng16;

  for (int idx : selected) {
    dataset::SyntheticSource src(s, idx, renderer, a.frames);
    const fs::path dir = fs::path(a.out) / src.agent().name;
    std::int64_t written = 0;
    if (a.format == "euroc") {
      dataset::EurocDatasetWriter::Options eopt;
      eopt.rate_hz = src.agent().frame_rate_hz;
      dataset::EurocDatasetWriter writer(dir, src.camera(), eopt);
      written = write_all(src, writer);
    } else {
      dataset::TumDatasetWriter writer(dir, src.camera(), wopt);
      written = write_all(src, writer);
    }
    log().info("{}: {} frames → {}", src.agent().name, written, dir.string());
  }
  if (!s.scenario.world.markers.empty()) {
    // The world's markers, for a human whose pose comes from them (parallax-human --marker-map).
    const fs::path map = fs::path(a.out) / "markers.pbtxt";
    write_file_atomic(map, "# Marker map of scenario '" + s.scenario.name + "' (idl/markers.proto)\n" +
                               config::marker_map_text(config::marker_map_of(s.scenario.world)));
    log().info("marker map → {}", map.string());
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log().info("done in {:.1f} s", secs);
  return kExitOk;
}

const CommandRegistrar kSim{Command{
    "sim", "Render every camera of a scenario into dataset folders OUT/<agent-name>/ (TUM RGB-D or EuRoC MAV)",
    [](CLI::App& sub) -> std::function<int()> {
      auto args = std::make_shared<SimArgs>();
      sub.add_option("--scenario", args->scenario,
                     "scenario file (idl/scenario.proto), e.g. deploy/scenarios/office.pbtxt")
          ->required();
      sub.add_option("--out", args->out, "output folder; one dataset folder per agent is written in it")->required();
      sub.add_option("--format", args->format,
                     "tum: TUM RGB-D convention; euroc: EuRoC MAV layout (mav0/cam0/, sensor.yaml; no depth)")
          ->check(CLI::IsMember({"tum", "euroc"}))
          ->capture_default_str();
      sub.add_flag("--depth", args->depth, "also write the exact depth maps (depth.txt, depth/; tum only)");
      sub.add_option("--depth-format", args->depth_format,
                     "png16: TUM 16-bit PNG, metres x 5000; tiff: 32-bit float metres (exact)")
          ->check(CLI::IsMember({"png16", "tiff"}))
          ->capture_default_str();
      sub.add_option("--frames", args->frames,
                     "write at most N frames per agent (default: the scenario's frame count)");
      sub.add_option("--agent", args->agents, "only these agents (by name; repeatable)");
      return [args]() { return run_sim(*args); };
    }}};

}  // namespace
}  // namespace parallax::cli
