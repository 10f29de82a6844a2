#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "parallax/geometry/so3.hpp"
#include "parallax/sim/trajectory.hpp"

namespace parallax::sim {
namespace {

struct Case {
  const char* name;
  TrajectorySpec spec;
  double max_curvature;  ///< of the horizontal path (1/m)
};

std::vector<Case> robot_cases() {
  std::vector<Case> out;
  TrajectorySpec circle = robot_trajectory_defaults();
  circle.radius_x = circle.radius_y = 1.2;
  circle.speed = 0.4;
  circle.centre_xy = Vec2(0.5, -0.3);
  circle.start_phase = 0.7;
  out.push_back({"circle", circle, 1.0 / 1.2});
  TrajectorySpec ellipse = circle;
  ellipse.radius_x = 2.0;
  ellipse.radius_y = 1.0;
  ellipse.speed = 1.0;
  ellipse.path_yaw = 0.3;
  ellipse.clockwise = true;
  out.push_back({"ellipse", ellipse, 2.0 / (1.0 * 1.0)});  // a/b² at the ends of the major axis
  TrajectorySpec eight = circle;
  eight.path = PathKind::kFigureEight;
  eight.radius_x = 2.0;
  eight.radius_y = 1.5;
  eight.speed = 0.7;
  // Gerono lemniscate (a sin θ, b sin θ cos θ): κ = |x'y'' − y'x''| / |c'|³, maximised densely.
  double kmax = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double th = 2 * std::numbers::pi * i / 100000.0, a = 2.0, b = 1.5;
    const double x1 = a * std::cos(th), y1 = b * std::cos(2 * th), x2 = -a * std::sin(th),
                 y2 = -2 * b * std::sin(2 * th);
    kmax = std::max(kmax, std::abs(x1 * y2 - y1 * x2) / std::pow(x1 * x1 + y1 * y1, 1.5));
  }
  out.push_back({"figure_eight", eight, kmax});
  return out;
}

TEST(Trajectory, RobotPathsHaveRequestedSpeedAndHeightAndAreSmooth) {
  const double dt = 1.0 / 30.0;
  for (const Case& c : robot_cases()) {
    const Trajectory traj(c.spec);
    const double v = c.spec.speed;
    const double a_max = v * v * c.max_curvature;
    double worst_speed = 0, worst_acc = 0, worst_jerk_ratio = 0;
    for (int i = 1; i < 600; ++i) {
      const double t = i * dt;
      const Vec3 p0 = traj.position_w(t - dt), p1 = traj.position_w(t), p2 = traj.position_w(t + dt);
      const Vec3 p3 = traj.position_w(t + 2 * dt);
      EXPECT_NEAR(p1.z(), c.spec.height, 1e-12) << c.name;
      // Instantaneous speed (central difference of a C∞ curve): exact to O(dt²·a²/v).
      worst_speed = std::max(worst_speed, std::abs(traj.velocity_w(t).norm() - v));
      // Second differences ≈ acceleration ≤ v² κ_max; third differences bounded (C³).
      const Vec3 acc = (p2 - 2 * p1 + p0) / (dt * dt);
      worst_acc = std::max(worst_acc, acc.norm() / a_max);
      const Vec3 jerk = (p3 - 3 * p2 + 3 * p1 - p0) / (dt * dt * dt);
      worst_jerk_ratio = std::max(worst_jerk_ratio, jerk.norm() * dt / a_max);
      // Camera: x horizontal, y down-ish, z along the direction of travel.
      const Mat3 R = traj.T_w_c(t).rotation();
      EXPECT_NEAR(R.col(0).z(), 0.0, 1e-12) << c.name;
      EXPECT_LT(R.col(1).z(), 0.0) << c.name;
      EXPECT_GT(R.col(2).dot(traj.velocity_w(t).normalized()), 1.0 - 1e-8) << c.name;
    }
    EXPECT_LT(worst_speed, 1e-6) << c.name;
    EXPECT_LT(worst_acc, 1.0 + 1e-3) << c.name;
    EXPECT_LT(worst_jerk_ratio, 0.25) << c.name;  // acceleration changes little per frame
  }
}

TEST(Trajectory, AngularVelocityIsBoundedBySpeedTimesCurvature) {
  const double dt = 1.0 / 30.0;
  for (const Case& c : robot_cases()) {
    const Trajectory traj(c.spec);
    for (int i = 0; i < 300; ++i) {
      const Mat3 R0 = traj.T_w_c(i * dt).rotation(), R1 = traj.T_w_c((i + 1) * dt).rotation();
      const double w = geometry::so3_log(R0.transpose() * R1).norm() / dt;
      EXPECT_LE(w, c.spec.speed * c.max_curvature * 1.001) << c.name << " frame " << i;
    }
  }
}

TEST(Trajectory, PathLengthOfCircleAndPeriodicity) {
  TrajectorySpec s = robot_trajectory_defaults();
  s.radius_x = s.radius_y = 1.5;
  const Trajectory traj(s);
  EXPECT_NEAR(traj.path_length(), 2 * std::numbers::pi * 1.5, 1e-9);
  const double period = traj.path_length() / s.speed;
  EXPECT_LT((traj.position_w(0.3) - traj.position_w(0.3 + period)).norm(), 1e-9);
  // Ellipse perimeter against Ramanujan's second approximation (error ~1e-10 here).
  s.radius_x = 2.0;
  s.radius_y = 1.0;
  const double a = 2.0, b = 1.0, h = (a - b) * (a - b) / ((a + b) * (a + b));
  const double ramanujan = std::numbers::pi * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
  EXPECT_NEAR(Trajectory(s).path_length(), ramanujan, 1e-5);
}

TEST(Trajectory, BackAndForthRunsBetweenEndpointsAtMeanSpeed) {
  TrajectorySpec s = robot_trajectory_defaults();
  s.path = PathKind::kBackAndForth;
  s.start_xy = Vec2(-1.0, 0.5);
  s.end_xy = Vec2(2.0, 0.5);
  s.speed = 0.6;
  const Trajectory traj(s);
  const double run = 3.0 / 0.6;
  EXPECT_LT((traj.position_w(0).head<2>() - s.start_xy).norm(), 1e-12);
  EXPECT_LT((traj.position_w(run).head<2>() - s.end_xy).norm(), 1e-9);
  EXPECT_LT((traj.position_w(2 * run).head<2>() - s.start_xy).norm(), 1e-9);
  EXPECT_NEAR(traj.velocity_w(0.5 * run).norm(), 0.6 * std::numbers::pi / 2, 1e-6);  // peak speed
  // Facing from start toward end throughout.
  for (double t = 0; t < 2 * run; t += 0.37) EXPECT_NEAR(traj.T_w_c(t).rotation().col(2).x(), 1.0, 1e-12);
}

TEST(Trajectory, HumanLooksAtTargetFromHeadHeightWithBoundedHeadMotion) {
  const Vec3 target(0.5, 1.0, 0.4);
  TrajectorySpec s = human_trajectory_defaults(target);
  s.seed = 3;
  const Trajectory traj(s);
  const double amp = s.head.rotation_amplitude;
  double z_min = 10, z_max = -10;
  for (int i = 0; i < 900; ++i) {
    const double t = i / 30.0;
    const auto T = traj.T_w_c(t);
    const Vec3 p = T.translation();
    z_min = std::min(z_min, p.z()), z_max = std::max(z_max, p.z());
    // Angle between the optical axis and the target direction ≤ the wobble (√3·amp bound).
    const double ang = std::acos(std::clamp(T.rotation().col(2).dot((target - p).normalized()), -1.0, 1.0));
    EXPECT_LE(ang, std::sqrt(3.0) * amp + 1e-9);
  }
  EXPECT_GE(z_min, 1.6 - s.head.bob_amplitude - 1e-12);
  EXPECT_LE(z_max, 1.6 + s.head.bob_amplitude + 1e-12);
  EXPECT_GT(z_max - z_min, s.head.bob_amplitude);  // it does bob
  // Without wobble the camera looks exactly at the target.
  s.head.rotation_amplitude = 0;
  const Trajectory still(s);
  for (double t = 0; t < 10; t += 0.77) {
    const auto T = still.T_w_c(t);
    EXPECT_GT(T.rotation().col(2).dot((target - T.translation()).normalized()), 1.0 - 1e-12);
  }
}

TEST(Trajectory, ValidateNamesTheField) {
  TrajectorySpec s = robot_trajectory_defaults();
  s.speed = 0.0;
  EXPECT_NE(s.validate("agents[0].trajectory").find("agents[0].trajectory.speed"), std::string::npos);
  s = robot_trajectory_defaults();
  s.radius_y = -1;
  EXPECT_NE(s.validate().find("trajectory.radius_x/radius_y"), std::string::npos);
  s = robot_trajectory_defaults();
  s.path = PathKind::kBackAndForth;
  s.end_xy = s.start_xy;
  EXPECT_NE(s.validate().find("trajectory.end"), std::string::npos);
  EXPECT_THROW(Trajectory{s}, std::invalid_argument);
  EXPECT_EQ(robot_trajectory_defaults().validate(), "");
  EXPECT_EQ(human_trajectory_defaults().validate(), "");
}

}  // namespace
}  // namespace parallax::sim
