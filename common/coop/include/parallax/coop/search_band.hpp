#pragma once
/// Stage 1 of the matcher (docs/method.md, "The search segment"): a robot feature's ray and
/// depth interval, clipped by the common region, projected into image 2 and discretised into
/// a band of pixels; the band is widened by the second camera's pose uncertainty.
#include "parallax/coop/options.hpp"
#include "parallax/coop/search_space.hpp"
#include "parallax/coop/view.hpp"

namespace parallax::coop {

struct SearchBand {
  FeatureRay ray;
  RayInterval interval;  ///< depth interval searched (search mode, optional parallax clip)
  Segment segment;       ///< projected segment and its discretised pixels in image 2
  double band_px = 0.0;  ///< band half-width: ε, or ε + k·σ⊥ with an uncertain second pose
};

/// Builds the band of feature f against `view`. Returns kInitialized when `out` holds a band
/// with at least one pixel, else the feature's status: kInvalidFeature (bad feature data),
/// kOutsideCommonRegion (its interval misses the region), kOutsideImage2 (nothing of it in
/// image 2 at ≥ `border` px from the edge). `out` keeps what was computed before a failure
/// (ray, interval, segment end points) for the diagnostics.
MatchStatus make_search_band(const KeyframeFeature& f, const geometry::Camera& cam1, const PoseWithCovariance& pose1,
                             const PreparedView& view, const CoopOptions& o, double border, SearchBand& out);

/// σ of the projection of the band's mid-depth point P across the segment due to the second
/// camera's pose covariance: Σ_uv = J Σ_pose Jᵀ with J = ∂π/∂p_c · ∂p_c/∂[δp; δθ]
/// (geometry::point_in_camera_pose_jacobian) — and, when `pose1` is given, to the robot
/// camera's: its error moves the feature's ray, P + δp₁ − [P − c₁]× δθ₁, which adds
/// J₁ Σ₁ J₁ᵀ with J₁ = ∂π/∂p_c · R₂ᵀ [I, −[P − c₁]×]. σ⊥ = √(nᵀ Σ_uv n), n ⟂ the segment; the
/// larger principal σ for a degenerate (point) segment; 0 if the point does not project.
double perpendicular_sigma(const FeatureRay& ray, const RayInterval& interval, const Segment& segment,
                           const geometry::Camera& cam2, const PoseWithCovariance& pose2,
                           const PoseWithCovariance* pose1 = nullptr);

}  // namespace parallax::coop
