#pragma once
/// A feature seen by a second camera with a known pose: the cooperative measurement of the
/// robot's EKF (docs/method.md, "The cooperative EKF update"). A match gives the feature's
/// pixel z in the second image; the measurement model is the feature's projection there,
///     h(y) = π₂(R₂ᵀ (p(y) − c₂)),   R = σ²_px I + J_pose Σ_pose J_poseᵀ,
/// with J_pose = ∂h/∂[δp; δθ] of the second pose at the triangulated point (the pose's
/// uncertainty as measurement noise: the second camera is not in the robot's state). It
/// involves only the feature, so it is exact whenever it arrives and can be removed again
/// exactly (StateHelper::remove_feature_measurement) should the robot's own frames
/// contradict it.
#include "parallax/ekf/state_helper.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::ekf {

struct SecondViewMeasurement {
  Vec2 z = Vec2::Zero();
  geometry::CameraIntrinsics intrinsics;
  geometry::SE3 T_w_c2;
  Mat2 R = Mat2::Identity();
};

/// The measurement of feature `feature` of the state by the match (uv in the view, p_w its
/// triangulated point, used to linearise J_pose; the feature's estimate when p_w is zero or
/// does not project). false for invalid view data (non-finite pose or pixel, invalid
/// covariance or intrinsics) or a point that does not project.
bool make_second_view_measurement(const State& s, int feature, const SecondView& view, const Vec2& uv, const Vec3& p_w,
                                  double pixel_sigma, SecondViewMeasurement& out);

/// The feature model h(y), ∂h/∂y of a measurement, for the feature's parametrisation.
StateHelper::FeatureModel second_view_model(const State& s, int feature, const SecondViewMeasurement& m);

/// The linearisation of a fused measurement kept for its probation (first-estimate Jacobians):
/// H_y = ∂h/∂y at the state the fusion left the feature in, and J_p = ∂uv/∂p at its point.
/// Tests and the revert use H_y while the feature keeps its parametrisation, and J_p once it
/// has been converted to XYZ — so the measurement's information is taken out with the
/// Jacobian it was put in with, not one re-linearised at an estimate that may have moved far
/// from it (for a distant inverse-depth point ∂p/∂ρ grows as 1/ρ², and a re-linearised H
/// would claim more uncertainty than the state holds).
struct SecondViewLinearization {
  FeatureParametrization param = FeatureParametrization::kInverseDepth;
  Eigen::Matrix<double, 2, Eigen::Dynamic> H_y;
  Mat23 J_p = Mat23::Zero();
};
/// At the feature's current estimate; false if it does not project into the second camera.
bool linearize_second_view(const State& s, int feature, const SecondViewMeasurement& m, SecondViewLinearization& out);

/// The delayed χ² test of a fused measurement: its normalised innovation against the
/// feature's estimate *without* it — what everything else fused since (the robot's own
/// frames) says about the feature. The measurement's factor involves only the feature, so the
/// feature's marginal without it is the current marginal with its information removed:
///     S₋ = H P_yy Hᵀ − R,  y₋ = y + P_yy Hᵀ S₋⁻¹ ν,  P₋ = P_yy − P_yy Hᵀ S₋⁻¹ H P_yy,
/// with ν = z − h(y), and the test is ν₋ᵀ (H P₋ Hᵀ + R)⁻¹ ν₋ with ν₋ = ν − H (y₋ − y): ~χ²(2)
/// when the measurement and the robot agree. Right after fusion P₋ is the prior's (no
/// teeth); it gains power as the robot's own parallax accumulates. `teeth` (optional)
/// receives √(trace(H P₋ Hᵀ) / trace(R)): how many times the measurement's own noise the robot
/// alone predicts it within. When the information cannot be taken out (−S₋ not positive
/// definite: the estimate moved so far from the fusion point that the kept linearisation no
/// longer holds it), the measurement is tested against the current estimate instead
/// (S = H P_yy Hᵀ + R, teeth = +∞). NaN when the model fails.
double second_view_delayed_chi2(const State& s, int feature, const SecondViewMeasurement& m,
                                const SecondViewLinearization& lin, double* teeth = nullptr);

/// Removes the fused measurement's information (StateHelper::remove_feature_measurement with
/// the kept linearisation) — only where that is well-conditioned: the state must hold, in its
/// own uncertainty of the measurement, at least a tenth of the measurement's noise
/// (R − H P Hᵀ ≥ 0.1·λmin(R)); otherwise the removal's gain would exceed 10× and, with the
/// linearisation error of a wrong match, throw the state far off. false if it cannot: the
/// caller deletes the feature instead.
bool remove_second_view(State& s, int feature, const SecondViewMeasurement& m, const SecondViewLinearization& lin);

}  // namespace parallax::ekf
