// A camera's pose from ArUco markers: exact recovery from exact corners, the propagated
// covariance against the Monte-Carlo scatter of noisy corners (NEES), detection on a drawn
// marker, refusals, and the marker map's validation.
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "parallax/geometry/so3.hpp"
#include "parallax/vision/marker_pose.hpp"

namespace parallax::vision {
namespace {

using ::testing::HasSubstr;

geometry::CameraIntrinsics distorted() {
  geometry::CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 520;
  k.fy = 515;
  k.cx = 322;
  k.cy = 238;
  k.model = geometry::DistortionModel::kRadTan;
  k.distortion = {-0.12, 0.03, 2e-4, -1e-4, 0};
  return k;
}

/// A marker on the plane x = 3 facing −x (as on the marker wall), 0.6 m black square.
MapMarker wall_marker(int id, double y, double z, double size = 0.6) {
  // Seen from a camera at x < 3 looking along +x, the marker's right is world −y and its up
  // world +z, so its z (out of the marker) is −x.
  Mat3 R;
  R.col(0) = Vec3(0, -1, 0);
  R.col(1) = Vec3(0, 0, 1);
  R.col(2) = R.col(0).cross(R.col(1));
  return {id, size, geometry::SE3(R, Vec3(3, y, z))};
}

/// A camera at c looking at `target` (z forward, x right, y down).
geometry::SE3 look_at(const Vec3& c, const Vec3& target) {
  const Vec3 z = (target - c).normalized();
  const Vec3 x = z.cross(Vec3(0, 0, 1)).normalized();
  const Vec3 y = z.cross(x);
  Mat3 R;
  R << x, y, z;
  return geometry::SE3(R, c);
}

std::vector<MarkerDetection> project(const MarkerMap& map, const geometry::Camera& cam, const geometry::SE3& T_w_c,
                                     double sigma, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, sigma);
  std::vector<MarkerDetection> out;
  for (const auto& m : map.markers) {
    MarkerDetection d;
    d.id = m.id;
    const auto cw = marker_corners_w(m);
    for (std::size_t k = 0; k < 4; ++k) {
      Vec2 uv;
      EXPECT_TRUE(cam.project(T_w_c.inverse() * cw[k], uv));
      d.corners[k] = uv + (sigma > 0 ? Vec2(n(rng), n(rng)) : Vec2::Zero());
    }
    out.push_back(d);
  }
  return out;
}

Vec6 pose_error(const geometry::SE3& est, const geometry::SE3& truth) {
  Vec6 e;
  e.head<3>() = est.translation() - truth.translation();
  e.tail<3>() = geometry::so3_log(est.rotation() * truth.rotation().transpose());  // R = exp(δθ) R̂
  return e;
}

TEST(MarkerPose, ExactCornersGiveTheExactPose) {
  const geometry::Camera cam(distorted());
  const MarkerMap map{{wall_marker(3, 0.2, 1.2)}};
  const auto T = look_at(Vec3(0.4, 1.1, 1.6), Vec3(3, 0.1, 1.1));
  std::mt19937 rng(1);
  const auto pose = pose_from_markers(project(map, cam, T, 0.0, rng), cam, map);
  ASSERT_TRUE(pose);
  EXPECT_LT(pose_error(pose->T_w_c, T).norm(), 1e-9);
  EXPECT_LT(pose->rms_px, 1e-9);
  EXPECT_EQ(pose->markers, 1);
}

/// The covariance is what the corner noise does to the pose: the mean NEES of many noisy
/// trials is that of a χ²(6) variable. N = 2000 trials: the mean's 99.9 % interval is
/// 6 ± 3.29 · sqrt(12 / N) = [5.74, 6.26].
void expect_consistent(const MarkerMap& map, const geometry::SE3& T, double sigma, unsigned seed) {
  const geometry::Camera cam(distorted());
  MarkerPoseOptions o;
  o.corner_sigma_px = sigma;
  std::mt19937 rng(seed);
  const int n = 2000;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto pose = pose_from_markers(project(map, cam, T, sigma, rng), cam, map, o);
    ASSERT_TRUE(pose) << "trial " << i;
    const Vec6 e = pose_error(pose->T_w_c, T);
    sum += e.dot(pose->cov.ldlt().solve(e));
  }
  const double mean = sum / n;
  std::cout << map.markers.size() << " marker(s), sigma " << sigma << " px: mean NEES " << mean << "\n";
  EXPECT_GT(mean, 5.74);
  EXPECT_LT(mean, 6.26);
}

