#pragma once
/// Image patches for active search (Davison, MonoSLAM; Civera et al. JFR 2010): a patch stored
/// when a feature is initialised, optionally warped to its predicted appearance, searched by
/// normalised cross-correlation inside the feature's innovation ellipse.
///
/// NCC(a, b) = Σ (a − ā)(b − b̄) / sqrt(Σ (a − ā)² Σ (b − b̄)²) ∈ [−1, 1] (OpenCV TM_CCOEFF_NORMED);
/// a textureless patch scores −1 (never a match).
#include <opencv2/core/mat.hpp>

#include "parallax/geometry/types.hpp"

namespace parallax::vision {

/// size×size (odd) patch centred on round(uv), copied (CV_8UC1). false if it leaves the image.
bool extract_patch(const cv::Mat& gray, const Vec2& uv, int size, cv::Mat& patch);

/// Predicted appearance: out(i, j) = source(c_src + A·(j − h, i − h)) (bilinear), h = size/2,
/// where `source` is a stored patch whose centre pixel c_src corresponds to the feature, and A
/// (2×2) maps a pixel offset in the current image to a pixel offset in the source. false if a
/// sample leaves `source` or A is not finite. Output CV_8UC1, size×size.
bool warp_patch(const cv::Mat& source, const Mat2& A, int size, cv::Mat& out);

/// NCC of two equally sized CV_8UC1 patches; −1 for a textureless or mismatched pair.
double ncc(const cv::Mat& a, const cv::Mat& b);

struct SearchResult {
  bool found = false;
  Vec2 uv = Vec2::Zero();  ///< sub-pixel position of the best match (parabola fit)
  double score = -1.0;     ///< NCC of the best candidate inside the ellipse
  int candidates = 0;      ///< integer positions tested
};

/// Best NCC match of `templ` (size×size, CV_8UC1) at integer pixels x inside the ellipse
/// (x − centre)ᵀ S⁻¹ (x − centre) ≤ chi2 and inside the image (patch fully inside), with the
/// ellipse's bounding box clipped to ±max_half_extent px. found iff the best score ≥ min_score.
/// Scores are TM_CCOEFF_NORMED computed from exact integer sums at the ellipse's pixels only
/// (plus the best one's four neighbours for the sub-pixel parabola); a flat window scores −1.
SearchResult search_ellipse(const cv::Mat& gray, const cv::Mat& templ, const Vec2& centre, const Mat2& S, double chi2,
                            double min_score, int max_half_extent = 64);

}  // namespace parallax::vision
