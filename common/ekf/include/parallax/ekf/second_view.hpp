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
  /// R = R_pixel + J_pose Σ_pose J_poseᵀ: the pixel noise and the view's pose error, which
  /// every measurement of the same view shares (J_pose: ∂uv/∂[δp; δθ] of the view's pose).
  Mat2 R = Mat2::Identity();
  Mat2 R_pixel = Mat2::Identity();
  Mat26 J_pose = Mat26::Zero();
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
/// the linear measurement the fusion actually put in, z ≈ h_lin + H_y (y − y_lin), with y_lin
/// the iterated update's last linearisation point, H_y = ∂h/∂y there, and for the feature once
/// converted to XYZ z ≈ h_lin + J_p (p − p_lin), p_lin = p(y_lin), J_p = ∂uv/∂p there. Tests
/// and the revert use this same linear model — so the measurement's information and its pull
/// on the mean are taken out exactly as they were put in, not re-linearised at an estimate
/// that may have moved far from it (for a distant inverse-depth point ∂p/∂ρ grows as 1/ρ², and
/// a re-linearised H would claim more uncertainty than the state holds), nor with the
/// innovation of the nonlinear h at the current estimate (which differs from the fused one
/// by the curvature of h between y_lin and the estimate: after a long iterated step, enough
/// to fail a right match and leave a reverted feature far from its prior).
struct SecondViewLinearization {
  FeatureParametrization param = FeatureParametrization::kInverseDepth;
  Eigen::Matrix<double, 2, Eigen::Dynamic> H_y;
  Mat23 J_p = Mat23::Zero();
  Eigen::VectorXd y_lin;
  Vec3 p_lin = Vec3::Zero();
  Vec2 h_lin = Vec2::Zero();
};
/// At y_lin, a mean of the feature's parametrisation (the IteratedResult's y_lin); false if it
/// does not project into the second camera.
bool linearize_second_view(const State& s, int feature, const SecondViewMeasurement& m, const Eigen::VectorXd& y_lin,
                           SecondViewLinearization& out);

/// The delayed χ² test of a fused measurement: its normalised innovation against the
/// feature's estimate *without* it — what everything else fused since (the robot's own
/// frames) says about the feature. The measurement's factor involves only the feature, so the
/// feature's marginal without it is the current marginal with its information removed:
///     S₋ = H P_yy Hᵀ − R,  y₋ = y + P_yy Hᵀ S₋⁻¹ ν,  P₋ = P_yy − P_yy Hᵀ S₋⁻¹ H P_yy,
/// with ν = z − h_lin − H (y − y_lin) (the kept linear measurement), and the test is ν₋ᵀ (H P₋ Hᵀ + R)⁻¹ ν₋ with ν₋ = ν
/// − H (y₋ − y): ~χ²(2) when the measurement and the robot agree. Right after fusion P₋ is the prior's (no teeth); it
/// gains power as the robot's own parallax accumulates. `teeth` (optional) receives √(trace(H P₋ Hᵀ) / trace(R)): how
/// many times the measurement's own noise the robot alone predicts it within. When the information cannot be taken out
/// (−S₋ not positive definite: the estimate moved so far from the fusion point that the kept linearisation no longer
/// holds it), the measurement is tested against the current estimate instead (S = H P_yy Hᵀ + R, teeth = +∞). NaN when
/// the model fails.
///
/// With `view` (the view's pose-error block in the state, J = m.J_pose): the measurement was
/// fused as z = h(y) + J n + noise(R_pixel) through it, and all of the above holds for the joint
/// [y; n] with H_a = [H, J], P its joint covariance, R = R_pixel and ν = z − h_lin − H (y − y_lin)
/// − J n̂ (`teeth` is still that of the feature alone against the marginal R).
double second_view_delayed_chi2(const State& s, int feature, const SecondViewMeasurement& m,
                                const SecondViewLinearization& lin, double* teeth = nullptr,
                                const StateHelper::Nuisance* view = nullptr);

/// Removes the fused measurement's information (StateHelper::remove_feature_measurement with
/// the kept linearisation) — only where that is well-conditioned: the state must hold, in its
/// own uncertainty of the measurement, at least a tenth of the measurement's noise
/// (R − H P Hᵀ ≥ 0.1·λmin(R)); otherwise the removal's gain would exceed 10× and, with the
/// linearisation error of a wrong match, throw the state far off. false if it cannot: the
/// caller deletes the feature instead.
/// With `view`: the joint removal on [y; n] with R_pixel (see second_view_delayed_chi2), which
/// also takes out what the measurement told about the view's pose error and, through it, about
/// the view's other features.
bool remove_second_view(State& s, int feature, const SecondViewMeasurement& m, const SecondViewLinearization& lin,
                        const StateHelper::Nuisance* view = nullptr);

}  // namespace parallax::ekf
