#pragma once
/// The warped-patch machinery of the matcher (docs/method.md, "Scoring"): the robot's image
/// patches of a feature, their warp into image 2 by the predicted local map, zero-mean
/// normalised cross-correlation against image 2 from integral images, and the final
/// inverse-compositional Lucas–Kanade alignment.
///
/// Patch geometry: the full-resolution patch (side s, odd, h = s/2) is centred on the pixel
/// c = round(uv); the feature is at δ = uv − c inside it. The half- and quarter-resolution
/// patches are centred on round(uv/2) and round(uv/4) of the cv::pyrDown images (level-l
/// pixel (i, j) ↔ full pixel (2ˡi, 2ˡj)). With A the local map (image-1 offset d1 ↦ image-2
/// offset A·d1, local_map.hpp), the template value at image-2 offset d is the level-l patch
/// sampled bilinearly at h + δ_l + 2⁻ˡ·A⁻¹d. A coarser level is used where image 2 sees the
/// neighbourhood smaller (it is pre-filtered; the full-resolution patch would alias), or
/// where the finer one does not cover the window.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/coop/options.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

/// The robot side: the image and its cv::pyrDown levels (half, quarter).
struct PatchPyramid {
  cv::Mat full, half, quarter;
  explicit PatchPyramid(const cv::Mat& gray);
};
/// patch, patch_half and patch_quarter of a feature at uv; each left empty where it would
/// leave its image.
void extract_feature_patches(const PatchPyramid& pyramid, const Vec2& uv, int side, KeyframeFeature& f);

/// A robot patch warped into image-2 geometry over a square box of half-size `half` (the
/// window): the box pixels whose source point lies inside the patch form the template's mask
/// (where image 2 sees the neighbourhood magnified or foreshortened, part of the box maps
/// outside the patch). Values are rounded to grey levels; rows are padded with zeros to
/// `stride` (a multiple of 8) for the correlation loop.
struct WarpedTemplate {
  bool valid = false;
  int half = 0, stride = 0;     ///< box (2·half + 1)², rows of `stride` values
  Mat2 map = Mat2::Identity();  ///< A (full-resolution image 1 → image 2)
  int level = 0;                ///< patch sampled: 0 full, 1 half, 2 quarter resolution
  std::vector<std::int16_t> values, mask;
  int pixels = 0;               ///< mask size
  double sum = 0.0, var = 0.0;  ///< Σ T and Σ (T − T̄)² over the mask
  int side() const { return 2 * half + 1; }
};

/// Warps f's patch by A over a box of side `window` (see the file comment). The level: the
/// quarter-resolution patch where √|det A| < half_scale_below / 2, the half-resolution one
/// where it is < half_scale_below, else the full one — unless the preferred level covers fewer
/// than min_pixels of the box, or less than 2/3 of what the level covering most does. false (out.valid = false) if f
/// has no patch, A is not finite or degenerate (singular values outside [1/8, 8]), neither level covers min_pixels, or
/// the template is flat.
bool warp_template(const KeyframeFeature& f, const Mat2& A, int window, int min_pixels, double half_scale_below,
                   WarpedTemplate& out);

/// ZNCC of the template with `gray` around integer (x, y), over the template's mask (Σ T·I,
/// Σ I and Σ I² in one pass). The padded box must lie inside the image: x, y ≥ ncc_border
/// and ≤ size − 1 − ncc_border (for the window the template was made with). A flat window
/// scores −1.
double zncc_at(const WarpedTemplate& t, const cv::Mat& gray, int x, int y);
int ncc_border(int window);

/// The final alignment: inverse-compositional Lucas–Kanade (Baker & Matthews 2004) of the
/// template `templ` (lk_template: valid pixels with valid neighbours take part; template
/// coordinates relative to its centre) on `gray`, affine warp x ↦ start + M·[x; 1] starting
/// at M = [I | 0], each iteration normalising the sampled patch to the template's mean and
/// spread (so a gain and offset between the cameras do not matter). converged when the
/// warp's centre moves less than converge_px; rejected (converged = false) when it does not
/// within max_iterations, moves farther than max_shift_px from `start`, leaves the image,
/// the linear part of M degenerates (singular values outside [1/2, 2]), or the sampled
/// patch's ZNCC falls as LkOptions::falling_iterations describes.
struct LkResult {
  bool converged = false;
  Vec2 uv = Vec2::Zero();  ///< aligned centre in gray
  double ncc = -1.0;       ///< ZNCC of the template with the aligned patch
  int iterations = 0;
  Mat2 linear = Mat2::Identity();
};
LkResult align_lk(const cv::Mat& templ, const cv::Mat& gray, const Vec2& start, const LkOptions& o);

/// The template for align_lk: CV_64FC2 (value, validity) of side + 2 (one pixel of margin
/// for the gradients) from f's patch warped by A, from the level warp_template would choose;
/// empty if it cannot be formed.
cv::Mat lk_template(const KeyframeFeature& f, const Mat2& A, int side, int min_pixels, double half_scale_below);

namespace detail {
/// align_lk's sampling (exposed for the tests): the CV_8UC1 `gray` bilinearly at the m points
/// start + M·[x_k; y_k; 1] (M affine; every |x_k|, |y_k| ≤ extent), into out[k], and their sum;
/// false, out partly written, if a point is not inside [0, cols − 1) × [0, rows − 1).
bool sample_warped(const cv::Mat& gray, const Vec2& start, const Mat3& M, const double* x, const double* y,
                   std::size_t m, double extent, double* out, double& sum);
}  // namespace detail

}  // namespace parallax::coop
