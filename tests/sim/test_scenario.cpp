#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "parallax/geometry/so3.hpp"
#include "parallax/sim/renderer.hpp"
#include "parallax/sim/scenario.hpp"

namespace parallax::sim {
namespace {

Scenario small_scenario() {
  Scenario s;
  s.name = "test";
  s.seed = 99;
  s.world.room = make_room(8, 6, 3, 1, 0.01);
  s.world.boxes.push_back(make_box("crate", 2.5, 2.0, 0.5, 0.5, 0.5, 0.0, 2, 0.01));
  AgentSpec robot;
  robot.name = "robot1";
  robot.role = AgentRole::kRobot;
  robot.id = 1;
  robot.trajectory = robot_trajectory_defaults();
  robot.frame_count = 40;
  robot.image_noise.gaussian_sigma = 2.0;
  robot.seed = 5;
  s.agents.push_back(robot);
  AgentSpec human;
  human.name = "human";
  human.role = AgentRole::kHuman;
  human.id = 100;
  human.trajectory = human_trajectory_defaults(Vec3(0, 0, 0.3));
  human.duration_s = 2.0;
  human.frame_rate_hz = 15.0;
  human.reported_pose_noise = {0.03, 0.01};
  human.seed = 6;
  s.agents.push_back(human);
  return s;
}

TEST(Scenario, FrameCountsAndStamps) {
  const Scenario s = small_scenario();
  EXPECT_EQ(num_frames(s.agents[0]), 40);
  EXPECT_EQ(num_frames(s.agents[1]), 30);
  AgentSpec a = s.agents[1];
  a.start_time_s = 10.0;
  EXPECT_EQ(frame_stamp(a, 3), 10'200'000'000);
  EXPECT_EQ(validate_scenario(s), "");
}

TEST(Scenario, ReportedPoseNoiseHasItsStatedCovariance) {
  PoseNoise noise{0.05, 0.02};
  const geometry::SE3 T(geometry::quat_exp(Vec3(0.3, -0.2, 1.1)), Vec3(1.0, -2.0, 1.6));
  const int n = 20000;
  Eigen::Matrix<double, 6, Eigen::Dynamic> err(6, n);
  Mat6 cov;
  for (int i = 0; i < n; ++i) {
    const PoseWithCovariance r = perturb_pose(T, noise, mix_seed(123, static_cast<std::uint64_t>(i)));
    // Convention: p = p̂ + δp, R = exp(δθ) R̂.
    err.col(i).head<3>() = T.translation() - r.T_w_c.translation();
    err.col(i).tail<3>() = geometry::so3_log(T.rotation() * r.T_w_c.rotation().transpose());
    cov = r.cov;
  }
  const Vec6 mean = err.rowwise().mean();
  const Eigen::MatrixXd centred = err.colwise() - mean;
  const Mat6 sample = centred * centred.transpose() / (n - 1);
  for (int i = 0; i < 6; ++i) {
    const double sigma = std::sqrt(cov(i, i));
    EXPECT_LT(std::abs(mean[i]), 5.0 * sigma / std::sqrt(n)) << i;
    // Variance estimate has relative standard error sqrt(2/n) ≈ 1%: allow 5 of them.
    EXPECT_NEAR(sample(i, i), cov(i, i), 5.0 * std::sqrt(2.0 / n) * cov(i, i)) << i;
    for (int j = 0; j < 6; ++j) {
      if (i == j) continue;
      EXPECT_EQ(cov(i, j), 0.0);
      EXPECT_LT(std::abs(sample(i, j)), 5.0 * std::sqrt(cov(i, i) * cov(j, j) / n)) << i << "," << j;
    }
  }
  EXPECT_NEAR(cov(0, 0), 0.05 * 0.05, 1e-15);
  EXPECT_NEAR(cov(5, 5), 0.02 * 0.02, 1e-15);
}

TEST(Scenario, ReportedPoseIsDeterministicPerFrame) {
  const Scenario s = small_scenario();
  const auto a = reported_pose(s, 1, 7);
  const auto b = reported_pose(s, 1, 7);
  const auto c = reported_pose(s, 1, 8);
  EXPECT_EQ(a.T_w_c.translation(), b.T_w_c.translation());
  EXPECT_NE(a.T_w_c.translation(), c.T_w_c.translation());
  // Noise-free agent reports the truth.
  const auto r = reported_pose(s, 0, 7);
  EXPECT_LT((r.T_w_c.translation() - true_pose(s.agents[0], 7).translation()).norm(), 1e-15);
}

TEST(Scenario, AgentSimulatorFramesAreReproducible) {
  const Scenario s = small_scenario();
  auto renderer = std::make_shared<const Renderer>(s.world);
  const AgentSimulator a(s, 0, renderer), b(s, 0, renderer);
  const Frame f1 = a.frame(3), f2 = b.frame(3);
  EXPECT_EQ(cv::norm(f1.gray, f2.gray, cv::NORM_INF), 0.0);
  EXPECT_EQ(f1.stamp, from_seconds(3.0 / 30.0));
  Scenario s2 = s;
  s2.seed = 100;
  const Frame f3 = AgentSimulator(s2, 0, renderer).frame(3);
  EXPECT_GT(cv::norm(f1.gray, f3.gray, cv::NORM_L1), 0.0);     // other noise
  EXPECT_EQ(cv::norm(f1.depth, f3.depth, cv::NORM_INF), 0.0);  // same geometry
  // Frame pose equals the trajectory's.
  EXPECT_LT((f1.T_w_c.translation() - true_pose(s.agents[0], 3).translation()).norm(), 1e-12);
}

TEST(Scenario, CameraInsideBoxIsReportedWithTheField) {
  Scenario s = small_scenario();
  s.world.boxes.push_back(make_box("pillar", 1.5, 0.0, 0.3, 0.3, 1.0, 0.0, 3));  // on the robot's circle
  const std::string e = check_cameras_outside_boxes(s);
  EXPECT_NE(e.find("agents[0] ('robot1').trajectory"), std::string::npos) << e;
  EXPECT_NE(e.find("box 'pillar'"), std::string::npos) << e;
  EXPECT_EQ(validate_scenario(s), e);
}

TEST(Scenario, CameraOutsideRoomIsReported) {
  Scenario s = small_scenario();
  s.agents[0].trajectory.radius_x = 5.0;
  const std::string e = check_cameras_outside_boxes(s);
  EXPECT_NE(e.find("leaves room"), std::string::npos) << e;
}

TEST(Scenario, EmptyWorldAndBadFieldsAreNamed) {
  Scenario s = small_scenario();
  s.world = World{};
  EXPECT_EQ(check_world_not_empty(s), "world: the world is empty (no room, box, wall, marker or polygon)");
  EXPECT_EQ(validate_scenario(s), check_world_not_empty(s));

  s = small_scenario();
  s.agents[1].intrinsics.fx = 0.0;
  EXPECT_NE(validate_scenario(s).find("agents[1] ('human').intrinsics: fx"), std::string::npos) << validate_scenario(s);
  s = small_scenario();
  s.agents[1].frame_rate_hz = -1;
  EXPECT_NE(validate_scenario(s).find("agents[1] ('human').frame_rate_hz"), std::string::npos);
  s = small_scenario();
  s.agents[1].id = 1;
  EXPECT_NE(validate_scenario(s).find("agents[1] ('human').id: duplicate"), std::string::npos);
  s = small_scenario();
  s.world.boxes[0].size.y() = 0;
  EXPECT_NE(validate_scenario(s).find("world.boxes[0] ('crate').size"), std::string::npos) << validate_scenario(s);
  s = small_scenario();
  s.agents[0].trajectory.speed = -0.5;
  EXPECT_NE(validate_scenario(s).find("agents[0] ('robot1').trajectory.speed"), std::string::npos);
}

}  // namespace
}  // namespace parallax::sim

namespace parallax::sim {
namespace {

TEST(World, PolygonValidationNamesTheProblem) {
  Polygon p;
  p.name = "tile";
  p.vertices_w = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
  EXPECT_EQ(p.validate(), "");
  Polygon q = p;
  q.vertices_w[2].z() = 0.01;
  EXPECT_EQ(q.validate(), "polygon 'tile'.vertices: the vertices are not coplanar");
  q = p;
  q.vertices_w = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.2, 0.2, 0), Vec3(0, 1, 0)};
  EXPECT_EQ(q.validate(), "polygon 'tile'.vertices: the polygon is not convex");
  q = p;
  q.tex_u_w = Vec3(0, 0, 1);
  EXPECT_NE(q.validate().find("tex_u_w/tex_v_w"), std::string::npos);
  World w;
  w.polygons.push_back(q);
  EXPECT_NE(validate_world(w).find("world.polygons[0]: polygon 'tile'"), std::string::npos) << validate_world(w);
}

TEST(World, BuildersProduceValidFacesAndMarkerGeometry) {
  const Room room = make_room(6, 4, 3, 1);
  const auto rp = room_polygons(room);
  ASSERT_EQ(rp.size(), 6u);
  for (const auto& p : rp) EXPECT_EQ(p.validate(), "") << p.name;
  const Box box = make_box("b", 1, 2, 0.4, 0.6, 0.8, 0.3, 2);
  const auto bp = box_polygons(box);
  ASSERT_EQ(bp.size(), 5u);  // no bottom
  double area = 0;
  for (const auto& p : bp) {
    EXPECT_EQ(p.validate(), "") << p.name;
    area += (p.vertices_w[1] - p.vertices_w[0]).cross(p.vertices_w[3] - p.vertices_w[0]).norm();
  }
  EXPECT_NEAR(area, 2 * (0.4 * 0.8 + 0.6 * 0.8) + 0.4 * 0.6, 1e-12);
  EXPECT_TRUE(inside_box(box, Vec3(1, 2, 0.4)));
  EXPECT_FALSE(inside_box(box, Vec3(1, 2, 0.81)));
  World w;
  make_marker_wall(w, "mw", 0, 0, 0.0, 2, 2, 4, 0.5, 3);
  ASSERT_EQ(w.markers.size(), 1u);
  const auto corners = marker_corners_w(w.markers[0]);
  EXPECT_NEAR((corners[1] - corners[0]).norm(), 0.5 * 6 / 8, 1e-12);
  // The marker sits 1 mm in front of the wall (front normal +x at yaw 0).
  EXPECT_NEAR(corners[0].x() - w.walls[0].centre_w.x(), 0.001, 1e-12);
}

}  // namespace
}  // namespace parallax::sim
