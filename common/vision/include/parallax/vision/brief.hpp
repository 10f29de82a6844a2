#pragma once
/// Steered BRIEF (Calonder, Lepetit, Strecha, Fua, "BRIEF: Binary Robust Independent
/// Elementary Features", ECCV 2010; steering as in ORB, Rublee et al., ICCV 2011), the
/// descriptor of the cooperative initializer (docs/method.md, "Stage 3: scorers"):
///
///  1. Smooth the image once with a Gaussian (σ = smoothing_sigma, default 2 px).
///  2. A fixed list of 256 point pairs (x_i, y_i) is drawn once from an isotropic Gaussian
///     N(0, pair_variance_factor·S²·I) (default S²/25: the BRIEF paper's G II; the seed's slide
///     writes S²/10 — configurable), clipped to the S×S patch, with a fixed seed (mt19937).
///  3. Bit i of the descriptor of patch p is τ(p; x_i, y_i) = 1 if p(x_i) < p(y_i), else 0.
///  4. Steering: the pairs are rotated by the in-plane angle a (image x-axis towards the
///     y-axis, i.e. clockwise on screen since y points down): x' = R(a)·x. Pixels are read
///     with bilinear interpolation, so a rotated patch is sampled at the rotated points and a
///     descriptor of an image rotated by a about uv, described with angle a, equals the
///     unrotated descriptor up to interpolation.
///  5. Cost: the Hamming distance (the seed's norm-1 on bits), std::popcount over four
///     uint64 words. With -march=x86-64-v2 (PARALLAX_ISA) this compiles to the POPCNT
///     instruction (inline; checked with objdump: popcnt in the matcher, initializer.cpp.o).
///
/// describe() returns false when any rotated sample (plus the bilinear neighbour) would leave
/// the image; radius() is the distance from uv that the unrotated-or-rotated patch can reach.
#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/types.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::vision {

struct BriefOptions {
  int patch_size = 31;           ///< S, odd, ≥ 5
  double smoothing_sigma = 2.0;  ///< Gaussian σ in pixels (≤ 0: no smoothing)
  std::uint32_t seed = 0x9E3779B9u;
  double pair_variance_factor = 1.0 / 25.0;  ///< pair coordinates ~ N(0, factor·S²)
  /// describe_many*() at integer pixels (the discretised segment) reads the mapped pair
  /// points at the nearest pixel (as ORB does with its rotated pattern) instead of bilinearly:
  /// 2 loads per bit instead of 8 multiply-adds. Unmapped (A = I) pairs are integers, so the
  /// robot's descriptors are the same either way.
  bool nearest_on_integer_pixels = true;
  /// With nearest sampling, describe_many*() describes up to eight neighbouring pixels of one
  /// row in one pass (AVX2 builds; bit-identical). false: one pixel at a time (the baseline
  /// bench_coop measures it against).
  bool row_batches = true;
};

class Brief {
 public:
  static constexpr int kBits = 256;

  /// Throws std::invalid_argument for an even or too small patch size.
  explicit Brief(const BriefOptions& options = {});

  /// Gaussian smoothing of a CV_8UC1 image, once per image. Returns a CV_32F image (so
  /// the bilinear samples keep sub-grey-level precision). Throws std::invalid_argument for
  /// an empty or non-CV_8UC1 image.
  cv::Mat smooth(const cv::Mat& gray) const;
  /// smooth() of the half-resolution image (cv::pyrDown: pixel uv of `gray` is 0.5·uv there),
  /// for the half-scale descriptor a feature also carries (describe_half()).
  cv::Mat smooth_half(const cv::Mat& gray) const;
  /// BRIEF at 0.5·uv of a smooth_half()ed image (unrotated): the feature as a camera that sees
  /// it at about half the scale would.
  bool describe_half(const cv::Mat& smoothed_half, const Vec2& uv, Descriptor& out) const {
    return describe(smoothed_half, 0.5 * uv, 0.0, out);
  }

  /// Steered BRIEF at uv of a smooth()ed image, sampling pairs rotated by angle_rad. false
  /// if the rotated patch leaves the image (or uv / angle is not finite).
  bool describe(const cv::Mat& smoothed, const Vec2& uv, double angle_rad, Descriptor& out) const;

  /// Same, on a batch of pixels sharing one angle (the pairs are rotated once); ok[i] tells
  /// whether out[i] is valid. out and ok are resized to uvs.size().
  void describe_many(const cv::Mat& smoothed, const std::vector<Vec2>& uvs, double angle_rad,
                     std::vector<Descriptor>& out, std::vector<std::uint8_t>& ok) const;

  /// Generalised steering: the pairs are mapped by a 2×2 matrix A (x' = A·x) — the local
  /// affine map from image 1 to image 2 predicted from the poses (rotation, scale and
  /// foreshortening). describe(…, a, …) is describe_affine(…, R(a), …). The patch reaches
  /// radius(A) pixels from uv.
  bool describe_affine(const cv::Mat& smoothed, const Vec2& uv, const Mat2& A, Descriptor& out) const;
  void describe_many_affine(const cv::Mat& smoothed, const std::vector<Vec2>& uvs, const Mat2& A,
                            std::vector<Descriptor>& out, std::vector<std::uint8_t>& ok) const;
  int radius(const Mat2& A) const;
  static bool is_rotation(const Mat2& A);

  /// Hamming distance in bits (hardware popcount).
  static int distance(const Descriptor& a, const Descriptor& b) {
    std::uint64_t wa[4], wb[4];
    std::memcpy(wa, a.data(), sizeof(wa));
    std::memcpy(wb, b.data(), sizeof(wb));
    return std::popcount(wa[0] ^ wb[0]) + std::popcount(wa[1] ^ wb[1]) + std::popcount(wa[2] ^ wb[2]) +
           std::popcount(wa[3] ^ wb[3]);
  }

  /// Pixels needed around uv for any angle: max |pair point| + 1 (bilinear neighbour).
  int radius() const { return radius_; }

  const BriefOptions& options() const { return options_; }
  /// The unrotated pairs (x_i, y_i), i = 0..255, as 4-vectors (x_i.u, x_i.v, y_i.u, y_i.v).
  const std::vector<Eigen::Vector4f>& pairs() const { return pairs_; }

 private:
  BriefOptions options_;
  std::vector<Eigen::Vector4f> pairs_;
  int radius_ = 0;
  std::uint64_t id_ = 0;  ///< per construction (copies share it: same pairs), keys the per-thread table cache
};

}  // namespace parallax::vision
