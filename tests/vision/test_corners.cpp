// Shi–Tomasi corners with an exclusion mask.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "parallax/vision/corners.hpp"

namespace parallax::vision {
namespace {

// A checkerboard of 40-px squares: interior corners at multiples of 40.
cv::Mat checkerboard() {
  cv::Mat img(240, 320, CV_8UC1);
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) img.at<uchar>(v, u) = ((u / 40 + v / 40) % 2) ? 220 : 30;
  }
  return img;
}

TEST(Corners, FindsCheckerboardCornersNearTheGrid) {
  CornerOptions o;
  o.max_corners = 100;
  o.min_distance = 10;
  o.border = 12;
  const auto corners = detect_corners(checkerboard(), {}, o);
  // interior grid points at least 12 px from the border: u ∈ {40..280}, v ∈ {40..200} → 7 × 5
  ASSERT_EQ(corners.size(), 35u);
  for (const auto& c : corners) {
    const double du = std::abs(c.x() - 40.0 * std::round(c.x() / 40.0));
    const double dv = std::abs(c.y() - 40.0 * std::round(c.y() / 40.0));
    EXPECT_LE(du, 1.0) << c.transpose();
    EXPECT_LE(dv, 1.0) << c.transpose();
  }
}

TEST(Corners, MaskExcludesTrackedFeaturesAndBorder) {
  CornerOptions o;
  o.max_corners = 100;
  o.exclude_radius = 25;
  o.border = 12;
  const std::vector<Vec2> tracked{{120, 120}, {200, 80}};
  const auto corners = detect_corners(checkerboard(), tracked, o);
  EXPECT_EQ(corners.size(), 33u);  // two grid corners masked out
  for (const auto& c : corners) {
    for (const auto& t : tracked) EXPECT_GT((c - t).norm(), 25.0);
    EXPECT_GE(c.x(), 12);
    EXPECT_GE(c.y(), 12);
  }
  const cv::Mat mask = corner_mask(cv::Size(320, 240), tracked, 25, 12);
  EXPECT_EQ(mask.at<uchar>(120, 120), 0);
  EXPECT_EQ(mask.at<uchar>(5, 100), 0);
  EXPECT_EQ(mask.at<uchar>(60, 60), 255);
}

TEST(Corners, RejectsWrongImageType) {
  cv::Mat rgb(100, 100, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(detect_corners(rgb, {}, CornerOptions{}), std::invalid_argument);
  cv::Mat flat(100, 100, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(detect_corners(flat, {}, CornerOptions{}).empty());
}

}  // namespace
}  // namespace parallax::vision
