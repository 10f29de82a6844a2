#pragma once
/// Triangulation of a matched pair (docs/method.md, "Triangulation and its
/// covariance").
///
/// Rays: cᵢ + λᵢ·dᵢ with dᵢ = R_w_cᵢ · unproject(uvᵢ) (unnormalised, z_c = 1). The point is
/// the midpoint of the closest points of the two rays: with w = c1 − c2, a = d1·d1,
/// b = d1·d2, c = d2·d2, e1 = d1·w, e2 = d2·w, the normal equations of
/// min ‖c1 + λ1 d1 − c2 − λ2 d2‖² are
///     [a  −b] [λ1]   [−e1]
///     [b  −c] [λ2] = [−e2],      X = ½ (c1 + λ1 d1 + c2 + λ2 d2).
/// Covariance (first order): J_X by implicit differentiation of that 2×2 system,
///     dλ = M⁻¹ (dr − dM·λ),   dX = ½ (dc1 + λ1 dd1 + d1 dλ1 + dc2 + λ2 dd2 + d2 dλ2),
/// chained with ∂dᵢ/∂uvᵢ = R_w_cᵢ ∂unproject/∂uv and, for the pose errors [δp; δθ] of the
/// convention (p = p̂ + δp, R = exp(δθ) R̂): ∂cᵢ/∂δp = I, ∂dᵢ/∂δθ = −[dᵢ]×.
///     Σ_X = σ²_px (J_uv1 J_uv1ᵀ + J_uv2 J_uv2ᵀ) + J_T2 Σ_T2 J_T2ᵀ (+ J_T1 Σ_T1 J_T1ᵀ if asked).
/// The robot pose covariance is left out by default: the robot EKF keeps the landmark's
/// correlation with its own pose and adds it when it fuses the update.
/// Parallax = ∠(c1 − X, c2 − X). Behind a camera: λᵢ ≤ 0 or z_cᵢ(X) ≤ 0.
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

struct TriangulationInput {
  Vec2 uv1 = Vec2::Zero();
  Vec2 uv2 = Vec2::Zero();
  PoseWithCovariance pose1;  ///< robot camera (T_w_c, cov over [δp; δθ])
  PoseWithCovariance pose2;  ///< second camera
  double pixel_sigma = 1.0;  ///< isotropic pixel noise in both images (px)
  bool include_pose1_covariance = false;
};

struct Triangulation {
  bool ok = false;  ///< rays unprojected and not parallel
  Vec3 p_w = Vec3::Zero();
  Mat3 cov = Mat3::Zero();
  double parallax_rad = 0.0;
  double lambda1 = 0.0;  ///< ray parameters of the closest points (depth z_c for unit-z rays)
  double lambda2 = 0.0;
  bool behind = false;  ///< behind either camera
  double gap = 0.0;     ///< distance between the two closest points (m)
  /// ∂X/∂[uv1, uv2, δp1, δθ1, δp2, δθ2] (3×16), the Jacobian used for cov.
  Eigen::Matrix<double, 3, 16> J = Eigen::Matrix<double, 3, 16>::Zero();
};

/// Midpoint of two world rays and its Jacobian wrt (c1, d1, c2, d2) (3×12). false if the
/// rays are (nearly) parallel.
bool ray_midpoint(const Vec3& c1, const Vec3& d1, const Vec3& c2, const Vec3& d2, Vec3& X,
                  Eigen::Matrix<double, 3, 12>* J = nullptr, double* lambda1 = nullptr, double* lambda2 = nullptr);

Triangulation triangulate(const geometry::Camera& cam1, const geometry::Camera& cam2, const TriangulationInput& in);

}  // namespace parallax::coop
