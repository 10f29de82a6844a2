#pragma once
/// View alignment (beyond the seed; docs/method.md, "View alignment"): a second camera's
/// reported pose is uncertain, and its error moves the projections of every feature in image
/// 2 coherently (a rotation error by nearly the same ~f·δθ everywhere). Each accepted match
/// m_i of a robot feature constrains the pose error ξ = [δp; δθ] across the feature's
/// projected ray only:
///     n_iᵀ (m_i − π(P_i)) = n_iᵀ J_i ξ,
/// with P_i the point of the robot ray closest to the second camera's ray through m_i, n_i the
/// normal of the projected ray there and J_i = ∂π(P_i)/∂ξ (geometry::point_in_camera_pose_jacobian);
/// across the ray the residual does not depend on the feature's unknown depth. The MAP
/// estimate under the pose's own prior (its 6×6 covariance; a component with ~zero variance is
/// held fixed), with three passes of 3σ outlier rejection and the fit's robust residual scale
/// (never below the pixel noise) as pixel noise, gives the aligned pose
/// (t = t̂ + δp, R = exp(δθ)·R̂) and its posterior covariance.
#include <optional>
#include <vector>

#include "parallax/coop/search_space.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

/// One match's constraint on ξ: J·ξ ≈ r (1×6, px).
struct AlignmentRow {
  Eigen::Matrix<double, 1, 6> J;
  double r = 0.0;
};

/// The constraint of the match uv2 (image 2) of a feature with ray `ray`; std::nullopt when
/// the rays are parallel, the closest point is behind the robot camera or does not project.
std::optional<AlignmentRow> alignment_row(const FeatureRay& ray, const Vec2& uv2, const geometry::Camera& cam2,
                                          const geometry::SE3& T_w_c2);

struct AlignmentFit {
  bool ok = false;         ///< at least min_inliers consistent rows after every pass
  Vec6 xi = Vec6::Zero();  ///< [δp; δθ]
  Mat6 cov = Mat6::Zero();
  double sigma_px = 0.0;  ///< residual scale of the fit
  int inliers = 0;
};

/// The MAP fit described above. Fewer than min_inliers rows (or consistent rows) → ok = false.
AlignmentFit fit_alignment(const std::vector<AlignmentRow>& rows, const Mat6& prior_cov, double pixel_sigma,
                           int min_inliers);

/// The pose after the correction: R = exp(δθ)·R̂, t = t̂ + δp, with the fit's covariance.
PoseWithCovariance apply_alignment(const PoseWithCovariance& pose, const AlignmentFit& fit);

}  // namespace parallax::coop
