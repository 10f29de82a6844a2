#include "parallax/agent/sources.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/config/ekf_config.hpp"
#include "parallax/config/marker_map.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/known_pose.hpp"
#include "parallax/dataset/open_source.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/sim/scenario.hpp"
#include "parallax/slam/known_points.hpp"

namespace parallax::agent {

namespace {

int find_agent(const config::ScenarioFile& s, AgentRole role, int id, const std::string& path) {
  std::string known;
  for (std::size_t i = 0; i < s.scenario.agents.size(); ++i) {
    const auto& a = s.scenario.agents[i];
    if (a.role != role) continue;
    if (a.id == id) return static_cast<int>(i);
    known += (known.empty() ? "" : ", ") + a.name + " (id " + std::to_string(a.id) + ")";
  }
  throw ConfigError(path, std::string("no ") + (role == AgentRole::kRobot ? "robot" : "human") + " with id " +
                              std::to_string(id) + " in the scenario" + (known.empty() ? "" : "; it has " + known));
}

}  // namespace

RobotSource open_robot_source(const CommonArgs& args, const AgentConfig& cfg) {
  RobotSource r;
  r.ekf = cfg.robot.ekf;
  const int max_frames = args.frames > 0 ? args.frames : -1;
  if (!args.scenario.empty()) {
    const auto scenario = config::load_scenario(args.scenario);
    const int idx = find_agent(scenario, AgentRole::kRobot, args.id, args.scenario);
    const auto& agent = scenario.scenario.agents[static_cast<std::size_t>(idx)];
    const auto& opts = scenario.options[static_cast<std::size_t>(idx)];
    r.name = agent.name;
    if (!opts.ekf_config.empty()) r.ekf = config::load_ekf_config(opts.ekf_config.string());
    r.ekf.frame_rate_hz = agent.frame_rate_hz;
    auto source = std::make_unique<dataset::SyntheticSource>(scenario, idx, nullptr, max_frames);
    r.T_w_c0 = sim::true_pose(agent, 0);
    if (opts.known_target.kind != config::KnownTarget::Kind::kNone) {
      r.known_points =
          slam::known_points_in_view(geometry::Camera(agent.intrinsics), r.T_w_c0, opts.known_target.points_w, r.ekf);
      if (r.known_points.size() < opts.known_target.points_w.size()) {
        log().warn("{}: only {} of the {} known target points are in the first image", r.name, r.known_points.size(),
                   opts.known_target.points_w.size());
      }
    }
    r.source = std::move(source);
  } else {
    auto source = dataset::open_dataset_folder(args.dataset);
    r.name = "robot-" + std::to_string(args.id);
    // In the ground truth's world (where a human's known poses are) when it is known.
    r.T_w_c0 = source->first_true_pose().value_or(geometry::SE3());
    r.source = std::move(source);
  }
  return r;
}

namespace {

/// The pose of each frame from the markers it sees.
HumanSource::PoseFn marker_pose(const vision::MarkerMap& map, const geometry::CameraIntrinsics& k,
                                const HumanConfig& cfg) {
  vision::MarkerPoseOptions o;
  o.corner_sigma_px = cfg.marker_corner_sigma_px;
  return [map, camera = geometry::Camera(k), o](const dataset::Frame& f) -> std::optional<PoseWithCovariance> {
    const auto p = vision::pose_from_markers(vision::detect_markers(f.gray), camera, map, o);
    if (!p) return std::nullopt;
    return PoseWithCovariance{p->T_w_c, p->cov};
  };
}

}  // namespace

HumanSource open_human_source(const CommonArgs& args, const AgentConfig& cfg) {
  HumanSource h;
  const bool markers = cfg.human.pose_source == HumanConfig::PoseSource::kMarkers;
  std::optional<vision::MarkerMap> map;
  if (markers && !cfg.human.marker_map.empty()) map = config::load_marker_map(cfg.human.marker_map);
  const int max_frames = args.frames > 0 ? args.frames : -1;
  if (!args.scenario.empty()) {
    auto scenario = std::make_shared<config::ScenarioFile>(config::load_scenario(args.scenario));
    const int idx = find_agent(*scenario, AgentRole::kHuman, args.id, args.scenario);
    const auto& opts = scenario->options[static_cast<std::size_t>(idx)];
    h.name = scenario->scenario.agents[static_cast<std::size_t>(idx)].name;
    h.keyframe_period_s = cfg.human.keyframe_period_s.value_or(1.0 / opts.keyframe_rate_hz);
    h.source = std::make_unique<dataset::SyntheticSource>(*scenario, idx, nullptr, max_frames);
    // The pose as the human's sensors report it: ground truth + the scenario's pose noise.
    h.pose = [scenario, idx](const dataset::Frame& f) -> std::optional<PoseWithCovariance> {
      return sim::reported_pose(scenario->scenario, idx, static_cast<int>(f.index));
    };
    if (markers) {
      if (!map) map = config::marker_map_of(scenario->scenario.world);
      if (map->markers.empty())
        throw ConfigError(args.scenario,
                          "human.pose_source MARKERS: the world has no marker (or give human.marker_map)");
      h.pose = marker_pose(*map, h.source->camera().intrinsics, cfg.human);
    }
  } else {
    auto source = dataset::open_dataset_folder(args.dataset);
    const auto& cam = source->camera();
    h.name = "human-" + std::to_string(args.id);
    h.keyframe_period_s = cfg.human.keyframe_period_s.value_or(1.0 / config::AgentOptions{}.keyframe_rate_hz);
    if (markers) {
      if (!map) throw ConfigError(args.dataset, "human.pose_source MARKERS: a dataset human needs human.marker_map");
      h.pose = marker_pose(*map, cam.intrinsics, cfg.human);
      h.source = std::move(source);
      return h;
    }
    if (!cam.known_pose) {
      throw ConfigError(args.dataset + "/camera.pbtxt",
                        "known_pose: a human camera needs a known pose source (a TUM or EuRoC folder's camera file)");
    }
    auto lookup = std::make_shared<dataset::KnownPoseLookup>(*cam.known_pose);
    h.pose = [lookup](const dataset::Frame& f) { return lookup->at(f.stamp); };
    h.source = std::move(source);
  }
  return h;
}

}  // namespace parallax::agent
