// Ground truth of a landmark's depth is only defined where its patch sees one surface.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "parallax/slam/recorder.hpp"

namespace parallax::slam {
namespace {

/// z-depth of a plane through (0, 0, z0) tilted by `angle` about the camera's y axis, for a
/// pinhole camera with focal length f and principal point column cx = 319.5 (a tilt about y
/// does not depend on the row).
cv::Mat tilted_plane(double z0, double angle, double f = 500) {
  cv::Mat d(480, 640, CV_32FC1);
  const double cx = 319.5;
  const double nx = std::sin(angle), nz = std::cos(angle);  // plane normal (camera frame)
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) {
      const double x = (u - cx) / f;  // ray (x, ·, 1): n·(z·ray) = n·(0, 0, z0)
      d.at<float>(v, u) = static_cast<float>(nz * z0 / (nx * x + nz));
    }
  }
  return d;
}

TEST(RecorderTruth, SteeplySlantedPlaneIsOneSurface) {
  // 80° from fronto-parallel, 3 m away: ~1 % per pixel near the centre.
  const cv::Mat d = tilted_plane(3.0, 80.0 * std::numbers::pi / 180.0);
  EXPECT_FALSE(spans_depth_discontinuity(d, 320, 240, 5));
  EXPECT_FALSE(spans_depth_discontinuity(d, 639, 479, 5));  // window clipped at the image corner
}

TEST(RecorderTruth, OcclusionBoundaryInsideThePatchIsDetected) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(4.5f));         // wall
  d(cv::Rect(0, 0, 640, 200)).setTo(cv::Scalar(2.2f));     // desk edge above row 200
  EXPECT_TRUE(spans_depth_discontinuity(d, 320, 203, 5));  // edge 3 px away: inside an 11×11 patch
  EXPECT_TRUE(spans_depth_discontinuity(d, 320, 196, 5));
  EXPECT_FALSE(spans_depth_discontinuity(d, 320, 206, 5));  // 6 px below: patch all wall
  EXPECT_FALSE(spans_depth_discontinuity(d, 320, 193, 5));  // 7 px above: patch all desk
  // Two surfaces 4 % apart are within the tolerance of one slanted surface.
  d(cv::Rect(0, 0, 640, 200)).setTo(cv::Scalar(4.5f * 0.96f));
  EXPECT_FALSE(spans_depth_discontinuity(d, 320, 203, 5));
}

TEST(RecorderTruth, MissingDepthInsideThePatchIsUndefined) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(3.0f));
  d.at<float>(100, 104) = 0.0f;  // nothing rendered there
  EXPECT_TRUE(spans_depth_discontinuity(d, 100, 100, 5));
  EXPECT_FALSE(spans_depth_discontinuity(d, 100, 90, 5));
}

}  // namespace
}  // namespace parallax::slam
