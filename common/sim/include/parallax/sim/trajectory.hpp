#pragma once
/// Smooth camera trajectories T_w_c(t) for simulated robots and humans.
///
/// World frame: z up (see world.hpp). Camera frame c: z forward, x right, y down. The
/// camera centre follows a horizontal path at constant height (plus head motion for a human)
/// at constant speed along the path (exact arc-length parametrisation), so position is C∞
/// in t for the ellipse and figure-eight, and the orientation is C∞ wherever the viewing
/// direction is defined.
///
/// Paths (in the plane z = height):
///  * kStatic       — fixed at `position_w` (height ignored; position_w.z used).
///  * kEllipse      — centre `centre_xy`, semi-axes radius_x/radius_y (circle: equal),
///                    rotated by `path_yaw`, starting at angle `start_phase`, counter-clockwise
///                    seen from above unless `clockwise`.
///  * kFigureEight  — lemniscate of Gerono c(θ) = (radius_x sin θ, radius_y sin θ cos θ),
///                    rotated by path_yaw and shifted to centre_xy.
///  * kBackAndForth — straight runs between start_xy and end_xy: p = a + (b − a)(1 − cos ωt)/2,
///                    i.e. smooth stops at both ends; `speed` is the mean speed over a run
///                    (peak speed is π/2 times it).
///
/// Viewing direction:
///  * kAlongPath — horizontal direction of travel (for kBackAndForth: constantly from start
///                 toward end, so the camera moves backwards on return runs; for kStatic:
///                 heading `heading`), tilted down by `pitch` (rad, > 0 looks down).
///  * kAtTarget  — toward `target_w` (the camera's x axis stays horizontal).
///
/// Head motion (humans), f = step frequency: one vertical bob per step, z += bob·sin(2π f t + φ1);
/// one lateral sway per gait cycle (horizontal, ⟂ to the viewing direction), sway·sin(π f t + φ2); and small rotation
/// wobble of amplitude rotation_amplitude (rad) about each camera axis at incommensurate frequencies f·{0.37, 0.53,
/// 0.71}; phases from `seed`. Bob and sway are scaled by min(1, speed / 0.5 m/s) (slow walking bobs less); a kStatic
/// camera has neither (only the rotation wobble).
#include <cstdint>
#include <string>
#include <vector>

#include "parallax/geometry/se3.hpp"
#include "parallax/geometry/types.hpp"

namespace parallax::sim {

enum class PathKind { kStatic, kEllipse, kFigureEight, kBackAndForth };
enum class LookMode { kAlongPath, kAtTarget };

const char* to_string(PathKind k);
const char* to_string(LookMode m);

struct HeadMotion {
  double bob_amplitude = 0.0;       ///< m
  double sway_amplitude = 0.0;      ///< m
  double step_frequency_hz = 1.8;   ///< steps per second
  double rotation_amplitude = 0.0;  ///< rad
};

struct TrajectorySpec {
  PathKind path = PathKind::kEllipse;
  // kEllipse / kFigureEight
  Vec2 centre_xy = Vec2::Zero();
  double radius_x = 1.0;
  double radius_y = 1.0;
  double path_yaw = 0.0;
  double start_phase = 0.0;
  bool clockwise = false;
  // kBackAndForth
  Vec2 start_xy = Vec2(-1.0, 0.0);
  Vec2 end_xy = Vec2(1.0, 0.0);
  // kStatic
  Vec3 position_w = Vec3(0.0, 0.0, 1.6);
  double heading = 0.0;  ///< kStatic + kAlongPath: yaw of the viewing direction

  double height = 0.3;  ///< camera centre height above z = 0 (m)
  double speed = 0.5;   ///< m/s along the path (kBackAndForth: mean speed)

  LookMode look = LookMode::kAlongPath;
  Vec3 target_w = Vec3::Zero();
  double pitch = 0.0;  ///< kAlongPath: downward tilt (rad)

  HeadMotion head;
  std::uint64_t seed = 0;  ///< phases of the head motion

  /// Empty when valid; otherwise one sentence naming the offending field
  /// ("<field>.<member>"), e.g. "trajectory.speed: must be > 0 for a moving path (got 0)".
  std::string validate(const std::string& field = "trajectory") const;
};

/// A ground robot: camera 0.3 m high, looking along the path, 0.5 m/s circle of radius 1.5 m.
TrajectorySpec robot_trajectory_defaults();
/// A walking human: head-height camera 1.6 m, 0.6 m/s, bob 2 cm, sway 1.5 cm, 0.5° wobble,
/// looking at `target_w`.
TrajectorySpec human_trajectory_defaults(const Vec3& target_w = Vec3::Zero());

class Trajectory {
 public:
  /// Throws std::invalid_argument with spec.validate()'s message if the spec is invalid.
  explicit Trajectory(const TrajectorySpec& spec);

  const TrajectorySpec& spec() const { return spec_; }

  /// Camera pose at time t (s since the start of the trajectory).
  geometry::SE3 T_w_c(double t) const;
  /// Camera centre (with head motion) and its time derivative.
  Vec3 position_w(double t) const;
  Vec3 velocity_w(double t) const;
  /// Length of one period of the path (m); 0 for kStatic. Period in seconds = length / speed
  /// (kBackAndForth: one run out and back = 2|b − a| / speed).
  double path_length() const { return length_; }

 private:
  Vec2 path_xy(double t, Vec2* d_dt) const;  ///< horizontal path point and velocity
  Vec2 curve(double theta, Vec2* d_dtheta) const;
  double theta_at_arclength(double s) const;

  TrajectorySpec spec_;
  double length_ = 0.0;
  std::vector<double> table_theta_;  ///< arc-length table for kEllipse / kFigureEight
  std::vector<double> table_s_;
  double phase_[5] = {0, 0, 0, 0, 0};
};

}  // namespace parallax::sim
