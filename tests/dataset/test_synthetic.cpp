// SyntheticSource on the shipped scenarios: every agent renders a textured frame with exact
// depth and ground truth; the known target is in view of each robot's first frame; a human
// sees what the robots look at; a simulated human's dataset folder plays back its reported
// pose through its camera file.
#include <cmath>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/open_source.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/geometry/camera.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> shipped_scenarios() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path(PARALLAX_SOURCE_DIR) / "deploy" / "scenarios")) {
    if (e.path().extension() == ".pbtxt") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool projects_inside(const sim::AgentSpec& a, const geometry::SE3& T_w_c, const Vec3& p_w, double border) {
  const geometry::Camera cam(a.intrinsics);
  Vec2 uv;
  return cam.project(T_w_c.inverse() * p_w, uv) && cam.in_image(uv, border);
}

TEST(SyntheticSource, EveryShippedScenarioRendersOneFramePerAgent) {
  const auto files = shipped_scenarios();
  ASSERT_GE(files.size(), 3u);
  for (const auto& file : files) {
    SCOPED_TRACE(file);
    const config::ScenarioFile s = config::load_scenario(file);
    auto renderer = std::make_shared<const sim::Renderer>(s.scenario.world);
    for (std::size_t i = 0; i < s.scenario.agents.size(); ++i) {
      const sim::AgentSpec& a = s.scenario.agents[i];
      SCOPED_TRACE(a.name);
      SyntheticSource src(s, static_cast<int>(i), renderer, 1);
      EXPECT_EQ(src.size(), 1);
      const auto f = src.next();
      ASSERT_TRUE(f);
      EXPECT_FALSE(src.next());
      ASSERT_EQ(f->gray.type(), CV_8UC1);
      EXPECT_EQ(f->gray.cols, a.intrinsics.width);
      EXPECT_EQ(f->gray.rows, a.intrinsics.height);
      // Textured everywhere: a room surrounds every camera, so every pixel hits a surface.
      ASSERT_EQ(f->depth.type(), CV_32FC1);
      EXPECT_EQ(cv::countNonZero(f->depth > 0), f->depth.rows * f->depth.cols);
      cv::Scalar mean, stddev;
      cv::meanStdDev(f->gray, mean, stddev);
      EXPECT_GT(stddev[0], 20.0) << "image has too little texture for feature tracking";
      ASSERT_TRUE(f->T_w_c);
      EXPECT_LT((f->T_w_c->translation() - sim::true_pose(a, 0).translation()).norm(), 1e-12);
      EXPECT_EQ(f->known_pose.has_value(), a.role == AgentRole::kHuman);
      EXPECT_EQ(src.camera().known_pose.has_value(), a.role == AgentRole::kHuman);
      // The camera centre agrees with the depth map: the central pixel's depth is the distance
      // along the optical axis to the first surface, which must be positive and inside the room.
      const double d = f->depth.at<float>(a.intrinsics.height / 2, a.intrinsics.width / 2);
      EXPECT_GT(d, 0.2);
      EXPECT_LT(d, 20.0);
    }
  }
}

/// Is p_w seen (not occluded) in a rendered frame? Its pixel must be in the image and the
/// rendered depth there must be p_w's own depth (within 1 cm + 1 %).
bool visible(const sim::AgentSpec& a, const Frame& f, const Vec3& p_w, double border) {
  const geometry::Camera cam(a.intrinsics);
  const Vec3 p_c = f.T_w_c->inverse() * p_w;
  Vec2 uv;
  if (!cam.project(p_c, uv) || !cam.in_image(uv, border)) return false;
  const float d = f.depth.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
  return std::abs(d - p_c.z()) < 0.01 + 0.01 * p_c.z();
}

