#pragma once
/// Options of the cooperative initializer (docs/method.md). Every field is configurable from
/// protobuf text (idl/coop.proto); a test checks that the two agree on every default.
#include <cstdint>
#include <numbers>
#include <string>

#include "parallax/coop/search_space.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::coop {

/// How the BRIEF pairs are steered in image 2.
///  * kRotation: the seed's rotated descriptor — the in-plane rotation predicted from the poses.
///  * kAffine:   the full local 2×2 map image 1 → image 2 at the hypothesised depth (rotation,
///               scale, foreshortening of a surface fronto-parallel to camera 1), predicted per
///               stretch of the segment (depth varies along it).
enum class Steering : std::uint8_t { kRotation = 0, kAffine = 1 };
const char* to_string(Steering s);

/// How a candidate pixel of the search band is scored (docs/method.md, "Scoring").
///  * kBrief:    steered BRIEF (the seed's descriptor): Hamming distance of the robot's
///               descriptor to the one at the candidate, pairs mapped by the local map.
///  * kPatchNcc: the robot's image patch warped into image 2 by the local map at the
///               candidate's depth, zero-mean normalised cross-correlation (as MonoSLAM matches
///               its warped patches); cost 1 − ZNCC.
///  * kSift:     OpenCV's SIFT descriptor at the candidate with the predicted scale and
///               rotation, against the robot's upright SIFT descriptor; cost = L2 distance.
enum class ScorerKind : std::uint8_t { kBrief = 0, kPatchNcc = 1, kSift = 2 };
const char* to_string(ScorerKind s);
/// "brief", "patch_ncc", "sift"; false for any other name.
bool scorer_from_string(const std::string& name, ScorerKind& out);

/// Warped-patch scorer (ScorerKind::kPatchNcc).
struct PatchNccOptions {
  /// Template box side in image 2 (odd): the part of it whose source lies inside the robot's
  /// patch is correlated (patch_warp.hpp).
  int window = 15;
  int min_pixels = 64;  ///< a template needs this many box pixels inside the patch
  /// A candidate needs ZNCC ≥ this (cost ≤ 1 − min_ncc) under the predicted map; with the
  /// Lucas–Kanade alignment (LkOptions) the aligned patch must then reach LkOptions::min_ncc.
  double min_ncc = 0.5;
  double uniqueness_ratio = 0.6;  ///< best cost ≤ ratio · second-best cost
  /// The half-resolution patch is warped where the predicted map shrinks the robot's patch
  /// below this factor (√|det A|): it is pre-filtered, the full-resolution one would alias.
  double half_scale_below = 0.6;
  double coarse_margin = 0.15;  ///< coarse pass: refine around costs ≤ limit + this
  /// Two surface hypotheses per stretch (local_map.hpp, SurfaceFacing): the patch warped by the
  /// map of a surface facing camera 1's axis and by that of one facing it along the ray; a
  /// pixel's cost is the lower of the two, and the alignment and back-match warp with the
  /// template that correlates better there. false (default): the axis-facing map only. Office
  /// pairs: recall 62.9 → 74.5 % at 99.3 → 99.5 % precision, but a few more wrong matches on
  /// corridor, photo_walls and office with the reported pose (docs/results.md).
  bool ray_surface = false;
};

/// SIFT scorer (ScorerKind::kSift).
struct SiftOptions {
  double keypoint_size = 12.0;    ///< robot keypoint diameter (px), scaled by the local map in image 2
  double max_distance = 250.0;    ///< L2 distance of the 128 uint8 bins for a match
  double uniqueness_ratio = 0.8;  ///< Lowe's ratio
  double coarse_margin = 60.0;
};

/// Final sub-pixel alignment of the warped robot patch at the best candidate
/// (inverse-compositional Lucas–Kanade, affine, photometrically normalised). A match whose
/// alignment does not converge, or drifts, is rejected (kUnverified).
struct LkOptions {
  bool enabled = true;
  int window = 15;  ///< template box side in image 2 (odd)
  int max_iterations = 30;
  double converge_px = 0.02;  ///< stop when the centre moves less than this
  /// Marquardt damping of the four linear parameters (D = λ·diag(H) on them): 0 a free affine
  /// warp, large values translation only (the predicted map is kept).
  double affine_damping = 1.0;
  double max_shift_px = 2.5;  ///< reject when the centre moved farther from the integer best
  double min_ncc = 0.8;       ///< reject when the aligned patch correlates less
  /// The best `candidates` basins of the band (best first) are aligned; the match is the one
  /// that correlates best after its alignment, and it must beat every other aligned one:
  /// 1 − ZNCC ≤ uniqueness_ratio · (1 − ZNCC of the other).
  int candidates = 3;
  double uniqueness_ratio = 0.5;
  /// Reject (converged = false) an alignment whose patch's ZNCC fell in this many consecutive
  /// iterations while below 1 − (1 − min_ncc)/uniqueness_ratio: the steps are moving away from
  /// the fit, and a result under that level could neither be the match nor make one ambiguous.
  /// 0: only max_iterations ends a non-converging alignment.
  int falling_iterations = 3;
};

