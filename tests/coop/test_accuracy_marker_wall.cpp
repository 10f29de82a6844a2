// The seed's experiment (its result: 12 of 30 discarded) on marker_wall.pbtxt: 30 robot features on the marker wall
// (the plane x = 3) with perturbed depths; those inside the common region are matched in the human keyframe and
// triangulated; the corrected points lie on the plane.
#include <iostream>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "sim_pair.hpp"

#include "parallax/config/scenario.hpp"
#include "parallax/coop/draw.hpp"
#include "parallax/geometry/so3.hpp"

using namespace parallax;

namespace {

/// RMS distance of points to their least-squares plane.
double plane_fit_rms(const std::vector<Vec3>& pts) {
  Vec3 c = Vec3::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  Eigen::MatrixXd A(pts.size(), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) A.row(i) = (pts[i] - c).transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
  return svd.singularValues()(2) / std::sqrt(static_cast<double>(pts.size()));
}

/// marker_wall frame 150 for both cameras, 30 robot features (σ_ρ = 0.3 ρ, seed 250).
test::SimPair frame150_pair(const coop::CoopOptions& o) {
  const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt");
  auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
  test::SimPairOptions so;
  so.max_features = 30;
  so.rel_sigma = 0.3;
  so.robot_frame = so.human_frame = 150;
  so.seed = 250;
  return test::make_sim_pair(file.scenario, renderer, so, o.brief);
}

}  // namespace

TEST(AccuracyMarkerWall, CorrectedFeaturesLieOnTheMarkerPlane) {
  const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt");
  auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
  coop::CoopOptions o;
  test::SimPairOptions so;
  so.max_features = 30;
  so.rel_sigma = 0.3;
  so.keep = [](const Vec3& p) { return std::abs(p.x() - 3.0) < 0.01; };
  for (bool reported : {false, true}) {
    so.reported_human_pose = reported;
    for (int frame : {0, 150, 300}) {
      so.robot_frame = so.human_frame = frame;
      so.seed = 100 + frame;
      const test::SimPair p = test::make_sim_pair(file.scenario, renderer, so, o.brief);
      ASSERT_EQ(p.robot.features.size(), 30u);
      for (const auto& t : p.truth) ASSERT_NEAR(t.p_w.x(), 3.0, 0.01);
      coop::CoopDiagnostics d;
      const LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
      std::vector<Vec3> before, after;
      for (const auto& t : p.truth) before.push_back(t.p_est_w);
      double max_err = 0;
      for (std::size_t i = 0; i < u.matches.size(); ++i) {
        if (u.matches[i].status != MatchStatus::kInitialized) continue;
        after.push_back(u.matches[i].p_w);
        if ((u.matches[i].uv_second - p.truth[i].uv2).norm() > 2.0) {
          std::cout << "    wrong match: feature " << i << " error " << (u.matches[i].uv_second - p.truth[i].uv2).norm()
                    << " px, cost " << d.features[i].best_cost << " second " << d.features[i].second_cost << " pixels "
                    << d.features[i].pixels << " 3-D error " << (u.matches[i].p_w - p.truth[i].p_w).norm() << " m\n";
        }
        max_err = std::max(max_err, (u.matches[i].p_w - p.truth[i].p_w).norm());
      }
      const test::MatchScore s = test::score(p, u, o.min_parallax_rad);
      const double rms_before = plane_fit_rms(before);
      std::cout << "[ marker_wall ] human pose " << (reported ? "reported" : "true") << ", frame " << frame
                << ": initialized " << after.size() << "/30 (correct " << s.correct << "); discarded:";
      for (int k = 1; k < kMatchStatusCount; ++k) {
        if (d.status_counts[k]) std::cout << " " << to_string(static_cast<MatchStatus>(k)) << "=" << d.status_counts[k];
      }
      const double rms_after = after.size() >= 3 ? plane_fit_rms(after) : std::nan("");
      std::cout << "; plane RMS before " << rms_before << " m, after " << rms_after << " m (x" << rms_before / rms_after
                << "), max 3-D error " << max_err << " m\n";
      if (reported) {
        const auto& vd = d.views.at(0);
        const Vec3 err_before =
            geometry::so3_log(p.T_w_human_true.rotation() * p.human.pose.T_w_c.rotation().transpose());
        const Vec3 err_after =
            geometry::so3_log(p.T_w_human_true.rotation() * u.views.at(0).pose.T_w_c.rotation().transpose());
        std::cout << "    alignment: " << (vd.aligned ? "applied" : "not applied") << ", " << vd.align_inliers << "/"
                  << vd.align_matches << " matches, residual " << vd.align_residual_px << " px; rotation error "
                  << err_before.norm() * 1e3 << " -> " << err_after.norm() * 1e3 << " mrad, position error "
                  << (p.T_w_human_true.translation() - p.human.pose.T_w_c.translation()).norm() * 1e3 << " -> "
                  << (p.T_w_human_true.translation() - u.views.at(0).pose.T_w_c.translation()).norm() * 1e3 << " mm\n";
      }
      // The seed's setting: the second camera's pose is known. With the human's noisy reported
      // pose (σ 2 cm, 0.01 rad) the view alignment (CoopOptions::align_views) must bring it
      // back to the same order: without it the plane RMS improved only ×3–×5.
      ASSERT_GE(after.size(), 10u) << "too few matches to fit a plane";
      EXPECT_GE(rms_before / rms_after, 10.0);
      if (reported) {
        EXPECT_TRUE(d.views.at(0).aligned);
      }
    }
  }
}

