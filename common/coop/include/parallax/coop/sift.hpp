#pragma once
/// SIFT for the SIFT scorer (coop::ScorerKind::kSift), from OpenCV (cv::SIFT, CV_8U
/// descriptors). The robot describes each feature upright at its pixel with keypoint diameter
/// `size` on the image itself (octave 0); a candidate in image 2 is described with the local
/// map's scale s = √|det A| (diameter s·size, on the pyramid octave round(log₂ s), −1 … 4, so
/// the keypoint covers about as many pixels of its octave as the robot's did) and its
/// rotation a = atan2(A₁₀, A₀₀) (cv::KeyPoint::angle, degrees, clockwise on screen).
#include <cstdint>
#include <vector>

#include <opencv2/features2d.hpp>

#include "parallax/geometry/types.hpp"

namespace parallax::coop {

inline constexpr std::size_t kSiftBytes = 128;

cv::Ptr<cv::SIFT> make_sift();

struct SiftKeypointShape {
  double size = 12.0;  ///< diameter in the image (px)
  double angle_deg = 0.0;
  int octave = 0;
};
SiftKeypointShape sift_shape(double robot_size, const Mat2& A);
cv::KeyPoint sift_keypoint(const Vec2& uv, const SiftKeypointShape& shape);
/// Pixels of the image around the keypoint that its descriptor reads.
int sift_support_radius(const SiftKeypointShape& shape);
/// L2 distance of two 128-byte descriptors.
double sift_distance(const std::vector<std::uint8_t>& a, const std::uint8_t* b);

/// The robot side: the upright descriptor of each uv of a CV_8UC1 image (empty where OpenCV
/// does not describe it). One pyramid for all of them.
std::vector<std::vector<std::uint8_t>> describe_sift_upright(const cv::Mat& gray, const std::vector<Vec2>& uvs,
                                                             double size);

}  // namespace parallax::coop