struct CoopOptions {
  double min_parallax_rad = 5.0 * std::numbers::pi / 180.0;  ///< φ_min
  SearchMode search_mode = SearchMode::kFinal;
  double k_sigma = 3.0;     ///< covariance interval ρ ± k·σ_ρ
  double epsilon_px = 1.0;  ///< discretisation |M·x + N − y| < ε
  /// Band widening for an uncertain second-camera pose: ε' = ε + k·σ⊥, σ⊥ the projected
  /// pose uncertainty across the segment (0 disables; no effect with a zero pose covariance).
  double pose_band_k = 3.0;
  /// Widen the band by the robot camera's pose covariance too (the keyframe's): its error moves
  /// the feature's ray, and a band that misses the true pixel by it yields a near miss.
  bool robot_pose_band = true;
  bool clip_to_parallax_region = false;  ///< exact parallax ≥ φ_min clip of each ray
  vision::BriefOptions brief;            ///< must match the robot's descriptors
  Steering steering = Steering::kAffine;
  /// Scale selection: where the predicted map shrinks the robot's patch below this factor
  /// (√|det A|), the feature's half-resolution descriptor is compared instead, with the map
  /// 2·A (0 disables). Measured on office pairs with the true local maps (tests/coop): the
  /// half-resolution descriptor is within max_cost at the true pixel more often below ~0.5.
  double half_scale_below = 0.5;
  /// Workers for matching the features once the views are aligned (0: the hardware threads,
  /// at most 4; 1: the calling thread only). At most one per 16 features. The update does
  /// not depend on it; the timings (except total_ms) are then CPU time summed over workers.
  int threads = 0;
  int max_cost = 50;              ///< BRIEF: accept Hamming ≤ max_cost of 256 bits (ORB-SLAM TH_LOW)
  double uniqueness_ratio = 0.8;  ///< BRIEF: accept best ≤ ratio · second-best (Lowe's 0.8)
  int uniqueness_radius_px = 2;   ///< second-best is searched outside ±radius of the best
  /// The best's basin (excluded from the second-best search) extends at most this far along
  /// the segment from the best (px); 0: as far as the cost profile does not decrease.
  int uniqueness_basin_px = 0;
  bool subpixel = true;
  /// With a band of ε only (known pose), move the match onto the projected ray.
  bool snap_to_segment = true;
  double pixel_sigma = 1.0;  ///< pixel noise for the triangulation covariance (px)
  bool include_robot_pose_covariance = false;
  int max_pixels_per_feature = 20000;  ///< safety cap on one segment's pixels
  /// Coarse-to-fine search along the segment: 1 describes every pixel; s > 1 describes every
  /// s-th pixel (an s×s lattice in a widened band), then all pixels within s − 1 of the coarse
  /// pixels with cost ≤ max_cost / uniqueness_ratio + coarse_margin_bits.
  int coarse_stride = 3;
  int coarse_margin_bits = 16;
  /// View alignment (beyond the seed; see alignment.hpp): estimate the second view's pose
  /// error (MAP under its covariance) from the align_features most certain features'
  /// matches (at least align_min_matches consistent ones), then match and triangulate every
  /// feature against the aligned view. Only for views with a pose covariance; the update
  /// carries the aligned pose and its posterior covariance.
  bool align_views = true;
  int align_features = 20;
  int align_min_matches = 8;

  ScorerKind scorer = ScorerKind::kPatchNcc;
  PatchNccOptions ncc;
  SiftOptions sift;
  LkOptions lk;
  /// Back-match: from the match in image 2, search the robot image along the epipolar
  /// segment of the match (the second camera's ray through it, inside the common region)
  /// with the second image's patch warped back; the best must land within back_match_px of
  /// the feature, else kUnverified. Needs the robot keyframe's image; skipped without one.
  bool back_match = false;
  double back_match_px = 2.0;
  /// Side of the patches robots send with each feature (full, half and quarter resolution)
  /// for the warped-patch scorer and the alignment (odd, ≥ 9).
  int patch_side = 21;

  /// Empty when valid; otherwise one sentence naming the offending field.
  std::string validate() const;
};

}  // namespace parallax::coop
