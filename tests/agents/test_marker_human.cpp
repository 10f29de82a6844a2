// A human's pose from the markers it sees, on rendered frames of the marker_wall scenario:
// the scenario world's marker map has the corners the renderer draws, and the pose of each
// frame lies within its propagated covariance of the true pose (NEES); a human configured
// so gets its poses from the markers (open_human_source), a dataset human needs a map.
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "parallax/agent/sources.hpp"
#include "parallax/base/errors.hpp"
#include "parallax/config/marker_map.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/geometry/so3.hpp"
#include "parallax/vision/marker_pose.hpp"

namespace parallax::agent {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kMarkerWall = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt";

TEST(MarkerHuman, TheWorldsMarkerMapHasTheDrawnCorners) {
  const auto s = config::load_scenario(kMarkerWall);
  const auto map = config::marker_map_of(s.scenario.world);
  ASSERT_EQ(map.markers.size(), s.scenario.world.markers.size());
  ASSERT_EQ(map.validate(), "");
  for (std::size_t i = 0; i < map.markers.size(); ++i) {
    const auto want = sim::marker_corners_w(s.scenario.world.markers[i]);
    const auto got = vision::marker_corners_w(map.markers[i]);
    for (std::size_t k = 0; k < 4; ++k) EXPECT_LT((got[k] - want[k]).norm(), 1e-12) << i << "/" << k;
    EXPECT_DOUBLE_EQ(map.markers[i].size, 0.75 * s.scenario.world.markers[i].size);
  }
}

/// Over frames of the marker_wall human (every 4th of 600), the pose from the marker against
/// the true pose: every frame sees the marker, and the error is within the covariance
/// propagated from the default corner σ (0.5 px, a real camera's): the mean NEES (6 dof) is
/// below the 95 % bound of a single χ²(6) variable, 14.45 (the frames' errors share the
/// renderer's systematic corner error, so they are not counted as independent samples), and
/// no frame's NEES exceeds the 99.9 % quantile, 22.46 (a wrong solution of the planar
/// ambiguity would). The rendered corners are more precise than 0.5 px, so the covariance is
/// conservative here (mean NEES printed; docs/results.md).
TEST(MarkerHuman, RenderedFramesGivePosesWithinTheirCovariance) {
  const auto s = config::load_scenario(kMarkerWall);
  const int human = s.require_agent("human-1");
  dataset::SyntheticSource src(s, human);
  const geometry::Camera cam(src.camera().intrinsics);
  const auto map = config::marker_map_of(s.scenario.world);
  double sum = 0.0, pos = 0.0, rot = 0.0, worst = 0.0;
  int n = 0, missed = 0;
  while (auto f = src.next()) {
    if (f->index % 4 != 0) continue;
    const auto p = vision::pose_from_markers(vision::detect_markers(f->gray), cam, map);
    if (!p) {
      ++missed;
      continue;
    }
    Vec6 e;
    e.head<3>() = p->T_w_c.translation() - f->T_w_c->translation();
    e.tail<3>() = geometry::so3_log(p->T_w_c.rotation() * f->T_w_c->rotation().transpose());
    const double nees = e.dot(p->cov.ldlt().solve(e));
    sum += nees;
    worst = std::max(worst, nees);
    pos += e.head<3>().norm();
    rot += e.tail<3>().norm();
    ++n;
  }
  ASSERT_GT(n, 0);
  std::cout << n << " frames with a pose, " << missed << " without; mean NEES " << sum / n << ", mean error "
            << 1000 * pos / n << " mm, " << rot / n << " rad; largest NEES " << worst << "\n";
  EXPECT_EQ(missed, 0);
  EXPECT_LT(sum / n, 14.45);
  EXPECT_LT(worst, 22.46);
}

TEST(MarkerHuman, AHumanConfiguredForMarkersTakesItsPoseFromThem) {
  CommonArgs args;
  args.scenario = kMarkerWall;
  args.id = 101;
  AgentConfig cfg;
  cfg.human.pose_source = HumanConfig::PoseSource::kMarkers;
  auto h = open_human_source(args, cfg);
  auto f = h.source->next();
  ASSERT_TRUE(f);
  const auto pose = h.pose(*f);
  ASSERT_TRUE(pose);
  EXPECT_LT((pose->T_w_c.translation() - f->T_w_c->translation()).norm(), 0.05);
  // A frame without the marker: no pose.
  dataset::Frame blank = *f;
  blank.gray.setTo(128);
  EXPECT_FALSE(h.pose(blank));
}

TEST(MarkerHuman, ADatasetHumanNeedsAMarkerMap) {
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "agents" / "marker_dataset";
  fs::remove_all(dir);
  fs::create_directories(dir / "rgb");
  std::ofstream(dir / "camera.pbtxt") << "intrinsics { width: 8 height: 6 fx: 10 fy: 10 cx: 3.5 cy: 2.5 }\n";
  std::ofstream(dir / "rgb.txt") << "";
  CommonArgs args;
  args.dataset = dir.string();
  args.id = 101;
  AgentConfig cfg;
  cfg.human.pose_source = HumanConfig::PoseSource::kMarkers;
  try {
    open_human_source(args, cfg);
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("a dataset human needs human.marker_map"));
  }
}

}  // namespace
}  // namespace parallax::agent
