#pragma once
/// Where an agent's frames come from: the synthetic world of a scenario file (the default),
/// or a dataset on disk (TUM convention or EuRoC MAV, dataset::open_dataset_folder). Resolves the agent by role and id.
///
/// Robots from a scenario start at their true initial pose in the shared world frame (a
/// docking station; cooperation needs robots and humans in one frame), and when the scenario
/// names a known target (a marker), its corners seen in the first frame fix the metric scale
/// (MonoSLAM's starting target). Without a target the scale is unobservable for a solo robot.
/// Robots from a dataset start at the first ground-truth pose when there is one, else at the
/// origin; they have no known target.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/cli.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/slam/mono_slam.hpp"
#include "parallax/vision/marker_pose.hpp"

namespace parallax::agent {

struct RobotSource {
  std::string name;
  std::unique_ptr<dataset::FrameSource> source;
  geometry::SE3 T_w_c0;
  std::vector<slam::KnownPoint> known_points;
  ekf::EkfOptions ekf;  ///< the agent config's, overridden by the scenario's per-robot file
};

struct HumanSource {
  std::string name;
  std::unique_ptr<dataset::FrameSource> source;
  using PoseFn = std::function<std::optional<PoseWithCovariance>(const dataset::Frame&)>;
  PoseFn pose;
  /// The agent config's human.keyframe_period_s, else 1 / the scenario's keyframe_rate_hz
  /// (a dataset: 1 / its schema default, config::AgentOptions{}.keyframe_rate_hz).
  double keyframe_period_s = 0;
};

/// Throws ConfigError when the scenario has no robot with args.id (listing the robots).
RobotSource open_robot_source(const CommonArgs& args, const AgentConfig& cfg);
/// The human's pose: REPORTED (the scenario's simulated tracker, or the dataset camera file's
/// known_pose) or MARKERS (cfg.human.pose_source: vision::pose_from_markers on each frame,
/// with cfg.human.marker_map, else the scenario world's markers). Throws ConfigError when the
/// scenario has no human with args.id, the dataset's camera file has no known pose, or a
/// marker pose has no marker map.
HumanSource open_human_source(const CommonArgs& args, const AgentConfig& cfg);

}  // namespace parallax::agent
