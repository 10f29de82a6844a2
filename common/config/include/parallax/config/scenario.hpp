#pragma once
/// Scenario files (idl/scenario.proto, docs/formats.md) → parallax::sim::Scenario plus the
/// per-agent run options the agents need (keyframe rate, known target, EKF/coop overrides).
/// Protobuf-free header.
///
/// load_scenario() parses (syntax errors: "<file>:<line>:<col>: ..."), converts and validates
/// (one sentence naming the field, "<file>: agents[0] ('robot-1').intrinsics.fx: must be > 0
/// (got 0)"): every check of sim::validate_scenario (empty world, sizes, trajectories, a camera
/// inside a box or outside the room, duplicate names/ids) plus those of the file itself
/// (required fields, a texture/config file that does not exist, frame_count ≤ 0, a known
/// target that names no marker). All errors are ConfigError (exit 2 in the CLI).
#include <filesystem>
#include <string>
#include <vector>

#include "parallax/config/camera_file.hpp"
#include "parallax/sim/scenario.hpp"

namespace parallax::config {

/// World points of known position seen by a robot at start-up, giving the monocular map its
/// scale (Civera's known initial features).
struct KnownTarget {
  enum class Kind { kNone, kMarker, kPoints };
  Kind kind = Kind::kNone;
  std::string marker;          ///< kMarker: the marker's name
  std::vector<Vec3> points_w;  ///< kMarker: its 4 black-square corners (sim::marker_corners_w); kPoints: as given
};

/// Options of one agent that are not part of the simulation.
struct AgentOptions {
  double keyframe_rate_hz = 2.0;      ///< humans: keyframes published per second
  KnownTarget known_target;           ///< robots
  std::filesystem::path ekf_config;   ///< robots: EKF options file (resolved), empty: defaults
  std::filesystem::path coop_config;  ///< coop options file (resolved), empty: defaults
};

struct ScenarioFile {
  std::filesystem::path path;         ///< the scenario file
  sim::Scenario scenario;             ///< validated
  std::vector<AgentOptions> options;  ///< parallel to scenario.agents
  std::string effective_text;         ///< the file as parsed, schema defaults shown (for logs)

  /// Index of the agent with this name, or -1.
  int agent_index(const std::string& name) const;
  /// Index of the agent with this name; ConfigError listing the names if there is none.
  int require_agent(const std::string& name) const;
};

/// Parse, convert and validate a scenario file. Throws ConfigError.
ScenarioFile load_scenario(const std::string& path);
/// Same, from text (`source_name` stands for the file: relative paths are resolved against
/// its folder, and it names the file in messages).
ScenarioFile parse_scenario(const std::string& text, const std::string& source_name);

/// The camera file of one agent: its intrinsics, and for a human (a camera with known pose)
/// the pose source `reported_pose_file` (a TUM trajectory of the reported pose) with the
/// covariance of its reported-pose noise.
CameraSpec agent_camera(const ScenarioFile& s, int agent_index, const std::filesystem::path& reported_pose_file);

}  // namespace parallax::config
