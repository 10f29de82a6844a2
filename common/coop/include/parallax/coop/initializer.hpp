#pragma once
/// The cooperative initializer (seed 000): for one robot keyframe and one or more second views
/// with known pose (human keyframes), give every robot feature exactly one MatchStatus and,
/// for the matched ones, a triangulated point with covariance.
///
/// Per view: the common region (polytope.hpp) — empty ⇒ the view is skipped (objective 1).
/// Views are ranked by view_score() (robot feature rays whose search interval meets the
/// region, tie-broken by the region's volume) and tried in that order.
/// Per feature and view:
///   1. ray and k·σ depth interval (search_space.hpp); invalid data → kInvalidFeature;
///   2. search interval for the mode (+ optional exact parallax clip) → kOutsideCommonRegion;
///   3. projected, discretised segment in image 2 (pixels ≥ BRIEF radius from the edge),
///      its band widened by the second camera's pose uncertainty (pose_band_k)
///      → kOutsideImage2 when no pixel is left;
///   4. steering predicted from the poses: at a depth hypothesis the points behind uv1,
///      uv1 + (2 px, 0) and uv1 + (0, 2 px) (at the same depth z_c1) are projected into image 2;
///      the angle of the first difference is the in-plane rotation (Steering::kRotation), both
///      differences / 2 px form the local affine map (kAffine). The segment is split into up to
///      8 stretches (one per 64 pixels), each steered at the depth of its centre; where a
///      stretch's map shrinks the patch below half_scale_below (√|det A|), the feature's
///      half-resolution descriptor is compared instead, with the map 2·A (scale selection);
///   5. Hamming cost of the steered BRIEF at every segment pixel against the feature's
///      (unsteered) robot descriptor of the stretch's scale; best b1 and best b2 among pixels farther than
///      uniqueness_radius_px (Chebyshev) from the best: b1 > max_cost → kNoMatch,
///      b1 > uniqueness_ratio·b2 → kAmbiguous, b2 searched outside the best's cost basin
///      along the segment (see initializer.cpp); optional sub-pixel refinement (parabola
///      through the steered costs at ±1 px along u and v, bilinear samples) and, for a band of
///      ε only, snapping onto the projected ray;
///   6. midpoint triangulation with covariance (triangulation.hpp): behind a camera →
///      kBehindCamera, parallax < φ_min → kLowParallax, else kInitialized.
/// With several views, a feature takes the first view (in rank order) that initializes it;
/// otherwise the status from the view where it got furthest through the steps above.
/// Anchor features (KeyframeFeature::anchor: converged map points a robot adds for the view
/// alignment) are matched only by the alignment, first, and always answered kAnchor; they do
/// not count in view_score().
/// Step 5 is coarse to fine (coarse_stride) and describes up to eight neighbouring pixels of a
/// row per pass (vision::Brief row batches). The features of an (aligned) view are independent,
/// so the alignment pass and the final pass share them out among CoopOptions::threads workers;
/// the update does not depend on the number of workers.
#include <array>
#include <string>
#include <vector>

#include "parallax/coop/polytope.hpp"
#include "parallax/coop/search_space.hpp"
#include "parallax/coop/triangulation.hpp"
#include "parallax/types/keyframe.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::coop {

/// How the BRIEF pairs are steered in image 2.
///  * kRotation: the seed's rotated descriptor — the in-plane rotation predicted from the poses.
///  * kAffine:   the full local 2×2 map image 1 → image 2 at the hypothesised depth (rotation,
///               scale, foreshortening of a surface fronto-parallel to camera 1), predicted per
///               stretch of the segment (depth varies along it).
enum class Steering : std::uint8_t { kRotation = 0, kAffine = 1 };
const char* to_string(Steering s);

struct CoopOptions {
  double min_parallax_rad = 5.0 * 3.14159265358979323846 / 180.0;  ///< φ_min
  SearchMode search_mode = SearchMode::kFinal;
  double k_sigma = 3.0;               ///< covariance interval ρ ± k·σ_ρ
  double epsilon_px = 1.0;            ///< discretisation |M·x + N − y| < ε
  /// Band widening for an uncertain second-camera pose: ε' = ε + k·σ⊥, σ⊥ the projected
  /// pose uncertainty across the segment (0 disables; no effect with a zero pose covariance).
  double pose_band_k = 3.0;
  bool clip_to_parallax_region = false;  ///< exact parallax ≥ φ_min clip of each ray
  vision::BriefOptions brief;         ///< must match the robot's descriptors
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
  int max_cost = 50;                  ///< accept Hamming ≤ max_cost of 256 bits (ORB-SLAM TH_LOW)
  double uniqueness_ratio = 0.8;      ///< accept best ≤ ratio · second-best (Lowe's 0.8)
  int uniqueness_radius_px = 2;       ///< second-best is searched outside ±radius of the best
  bool subpixel = true;
  /// With a band of ε only (known pose), move the match onto the projected ray.
  bool snap_to_segment = true;
  double pixel_sigma = 1.0;           ///< pixel noise for the triangulation covariance (px)
  bool include_robot_pose_covariance = false;
  int max_pixels_per_feature = 20000; ///< safety cap on one segment's pixels
  /// Coarse-to-fine search along the segment: 1 describes every pixel; s > 1 describes every
  /// s-th pixel (an s×s lattice in a widened band), then all pixels within s − 1 of the coarse
  /// pixels with cost ≤ max_cost / uniqueness_ratio + coarse_margin_bits.
  int coarse_stride = 3;
  int coarse_margin_bits = 16;
  /// View alignment (beyond the seed; see initializer.cpp align_view): estimate the second
  /// view's pose error (MAP under its covariance) from the align_features most certain
  /// features' matches (at least align_min_matches consistent ones), then match and
  /// triangulate every feature against the aligned view. Only for views with a pose
  /// covariance; the update carries the aligned pose and its posterior covariance.
  bool align_views = true;
  int align_features = 20;
  int align_min_matches = 8;

