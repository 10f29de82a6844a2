#include "parallax/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "parallax/geometry/so3.hpp"

namespace parallax::sim {
namespace {

constexpr int kTableIntervals = 2048;
// 5-point Gauss–Legendre on [−1, 1].
constexpr double kGlX[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640};
constexpr double kGlW[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                            0.2369268850561891};

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

Mat3 look_rotation(const Vec3& forward, double fallback_yaw) {
  Vec3 f = forward.normalized();
  Vec3 x = f.cross(Vec3::UnitZ());
  if (x.norm() < 1e-9) {  // looking straight up/down: keep x along the fallback heading's right
    x = Vec3(std::cos(fallback_yaw), std::sin(fallback_yaw), 0.0).cross(Vec3::UnitZ());
  }
  x.normalize();
  const Vec3 y = f.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = f;
  return R;
}

}  // namespace

const char* to_string(PathKind k) {
  switch (k) {
    case PathKind::kStatic: return "static";
    case PathKind::kEllipse: return "ellipse";
    case PathKind::kFigureEight: return "figure_eight";
    case PathKind::kBackAndForth: return "back_and_forth";
  }
  return "?";
}

const char* to_string(LookMode m) {
  switch (m) {
    case LookMode::kAlongPath: return "along_path";
    case LookMode::kAtTarget: return "at_target";
  }
  return "?";
}

std::string TrajectorySpec::validate(const std::string& field) const {
  const std::string f = field + ".";
  auto finite2 = [](const Vec2& v) { return v.allFinite(); };
  if (!std::isfinite(height)) return f + "height: must be finite";
  if (path != PathKind::kStatic && !(speed > 0.0 && std::isfinite(speed)))
    return f + "speed: must be > 0 for a moving path (got " + num(speed) + ")";
  switch (path) {
    case PathKind::kStatic:
      if (!position_w.allFinite()) return f + "position: must be finite";
      break;
    case PathKind::kEllipse:
    case PathKind::kFigureEight:
      if (!(radius_x > 0.0) || !(radius_y > 0.0))
        return f + "radius_x/radius_y: must be > 0 (got " + num(radius_x) + ", " + num(radius_y) + ")";
      if (!finite2(centre_xy) || !std::isfinite(path_yaw) || !std::isfinite(start_phase))
        return f + "centre: centre, path_yaw and start_phase must be finite";
      break;
    case PathKind::kBackAndForth:
      if (!finite2(start_xy) || !finite2(end_xy)) return f + "start/end: must be finite";
      if ((end_xy - start_xy).norm() < 1e-6) return f + "end: must differ from start for a back-and-forth path";
      break;
  }
  if (look == LookMode::kAtTarget && !target_w.allFinite()) return f + "target: must be finite";
  if (!(std::abs(pitch) < std::numbers::pi / 2)) return f + "pitch: must be in (-pi/2, pi/2) (got " + num(pitch) + ")";
  if (head.bob_amplitude < 0 || head.sway_amplitude < 0 || head.rotation_amplitude < 0)
    return f + "head: amplitudes must be >= 0";
  if (!(head.step_frequency_hz > 0.0)) return f + "head.step_frequency_hz: must be > 0";
  return "";
}

TrajectorySpec robot_trajectory_defaults() {
  TrajectorySpec s;
  s.path = PathKind::kEllipse;
  s.radius_x = s.radius_y = 1.5;
  s.height = 0.3;
  s.speed = 0.5;
  s.look = LookMode::kAlongPath;
  return s;
}

TrajectorySpec human_trajectory_defaults(const Vec3& target_w) {
  TrajectorySpec s;
  s.path = PathKind::kBackAndForth;
  s.start_xy = Vec2(-1.0, -2.0);
  s.end_xy = Vec2(1.0, -2.0);
  s.height = 1.6;
  s.speed = 0.6;
  s.look = LookMode::kAtTarget;
  s.target_w = target_w;
  s.head.bob_amplitude = 0.02;
  s.head.sway_amplitude = 0.015;
  s.head.rotation_amplitude = 0.5 * std::numbers::pi / 180.0;
  return s;
}

Trajectory::Trajectory(const TrajectorySpec& spec) : spec_(spec) {
  if (auto e = spec.validate(); !e.empty()) throw std::invalid_argument(e);
  std::mt19937_64 g(spec.seed ^ 0xC0FFEE1234567ULL);
  for (double& p : phase_) p = static_cast<double>(g() >> 11) * 0x1.0p-53 * 2.0 * std::numbers::pi;
  if (spec.path == PathKind::kEllipse || spec.path == PathKind::kFigureEight) {
    table_theta_.resize(kTableIntervals + 1);
    table_s_.resize(kTableIntervals + 1);
    table_s_[0] = 0.0;
    const double h = 2.0 * std::numbers::pi / kTableIntervals;
    for (int i = 0; i <= kTableIntervals; ++i) table_theta_[i] = i * h;
    for (int i = 0; i < kTableIntervals; ++i) {
      double acc = 0.0;
      for (int k = 0; k < 5; ++k) {
        Vec2 d;
        curve(table_theta_[i] + 0.5 * h * (kGlX[k] + 1.0), &d);
        acc += kGlW[k] * d.norm();
      }
      table_s_[i + 1] = table_s_[i] + 0.5 * h * acc;
    }
    length_ = table_s_.back();
  } else if (spec.path == PathKind::kBackAndForth) {
    length_ = 2.0 * (spec.end_xy - spec.start_xy).norm();
  }
}

Vec2 Trajectory::curve(double th, Vec2* d) const {
  Vec2 c, dc;
  if (spec_.path == PathKind::kEllipse) {
    c = Vec2(spec_.radius_x * std::cos(th), spec_.radius_y * std::sin(th));
    dc = Vec2(-spec_.radius_x * std::sin(th), spec_.radius_y * std::cos(th));
  } else {  // lemniscate of Gerono
    c = Vec2(spec_.radius_x * std::sin(th), spec_.radius_y * std::sin(th) * std::cos(th));
    dc = Vec2(spec_.radius_x * std::cos(th), spec_.radius_y * std::cos(2.0 * th));
  }
  const Eigen::Rotation2Dd R(spec_.path_yaw);
  if (d) *d = R * dc;
  return spec_.centre_xy + R * c;
}

double Trajectory::theta_at_arclength(double s) const {
  s = std::fmod(s, length_);
  if (s < 0) s += length_;
  const auto it = std::upper_bound(table_s_.begin(), table_s_.end(), s);
  const int i = std::clamp(static_cast<int>(it - table_s_.begin()) - 1, 0, kTableIntervals - 1);
  const double th_i = table_theta_[i], th_j = table_theta_[i + 1];
  double th = th_i + (th_j - th_i) * (s - table_s_[i]) / (table_s_[i + 1] - table_s_[i]);
  // Newton on S(θ) − s = 0 with S(θ) = S(θ_i) + ∫_{θ_i}^{θ} |c'|: exact to round-off, so the
  // speed along the path is constant and the motion smooth.
  for (int iter = 0; iter < 4; ++iter) {
    const double hh = th - th_i;
    double acc = 0.0;
    for (int k = 0; k < 5; ++k) {
      Vec2 d;
      curve(th_i + 0.5 * hh * (kGlX[k] + 1.0), &d);
      acc += kGlW[k] * d.norm();
    }
    Vec2 d;
    curve(th, &d);
    th -= (table_s_[i] + 0.5 * hh * acc - s) / d.norm();
  }
  return th;
}

Vec2 Trajectory::path_xy(double t, Vec2* v) const {
  switch (spec_.path) {
    case PathKind::kStatic:
      if (v) v->setZero();
      return spec_.position_w.head<2>();
    case PathKind::kBackAndForth: {
      const Vec2 ab = spec_.end_xy - spec_.start_xy;
      const double w = std::numbers::pi * spec_.speed / ab.norm();
      if (v) *v = 0.5 * ab * w * std::sin(w * t);
      return spec_.start_xy + 0.5 * ab * (1.0 - std::cos(w * t));
    }
    case PathKind::kEllipse:
    case PathKind::kFigureEight: {
      // Arc length at the start phase, by the same table + Newton machinery inverted.
      const double th0 = std::fmod(std::fmod(spec_.start_phase, 2.0 * std::numbers::pi) + 2.0 * std::numbers::pi,
                                   2.0 * std::numbers::pi);
      const int i =
          std::clamp(static_cast<int>(th0 / (2.0 * std::numbers::pi) * kTableIntervals), 0, kTableIntervals - 1);
      const double hh = th0 - table_theta_[i];
      double acc = 0.0;
      for (int k = 0; k < 5; ++k) {
        Vec2 d;
        curve(table_theta_[i] + 0.5 * hh * (kGlX[k] + 1.0), &d);
        acc += kGlW[k] * d.norm();
      }
      const double s0 = table_s_[i] + 0.5 * hh * acc;
      const double dir = spec_.clockwise ? -1.0 : 1.0;
      const double th = theta_at_arclength(s0 + dir * spec_.speed * t);
      Vec2 d;
      const Vec2 p = curve(th, &d);
      if (v) *v = dir * spec_.speed * d.normalized();
      return p;
    }
  }
  return Vec2::Zero();
}

Vec3 Trajectory::position_w(double t) const {
  Vec2 v;
  const Vec2 xy = path_xy(t, &v);
  Vec3 p(xy.x(), xy.y(), spec_.path == PathKind::kStatic ? spec_.position_w.z() : spec_.height);
  const auto& h = spec_.head;
  if (spec_.path == PathKind::kStatic || (h.bob_amplitude == 0.0 && h.sway_amplitude == 0.0)) return p;
  const double k = std::min(1.0, spec_.speed / 0.5);
  // Lateral direction ⟂ to the horizontal viewing direction of the un-swayed head.
  Vec2 fwd;
  if (spec_.look == LookMode::kAtTarget) {
    fwd = spec_.target_w.head<2>() - xy;
  } else if (spec_.path == PathKind::kBackAndForth) {
    fwd = spec_.end_xy - spec_.start_xy;
  } else {
    fwd = v;
  }
  if (fwd.norm() < 1e-9) fwd = Vec2(std::cos(spec_.heading), std::sin(spec_.heading));
  fwd.normalize();
  const Vec3 lateral(fwd.y(), -fwd.x(), 0.0);  // to the right
  const double f = h.step_frequency_hz;
  p.z() += k * h.bob_amplitude * std::sin(2.0 * std::numbers::pi * f * t + phase_[0]);
  p += k * h.sway_amplitude * std::sin(std::numbers::pi * f * t + phase_[1]) * lateral;
  return p;
}

Vec3 Trajectory::velocity_w(double t) const {
  // Central difference of the (C∞) position: error O(h²·|p'''|) ≈ 1e-9 m/s.
  constexpr double h = 1e-4;
  return (position_w(t + h) - position_w(t - h)) / (2.0 * h);
}

geometry::SE3 Trajectory::T_w_c(double t) const {
  const Vec3 p = position_w(t);
  Vec3 forward;
  if (spec_.look == LookMode::kAtTarget) {
    forward = spec_.target_w - p;
    if (forward.norm() < 1e-9) forward = Vec3(std::cos(spec_.heading), std::sin(spec_.heading), 0.0);
  } else {
    Vec2 dir;
    if (spec_.path == PathKind::kStatic) {
      dir = Vec2(std::cos(spec_.heading), std::sin(spec_.heading));
    } else if (spec_.path == PathKind::kBackAndForth) {
      dir = (spec_.end_xy - spec_.start_xy).normalized();
    } else {
      path_xy(t, &dir);
      dir.normalize();
    }
    forward = Vec3(dir.x() * std::cos(spec_.pitch), dir.y() * std::cos(spec_.pitch), -std::sin(spec_.pitch));
  }
  Mat3 R = look_rotation(forward, spec_.heading);
  const auto& h = spec_.head;
  if (h.rotation_amplitude > 0.0) {
    const double w = 2.0 * std::numbers::pi * h.step_frequency_hz;
    const Vec3 wobble =
        h.rotation_amplitude * Vec3(std::sin(0.37 * w * t + phase_[2]), std::sin(0.53 * w * t + phase_[3]),
                                    std::sin(0.71 * w * t + phase_[4]));
    R = R * geometry::so3_exp(wobble);
  }
  return geometry::SE3(R, p);
}

}  // namespace parallax::sim
