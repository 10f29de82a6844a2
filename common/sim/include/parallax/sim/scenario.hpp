#pragma once
/// A simulation scenario: a world and the cameras (robots and humans) moving in it.
/// Plain structs; common/config maps the protobuf scenario file onto them.
///
/// Frame i of an agent is at time stamp start_time + i / frame_rate_hz (s), as TimestampNs.
/// Randomness is seeded: the image noise of frame i and the reported-pose noise of frame i are
/// functions of (scenario seed, agent seed, i) only, so frames can be generated in any order.
#include <cstdint>
#include <string>
#include <vector>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/sim/trajectory.hpp"
#include "parallax/sim/world.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::sim {

struct ImageNoise {
  double gaussian_sigma = 0.0;  ///< additive Gaussian noise, σ in gray levels (0: none)
  double blur_sigma = 0.0;      ///< Gaussian blur σ in pixels, applied before the noise (0: none)
};

/// Noise of the pose an agent's own sensors report (humans: phone/AR tracking).
/// Reported pose = ground truth perturbed per the convention of se3.hpp: with true pose
/// (p, R) and reported (p̂, R̂), p = p̂ + δp, R = exp(δθ)·R̂, δp ~ N(0, σp² I₃),
/// δθ ~ N(0, σθ² I₃); covariance diag(σp² I₃, σθ² I₃).
struct PoseNoise {
  double position_sigma = 0.0;  ///< m
  double rotation_sigma = 0.0;  ///< rad
};

struct AgentSpec {
  std::string name;
  AgentRole role = AgentRole::kRobot;  ///< kRobot or kHuman
  AgentId id = 0;
  geometry::CameraIntrinsics intrinsics;
  TrajectorySpec trajectory;
  double frame_rate_hz = 30.0;
  int frame_count = 0;      ///< > 0: number of frames; 0: derived from duration_s
  double duration_s = 0.0;  ///< used when frame_count == 0 (see num_frames)
  double start_time_s = 0.0;
  ImageNoise image_noise;
  PoseNoise reported_pose_noise;
  std::uint64_t seed = 0;
};

struct Scenario {
  std::string name;
  World world;
  std::vector<AgentSpec> agents;
  std::uint64_t seed = 0;
};

/// frame_count if > 0, else max(1, floor(duration_s · frame_rate_hz + 1e-9)).
int num_frames(const AgentSpec& agent);
/// Time of frame i relative to the trajectory start (s): i / frame_rate_hz.
double frame_time_s(const AgentSpec& agent, int i);
/// Stamp of frame i: from_seconds(start_time_s + frame_time_s(agent, i)).
TimestampNs frame_stamp(const AgentSpec& agent, int i);

/// "" if no agent's camera centre comes within `margin` (m) of the inside of a box at any of
/// its frames; else e.g. "agents[1] ('human').trajectory: the camera is inside box 'crate' at
/// frame 12 (t = 0.400 s)". Also reports a camera outside the room.
std::string check_cameras_outside_boxes(const Scenario& scenario, double margin = 0.02);
/// "" or "world: the world is empty (...)".
std::string check_world_not_empty(const Scenario& scenario);
/// Every semantic check (world, intrinsics, trajectories, rates, counts, noise ≥ 0, unique
/// agent names/ids, roles robot/human, cameras outside boxes); the first error as one
/// sentence naming the field ("agents[0] ('robot').intrinsics: fx ..."). Checks that texture
/// image files are readable (check_texture_files) without decoding them.
std::string validate_scenario(const Scenario& scenario);

/// Ground-truth pose of frame i of an agent.
geometry::SE3 true_pose(const AgentSpec& agent, int i);
/// The pose as the agent's sensors report it (see PoseNoise) with its covariance.
PoseWithCovariance reported_pose(const Scenario& scenario, int agent_index, int i);
/// Perturb a true pose: returns (p̂, R̂) with p = p̂ + δp, R = exp(δθ)·R̂, and cov.
PoseWithCovariance perturb_pose(const geometry::SE3& T_w_c_true, const PoseNoise& noise, std::uint64_t seed);

/// Deterministic 64-bit mixing (splitmix64-based) used for every derived seed.
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b);

}  // namespace parallax::sim
