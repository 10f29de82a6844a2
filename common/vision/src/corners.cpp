#include "parallax/vision/corners.hpp"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace parallax::vision {

cv::Mat corner_mask(const cv::Size& size, const std::vector<Vec2>& exclude, double exclude_radius, int border) {
  cv::Mat mask(size, CV_8UC1, cv::Scalar(0));
  if (size.width > 2 * border && size.height > 2 * border) {
    mask(cv::Rect(border, border, size.width - 2 * border, size.height - 2 * border)).setTo(255);
  }
  const int r = static_cast<int>(std::ceil(exclude_radius));
  for (const auto& uv : exclude) {
    if (!uv.allFinite()) continue;
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))), r,
               cv::Scalar(0), cv::FILLED);
  }
  return mask;
}

std::vector<Vec2> detect_corners(const cv::Mat& gray, const std::vector<Vec2>& exclude, const CornerOptions& o) {
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("detect_corners: image must be CV_8UC1");
  std::vector<Vec2> out;
  if (o.max_corners <= 0) return out;
  const cv::Mat mask = corner_mask(gray.size(), exclude, o.exclude_radius, o.border);
  if (cv::countNonZero(mask) == 0) return out;
  std::vector<cv::Point2f> pts;
  cv::goodFeaturesToTrack(gray, pts, o.max_corners, o.quality_level, o.min_distance, mask, o.block_size,
                          /*useHarrisDetector=*/false);
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(p.x, p.y);
  return out;
}

}  // namespace parallax::vision