  /// Empty when valid; otherwise one sentence naming the offending field.
  std::string validate() const;
};

/// What happened to one feature (for the view that decided its status).
struct FeatureDiagnostics {
  FeatureId id = 0;
  MatchStatus status = MatchStatus::kInvalidFeature;
  int view_index = -1;           ///< index into the views given to initialize()
  bool has_interval = false;
  RayInterval interval;          ///< depth interval along the feature ray
  Vec3 p_near = Vec3::Zero(), p_far = Vec3::Zero();
  bool has_segment = false;
  Vec2 uv_near = Vec2::Zero(), uv_far = Vec2::Zero();  ///< segment end points in image 2
  int pixels = 0;                ///< discretised pixels in image 2
  int candidates = 0;            ///< descriptors computed
  double angle_rad = 0.0;        ///< predicted in-plane rotation
  int best_cost = -1, second_cost = -1;
  Vec2 best_px = Vec2::Zero();
  Vec2 second_px = Vec2::Zero();
  double band_px = 0.0;          ///< band half-width used (ε, or ε' with the pose band)
};

struct ViewDiagnostics {
  int index = -1;
  bool empty = true;
  double d_max = 0.0;
  double volume = 0.0;
  double score = 0.0;
  int features_in_region = 0;
  std::vector<Vec3> vertices;
  std::vector<std::pair<int, int>> edges;
  // View alignment (CoopOptions::align_views).
  bool aligned = false;
  int align_matches = 0, align_inliers = 0;
  long long align_candidates = 0;  ///< descriptors computed for an applied alignment (else reused: 0)
  Vec3 rotation_correction = Vec3::Zero();  ///< δθ applied: R = exp(δθ)·R̂
  Vec3 translation_correction = Vec3::Zero();  ///< δp applied: t = t̂ + δp
  double align_residual_px = 0.0;           ///< residual scale of the fit
};

struct CoopTimings {
  double region_ms = 0, segments_ms = 0, smoothing_ms = 0, matching_ms = 0, triangulation_ms = 0, total_ms = 0;
};

struct CoopDiagnostics {
  std::vector<ViewDiagnostics> views;
  std::vector<int> view_order;              ///< ranked indices of non-empty views
  std::vector<FeatureDiagnostics> features; ///< one per robot feature, same order
  std::array<int, kMatchStatusCount> status_counts{};
  long long total_pixels = 0;
  long long total_candidates = 0;
  CoopTimings timings;
};

/// Score of a candidate second view for a robot keyframe: the number of robot feature rays
/// whose search interval (options.search_mode) meets the common region, plus
/// volume/(volume + 1 m³) < 1 as a tie-break. 0 for an empty region.
double view_score(const RobotKeyframe& robot, const geometry::CameraIntrinsics& second_intrinsics,
                  const geometry::SE3& T_w_c2, const CoopOptions& options, int* features_in_region = nullptr);

/// Fill each feature's descriptor from robot.image (CV_8UC1) with the unsteered BRIEF of
/// `options`. Returns the indices of features whose patch leaves the image (their
/// descriptor is left unchanged). Throws std::invalid_argument for an empty/non-gray image.
std::vector<std::size_t> describe_features(RobotKeyframe& robot, const vision::BriefOptions& options);

/// Run the initializer. Throws std::invalid_argument for invalid options, invalid
/// intrinsics, or a human image that is not CV_8UC1 of the intrinsics' size (bad data of a
/// single feature is a per-feature kInvalidFeature, never an exception).
LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views, const CoopOptions& options,
                          CoopDiagnostics* diagnostics = nullptr);
/// Same, with each view's image already smoothed by vision::Brief(options.brief).smooth()
/// (smoothed[v] for views[v]; an empty Mat is smoothed here). A service that answers many
/// robot keyframes against the same human keyframes smooths each human image once.
LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const std::vector<cv::Mat>& smoothed, const CoopOptions& options,
                          CoopDiagnostics* diagnostics = nullptr);
LandmarkUpdate initialize(const RobotKeyframe& robot, const HumanKeyframe& view, const CoopOptions& options,
                          CoopDiagnostics* diagnostics = nullptr);

}  // namespace parallax::coop
