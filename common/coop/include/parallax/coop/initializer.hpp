#pragma once
/// The cooperative initializer (docs/method.md): for one robot keyframe and one or more
/// second views with known pose (human keyframes), give every robot feature exactly one
/// MatchStatus and, for the matched ones, a triangulated point with covariance.
///
/// Per view: the common region (polytope.hpp) — empty ⇒ the view is skipped (the seed's
/// objective 1). Views are ranked by view_score() (robot feature rays whose search interval
/// meets the region, tie-broken by the region's volume) and tried in that order. With an
/// uncertain view pose, the view is first aligned (alignment.hpp) on the most certain
/// features' matches. Then every feature goes through the matcher's stages (matcher.hpp).
/// With several views, a feature takes the first view (in rank order) that initializes it;
/// otherwise the status from the view where it got furthest through the stages.
/// Anchor features (KeyframeFeature::anchor: converged map points a robot adds for the view
/// alignment) are matched only by the alignment, first, and always answered kAnchor; they do
/// not count in view_score().
/// The features of an (aligned) view are independent, so the alignment pass and the final
/// pass share them out among CoopOptions::threads workers; the update does not depend on the
/// number of workers.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "parallax/coop/options.hpp"
#include "parallax/coop/polytope.hpp"
#include "parallax/coop/search_space.hpp"
#include "parallax/coop/triangulation.hpp"
#include "parallax/coop/view.hpp"
#include "parallax/types/keyframe.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::coop {

/// What happened to one feature (for the view that decided its status).
struct FeatureDiagnostics {
  FeatureId id = 0;
  MatchStatus status = MatchStatus::kInvalidFeature;
  int view_index = -1;  ///< index into the views given to initialize()
  bool has_interval = false;
  RayInterval interval;  ///< depth interval along the feature ray
  Vec3 p_near = Vec3::Zero(), p_far = Vec3::Zero();
  bool has_segment = false;
  Vec2 uv_near = Vec2::Zero(), uv_far = Vec2::Zero();  ///< segment end points in image 2
  int pixels = 0;                                      ///< discretised pixels in image 2
  int candidates = 0;                                  ///< descriptors computed
  double angle_rad = 0.0;                              ///< predicted in-plane rotation
  double best_cost = -1, second_cost = -1;             ///< in the scorer's units (bits, 1 − ZNCC, L2)
  Vec2 best_px = Vec2::Zero();
  Vec2 second_px = Vec2::Zero();
  double band_px = 0.0;  ///< band half-width used (ε, or ε' with the pose band)
  /// Verification of the best candidate (kUnverified says which failed).
  enum class Check : std::uint8_t { kNone = 0, kAlignment = 1, kBackMatch = 2 };
  Check failed_check = Check::kNone;
  double lk_ncc = -2.0;      ///< ZNCC after the sub-pixel alignment (−2: not run)
  double lk_shift_px = 0.0;  ///< how far the alignment moved the integer best
  int back_match = -1;       ///< −1 not run, 0 failed, 1 passed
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
  long long align_candidates = 0;              ///< descriptors computed for an applied alignment (else reused: 0)
  Vec3 rotation_correction = Vec3::Zero();     ///< δθ applied: R = exp(δθ)·R̂
  Vec3 translation_correction = Vec3::Zero();  ///< δp applied: t = t̂ + δp
  double align_residual_px = 0.0;              ///< residual scale of the fit
};

struct CoopTimings {
  double region_ms = 0, segments_ms = 0, smoothing_ms = 0, matching_ms = 0, triangulation_ms = 0, total_ms = 0;
};

struct CoopDiagnostics {
  std::vector<ViewDiagnostics> views;
  std::vector<int> view_order;               ///< ranked indices of non-empty views
  std::vector<FeatureDiagnostics> features;  ///< one per robot feature, same order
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

/// What a robot attaches to each feature of a keyframe for the scorers (the robot side of the
/// matcher; docs/method.md, "Keyframes").
struct DescribeOptions {
  vision::BriefOptions brief;  ///< full- and half-resolution BRIEF (always)
  int patch_side = 21;         ///< patches (full and half resolution); 0: none
  double sift_size = 0.0;      ///< upright SIFT of this keypoint diameter; 0: none
};

/// Fill each feature's descriptors (and patches, SIFT) from robot.image (CV_8UC1) and set
/// robot.patch_side / sift_size. Returns the indices of features whose BRIEF patch leaves the
/// image (their descriptor is left unchanged). Throws std::invalid_argument for an
/// empty/non-gray image.
std::vector<std::size_t> describe_features(RobotKeyframe& robot, const DescribeOptions& options);
/// describe_features, then the robot's keyframe rule: a feature whose BRIEF patch leaves the
/// image is dropped, and of the anchors (in order, the most certain first) the first
/// max_anchors described ones are kept.
void describe_keyframe(RobotKeyframe& robot, const DescribeOptions& options, int max_anchors);
/// BRIEF only (patch_side 0, no SIFT).
std::vector<std::size_t> describe_features(RobotKeyframe& robot, const vision::BriefOptions& options);

/// Run the initializer. Throws std::invalid_argument for invalid options, invalid
/// intrinsics, or a human image that is not CV_8UC1 of the intrinsics' size (bad data of a
/// single feature is a per-feature kInvalidFeature, never an exception).
LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const CoopOptions& options, CoopDiagnostics* diagnostics = nullptr);
/// Same, with each view's image data already prepared by prepare_view_image() (images[v] for
/// views[v]; a null pointer is prepared here). A service that answers many robot keyframes
/// against the same human keyframes prepares each human image once. Throws
/// std::invalid_argument when a given image does not fit its view or the options.
LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const std::vector<std::shared_ptr<const ViewImage>>& images, const CoopOptions& options,
                          CoopDiagnostics* diagnostics = nullptr);
LandmarkUpdate initialize(const RobotKeyframe& robot, const HumanKeyframe& view, const CoopOptions& options,
                          CoopDiagnostics* diagnostics = nullptr);

}  // namespace parallax::coop
