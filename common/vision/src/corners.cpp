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

std::vector<Vec2> detect_corners(const cv::Mat& gray, const std::vector<Vec2>& exclude, const CornerOptions& o,
                                 const cv::Rect& roi_in) {
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("detect_corners: image must be CV_8UC1");
  std::vector<Vec2> out;
  if (o.max_corners <= 0) return out;
  const cv::Rect full(0, 0, gray.cols, gray.rows);
  const cv::Rect roi = roi_in.area() > 0 ? (roi_in & full) : full;
  if (roi.area() == 0) return out;
  // mask of the region: border of the full image, discs around tracked pixels (shifted)
  cv::Mat mask(roi.size(), CV_8UC1, cv::Scalar(0));
  const cv::Rect inner = cv::Rect(o.border, o.border, gray.cols - 2 * o.border, gray.rows - 2 * o.border) & roi;
  if (inner.area() == 0) return out;
  mask(inner - roi.tl()).setTo(255);
  const int r = static_cast<int>(std::ceil(o.exclude_radius));
  for (const auto& uv : exclude) {
    if (!uv.allFinite()) continue;
    const cv::Point c(static_cast<int>(std::lround(uv.x())) - roi.x, static_cast<int>(std::lround(uv.y())) - roi.y);
    if (c.x < -r || c.y < -r || c.x > roi.width + r || c.y > roi.height + r) continue;
    cv::circle(mask, c, r, cv::Scalar(0), cv::FILLED);
  }
  if (cv::countNonZero(mask) == 0) return out;
  std::vector<cv::Point2f> pts;
  cv::goodFeaturesToTrack(gray(roi), pts, o.max_corners, o.quality_level, o.min_distance, mask, o.block_size,
                          /*useHarrisDetector=*/false);
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(p.x + roi.x, p.y + roi.y);
  return out;
}

}  // namespace parallax::vision
