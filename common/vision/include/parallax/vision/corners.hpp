#pragma once
/// Shi–Tomasi corners (Shi & Tomasi, "Good Features to Track", CVPR 1994: score min(λ1, λ2)
/// of the structure tensor) via cv::goodFeaturesToTrack, restricted by a mask: discs around
/// pixels that are already tracked are excluded, as is a border where a patch would not fit.
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/types.hpp"

namespace parallax::vision {

struct CornerOptions {
  int max_corners = 20;
  double quality_level = 0.01;   ///< relative to the strongest corner (OpenCV semantics)
  double min_distance = 10.0;    ///< px between returned corners
  int block_size = 5;            ///< structure-tensor window
  int border = 12;               ///< px from the image edge kept free
  double exclude_radius = 15.0;  ///< px around every pixel in `exclude`
};

/// Corners sorted by decreasing score, in full-image pixel coordinates. `gray` must be CV_8UC1
/// (else std::invalid_argument). A non-empty `roi` restricts detection to that rectangle
/// (clipped to the image; the border rule still applies to the full image).
std::vector<Vec2> detect_corners(const cv::Mat& gray, const std::vector<Vec2>& exclude, const CornerOptions& options,
                                 const cv::Rect& roi = cv::Rect());

/// The mask used by detect_corners (CV_8UC1, 255 = allowed).
cv::Mat corner_mask(const cv::Size& size, const std::vector<Vec2>& exclude, double exclude_radius, int border);

}  // namespace parallax::vision