TEST(SyntheticSource, KnownTargetVisibleAtStartAndHumansSeeWhatRobotsLookAt) {
  for (const auto& file : shipped_scenarios()) {
    SCOPED_TRACE(file);
    const config::ScenarioFile s = config::load_scenario(file);
    auto renderer = std::make_shared<const sim::Renderer>(s.scenario.world);
    for (std::size_t i = 0; i < s.scenario.agents.size(); ++i) {
      const sim::AgentSpec& r = s.scenario.agents[i];
      if (r.role != AgentRole::kRobot) continue;
      SCOPED_TRACE(r.name);
      const auto& target = s.options[i].known_target;
      const Frame f0 = SyntheticSource(s, static_cast<int>(i), renderer).frame(0);
      if (s.scenario.name == "no_target") {
        EXPECT_TRUE(target.points_w.empty()) << "no_target's robot has no known target";
      } else {
        ASSERT_EQ(target.points_w.size(), 4u);
        // The marker's black-square corners, pulled 5 % towards its centre (a corner pixel
        // itself borders the white quiet zone of the same plane, either is fine).
        Vec3 centre = Vec3::Zero();
        for (const Vec3& c : target.points_w) centre += c / 4.0;
        for (const Vec3& c : target.points_w) {
          EXPECT_TRUE(visible(r, f0, c + 0.05 * (centre - c), 10.0)) << "known target occluded or out of view";
        }
      }
      // What the robot looks at: the point on its optical axis at its look target's distance
      // (at most 4 m: a target far behind a wall only sets a direction).
      auto look_point = [&](int k) {
        const geometry::SE3 T = sim::true_pose(r, k);
        const double d = r.trajectory.look == sim::LookMode::kAtTarget
                             ? std::min(4.0, (Vec3(r.trajectory.target_w) - T.translation()).norm())
                             : 4.0;
        return Vec3(T * Vec3(0, 0, d));
      };
      for (std::size_t j = 0; j < s.scenario.agents.size(); ++j) {
        const sim::AgentSpec& h = s.scenario.agents[j];
        if (h.role != AgentRole::kHuman) continue;
        for (int k : {0, sim::num_frames(h) / 2, sim::num_frames(h) - 1}) {
          EXPECT_TRUE(projects_inside(h, sim::true_pose(h, k), look_point(std::min(k, sim::num_frames(r) - 1)), 40.0))
              << h.name << " frame " << k;
        }
      }
    }
  }
}

TEST(SyntheticSource, HumanDatasetPlaysBackReportedPose) {
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / "synthetic_human";
  fs::remove_all(dir);
  const config::ScenarioFile s =
      config::load_scenario((fs::path(PARALLAX_SOURCE_DIR) / "deploy/scenarios/marker_wall.pbtxt").string());
  const int h = s.require_agent("human-1");
  auto renderer = std::make_shared<const sim::Renderer>(s.scenario.world);
  SyntheticSource src(s, h, renderer, 3);
  std::vector<Frame> frames;
  {
    TumDatasetWriter w(dir, src.camera(), {.write_depth = true, .depth_format = DepthFormat::kTiff32f});
    while (auto f = src.next()) {
      w.write(*f);
      frames.push_back(*f);
    }
  }
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_TRUE(fs::exists(dir / "reported_pose.txt"));
  TumDatasetSource back(dir);
  ASSERT_TRUE(back.camera().known_pose);
  const double sp = s.scenario.agents[static_cast<std::size_t>(h)].reported_pose_noise.position_sigma;
  EXPECT_DOUBLE_EQ(back.camera().known_pose->cov(0, 0), sp * sp);
  for (const Frame& f : frames) {
    const auto g = back.next();
    ASSERT_TRUE(g);
    EXPECT_EQ(g->stamp, f.stamp);
    EXPECT_EQ(cv::norm(g->gray, f.gray, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(g->depth, f.depth, cv::NORM_INF), 0.0);
    ASSERT_TRUE(g->known_pose && f.known_pose);
    EXPECT_LT((g->known_pose->T_w_c.translation() - f.known_pose->T_w_c.translation()).norm(), 1e-9);
    EXPECT_LT(g->known_pose->T_w_c.quaternion().angularDistance(f.known_pose->T_w_c.quaternion()), 1e-9);
    // The reported pose is not the truth (noise σ = 2 cm), the ground truth is.
    EXPECT_GT((g->known_pose->T_w_c.translation() - f.T_w_c->translation()).norm(), 1e-6);
    EXPECT_LT((g->T_w_c->translation() - f.T_w_c->translation()).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace parallax::dataset

namespace parallax::dataset {
namespace {

TEST(OpenFrameSource, PicksTheSourceKind) {
  namespace fs = std::filesystem;
  const std::string scenario = (fs::path(PARALLAX_SOURCE_DIR) / "deploy/scenarios/marker_wall.pbtxt").string();
  auto a = open_frame_source(scenario, {.agent = "", .camera_file = "", .max_frames = 2});
  EXPECT_THAT(a->describe(), ::testing::HasSubstr("synthetic camera 'robot-1'"));  // first robot by default
  EXPECT_EQ(a->size(), 2);
  auto h = open_frame_source(scenario, {.agent = "human-1", .camera_file = "", .max_frames = 1});
  EXPECT_TRUE(h->camera().known_pose.has_value());
  EXPECT_THROW(open_frame_source(scenario, {.agent = "nobody", .camera_file = "", .max_frames = 1}), ConfigError);
  // A folder is a TUM dataset: write one frame, open it back.
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / "open_source";
  fs::remove_all(dir);
  {
    TumDatasetWriter w(dir, a->camera());
    w.write(*a->next());
  }
  auto t = open_frame_source(dir.string());
  EXPECT_THAT(t->describe(), ::testing::HasSubstr("TUM dataset"));
  EXPECT_EQ(t->size(), 1);
  // A video needs a camera file.
  EXPECT_THROW(open_frame_source("/tmp/some_video.mp4"), ConfigError);
}

}  // namespace
}  // namespace parallax::dataset