// A service prepares each human image once and passes it in: the result must be identical to
// preparing it inside initialize(); a prepared image of the wrong size is refused.
TEST(Initializer, PreparedViewsGiveTheSameUpdate) {
  const coop::CoopOptions o;
  const test::SimPair p = frame150_pair(o);
  const std::vector<HumanKeyframe> views{p.human};
  const LandmarkUpdate a = coop::initialize(p.robot, views, o);
  const auto image = std::make_shared<const coop::ViewImage>(coop::prepare_view_image(p.human.image, o));
  const LandmarkUpdate b = coop::initialize(p.robot, views, {image}, o);
  ASSERT_EQ(a.matches.size(), b.matches.size());
  int initialized = 0;
  for (std::size_t i = 0; i < a.matches.size(); ++i) {
    EXPECT_EQ(a.matches[i].status, b.matches[i].status) << i;
    EXPECT_EQ(a.matches[i].uv_second, b.matches[i].uv_second) << i;
    EXPECT_EQ(a.matches[i].p_w, b.matches[i].p_w) << i;
    initialized += a.matches[i].status == MatchStatus::kInitialized;
  }
  EXPECT_GT(initialized, 10);
  const auto small =
      std::make_shared<const coop::ViewImage>(coop::prepare_view_image(cv::Mat(10, 10, CV_8UC1, cv::Scalar(1)), o));
  EXPECT_THROW(coop::initialize(p.robot, views, {small}, o), std::invalid_argument);
  EXPECT_THROW(coop::initialize(p.robot, views, {image, image}, o), std::invalid_argument);
}

namespace {
/// True if some pixel within `r` px of (x, y) has this BGR colour (±60 per channel: lines
/// are anti-aliased).
bool colour_near(const cv::Mat& img, double x, double y, int r, const cv::Vec3b& bgr) {
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      const int u = static_cast<int>(std::lround(x)) + dx, v = static_cast<int>(std::lround(y)) + dy;
      if (u < 0 || v < 0 || u >= img.cols || v >= img.rows) continue;
      const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
      if (std::abs(p[0] - bgr[0]) <= 60 && std::abs(p[1] - bgr[1]) <= 60 && std::abs(p[2] - bgr[2]) <= 60) return true;
    }
  }
  return false;
}
}  // namespace

// The match picture (parallax match --draw, the initializer's match.png): both images side by
// side, a green mark at every match in both, red at every other feature, a caption band.
TEST(Draw, MatchPictureMarksEveryFeatureWhereItIs) {
  const coop::CoopOptions o;
  const test::SimPair p = frame150_pair(o);
  ASSERT_FALSE(p.robot.image.empty());
  coop::CoopDiagnostics d;
  const LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
  ASSERT_EQ(coop::best_view(u), 0);
  const cv::Mat pic = coop::draw_match(p.robot, p.human, 0, u, d, "caption");
  const int w1 = p.robot.image.cols;
  ASSERT_EQ(pic.type(), CV_8UC3);
  EXPECT_EQ(pic.cols, w1 + p.human.image.cols);
  EXPECT_EQ(pic.rows, std::max(p.robot.image.rows, p.human.image.rows) + 20);
  const cv::Vec3b green(0, 255, 0), red(0, 0, 255);
  int matched = 0, other = 0;
  for (std::size_t i = 0; i < u.matches.size(); ++i) {
    const Vec2& uv1 = p.robot.features[i].uv;
    if (u.matches[i].status == MatchStatus::kInitialized) {
      ++matched;
      EXPECT_TRUE(colour_near(pic, uv1.x(), uv1.y(), 4, green)) << i;
      EXPECT_TRUE(colour_near(pic, u.matches[i].uv_second.x() + w1, u.matches[i].uv_second.y(), 4, green)) << i;
    } else {
      ++other;
      EXPECT_TRUE(colour_near(pic, uv1.x(), uv1.y(), 4, red)) << i;
    }
  }
  EXPECT_GT(matched, 10);
  // Away from every drawing the robot half is the robot image, in gray.
  const cv::Vec3b corner = pic.at<cv::Vec3b>(2, 2);
  EXPECT_EQ(corner[0], p.robot.image.at<std::uint8_t>(2, 2));
  EXPECT_EQ(corner[1], corner[0]);
  RobotKeyframe no_image = p.robot;
  no_image.image = cv::Mat();
  EXPECT_THROW(coop::draw_match(no_image, p.human, 0, u, d), std::invalid_argument);
  LandmarkUpdate short_update = u;
  short_update.matches.pop_back();
  EXPECT_THROW(coop::draw_match(p.robot, p.human, 0, short_update, d), std::invalid_argument);
  std::cout << "[ draw ] " << matched << " matched, " << other << " other features marked\n";
}
