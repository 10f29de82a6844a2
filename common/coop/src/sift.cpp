#include "parallax/coop/sift.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace parallax::coop {

cv::Ptr<cv::SIFT> make_sift() {
  return cv::SIFT::create(0, 3, 0.04, 10, 1.6, CV_8U);
}

SiftKeypointShape sift_shape(double robot_size, const Mat2& A) {
  SiftKeypointShape s;
  const double scale = std::sqrt(std::abs(A.determinant()));
  s.size = robot_size * (scale > 0 ? scale : 1.0);
  double a = std::atan2(A(1, 0), A(0, 0)) * 180.0 / std::numbers::pi;
  if (a < 0) a += 360.0;
  s.angle_deg = a >= 360.0 ? 0.0 : a;
  s.octave = scale > 0 ? std::clamp(static_cast<int>(std::lround(std::log2(scale))), -1, 3) : 0;
  return s;
}

cv::KeyPoint sift_keypoint(const Vec2& uv, const SiftKeypointShape& shape) {
  cv::KeyPoint kp(static_cast<float>(uv.x()), static_cast<float>(uv.y()), static_cast<float>(shape.size),
                  static_cast<float>(shape.angle_deg));
  kp.octave = shape.octave & 255;  // layer 0 (OpenCV packs octave | layer << 8 | …)
  return kp;
}

int sift_support_radius(const SiftKeypointShape& shape) {
  // OpenCV calcSIFTDescriptor: histogram width 3·scl, scl = size/2, radius √2·width·(4 + 1)/2.
  return static_cast<int>(std::ceil(3.0 * 0.5 * shape.size * std::sqrt(2.0) * 2.5)) + 1;
}

double sift_distance(const std::vector<std::uint8_t>& a, const std::uint8_t* b) {
  double s = 0;
  for (std::size_t i = 0; i < kSiftBytes; ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    s += d * d;
  }
  return std::sqrt(s);
}

std::vector<std::vector<std::uint8_t>> describe_sift_upright(const cv::Mat& gray, const std::vector<Vec2>& uvs,
                                                             double size) {
  std::vector<std::vector<std::uint8_t>> out(uvs.size());
  if (gray.empty() || uvs.empty()) return out;
  std::vector<cv::KeyPoint> kps;
  for (std::size_t i = 0; i < uvs.size(); ++i) {
    if (!uvs[i].allFinite()) continue;
    SiftKeypointShape shape;
    shape.size = size;
    cv::KeyPoint kp = sift_keypoint(uvs[i], shape);
    kp.class_id = static_cast<int>(i);
    kps.push_back(kp);
  }
  cv::Mat desc;
  make_sift()->compute(gray, kps, desc);
  for (int r = 0; r < desc.rows && r < static_cast<int>(kps.size()); ++r) {
    const auto i = static_cast<std::size_t>(kps[static_cast<std::size_t>(r)].class_id);
    out[i].assign(desc.ptr<std::uint8_t>(r), desc.ptr<std::uint8_t>(r) + kSiftBytes);
  }
  return out;
}

}  // namespace parallax::coop