TEST(MarkerPose, CovarianceMatchesTheScatterOneMarker) {
  expect_consistent(MarkerMap{{wall_marker(3, 0.2, 1.2)}}, look_at(Vec3(0.8, 1.0, 1.6), Vec3(3, 0.1, 1.1)), 0.5, 11);
}

TEST(MarkerPose, CovarianceMatchesTheScatterTwoMarkers) {
  const MarkerMap map{{wall_marker(3, 0.6, 1.2), wall_marker(7, -0.7, 0.8, 0.4)}};
  expect_consistent(map, look_at(Vec3(0.2, 0.9, 1.5), Vec3(3, 0.0, 1.0)), 1.0, 12);
}

TEST(MarkerPose, UnknownAmbiguousOrTinyMarkersAreNotUsed) {
  const geometry::Camera cam(distorted());
  const MarkerMap map{{wall_marker(3, 0.2, 1.2)}};
  const auto T = look_at(Vec3(0.4, 1.1, 1.6), Vec3(3, 0.1, 1.1));
  std::mt19937 rng(2);
  auto d = project(map, cam, T, 0.0, rng);
  d[0].id = 4;  // not in the map
  EXPECT_FALSE(pose_from_markers(d, cam, map));
  d = project(map, cam, T, 0.0, rng);
  d.push_back(d[0]);  // the same id twice: which one is the marker?
  EXPECT_FALSE(pose_from_markers(d, cam, map));
  MarkerPoseOptions o;
  o.min_side_px = 1e4;
  EXPECT_FALSE(pose_from_markers(project(map, cam, T, 0.0, rng), cam, map, o));
  // Corners that fit no pose (one moved 40 px): refused by the residual.
  d = project(map, cam, T, 0.0, rng);
  d[0].corners[2] += Vec2(40, -25);
  EXPECT_FALSE(pose_from_markers(d, cam, map));
}

TEST(MarkerPose, DetectsADrawnMarkerAtItsCorners) {
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Mat marker;
  cv::aruco::drawMarker(dict, 17, 120, marker, 1);
  cv::Mat img(300, 400, CV_8UC1, cv::Scalar(255));
  marker.copyTo(img(cv::Rect(150, 90, 120, 120)));
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.6);
  const auto ds = detect_markers(img);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].id, 17);
  // Pixel centres: the square spans [150, 270) → corners at 149.5 and 269.5.
  const Vec2 want[4] = {{149.5, 89.5}, {269.5, 89.5}, {269.5, 209.5}, {149.5, 209.5}};
  for (std::size_t k = 0; k < 4; ++k) EXPECT_LT((ds[0].corners[k] - want[k]).norm(), 0.75) << k;
}

TEST(MarkerMap, ValidationNamesTheMarker) {
  MarkerMap m{{wall_marker(3, 0, 1), wall_marker(3, 1, 1)}};
  EXPECT_THAT(m.validate(), HasSubstr("markers[1] (id 3).id: duplicate id"));
  m.markers[1].id = 50;
  EXPECT_THAT(m.validate(), HasSubstr("markers[1] (id 50).id: must be in [0, 49]"));
  m.markers[1].id = 4;
  m.markers[1].size = 0;
  EXPECT_THAT(m.validate(), HasSubstr("markers[1] (id 4).size: must be > 0"));
  m.markers[1].size = 0.3;
  EXPECT_EQ(m.validate(), "");
}

}  // namespace
}  // namespace parallax::vision
