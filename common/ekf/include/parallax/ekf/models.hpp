#pragma once
/// Motion and measurement models of the inverse-depth monocular EKF (Civera, Davison, Montiel,
/// "Inverse Depth Parametrization for Monocular SLAM", T-RO 2008; Civera et al., "1-Point RANSAC
/// for EKF Filtering", JFR 2010). Pure functions with optional analytic Jacobians.
///
/// Camera state x_c = [r^W (3), q^WR (4, Hamilton [w x y z]), v^W (3), ω^R (3)] (13 values):
/// camera centre in the world, world-from-camera rotation, linear velocity in the world (m/s),
/// angular velocity in the camera frame (rad/s). R(q) is the *bilinear* rotation matrix
/// q v q* (exact for unit q; the same convention as geometry::d_rotate_by_dq).
///
/// Constant velocity (impulses V = a Δt, Ω = α Δt with a, α white):
///     r' = r + (v + V) Δt,   q' = q ⊗ q(ω Δt + Ω Δt),   v' = v + V,   ω' = ω + Ω,
/// with q(φ) = [cos(|φ|/2), sin(|φ|/2) φ/|φ|].
///
/// Features (world frame):
///  * inverse depth y = (x0, y0, z0, θ, φ, ρ): p = x0 + m(θ, φ)/ρ,
///    m(θ, φ) = (cos φ sin θ, −sin φ, cos φ cos θ);
///  * XYZ y = p.
/// Measurement: the feature's direction in the camera, h_c = R(q)ᵀ (ρ (x0 − r) + m) for inverse
/// depth (the ray scaled by ρ, so a point at infinity is fine) or R(q)ᵀ (p − r) for XYZ, then
/// uv = Camera::project(h_c).
#include <Eigen/Core>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax::ekf {

inline constexpr int kCameraStateSize = 13;
inline constexpr int kInverseDepthSize = 6;
inline constexpr int kXyzSize = 3;

using Vec13 = Eigen::Matrix<double, 13, 1>;
using Mat13 = Eigen::Matrix<double, 13, 13>;
using Mat13x6 = Eigen::Matrix<double, 13, 6>;
using Mat27 = Eigen::Matrix<double, 2, 7>;
using Mat36 = Eigen::Matrix<double, 3, 6>;
using Mat34 = Eigen::Matrix<double, 3, 4>;
using Mat3x7 = Eigen::Matrix<double, 3, 7>;
using Mat6x7 = Eigen::Matrix<double, 6, 7>;

/// Bilinear rotation matrix of a (not necessarily unit) quaternion: R(q) v = q v q*.
Mat3 rotation_bilinear(const Quat& q);

/// q(φ) and ∂q/∂φ (4×3, rows [w x y z]).
Quat quat_from_rotvec(const Vec3& phi, Eigen::Matrix<double, 4, 3>* J = nullptr);

/// m(θ, φ) and its partial derivatives.
Vec3 ray_direction(double theta, double phi, Vec3* dm_dtheta = nullptr, Vec3* dm_dphi = nullptr);

/// Constant-velocity prediction. F = ∂x'/∂x (13×13), G = ∂x'/∂[V; Ω] (13×6).
Vec13 predict_camera(const Vec13& x, double dt, Mat13* F = nullptr, Mat13x6* G = nullptr);

/// Process noise Q = G diag(σ_a² Δt² I₃, σ_α² Δt² I₃) Gᵀ (σ in SI: m/s², rad/s²).
Mat13 process_noise(const Mat13x6& G, double dt, double sigma_a, double sigma_alpha);

/// Measurement of an inverse-depth feature from the camera state.
/// J_x (2×7) = ∂uv/∂[r; q], J_y (2×6) = ∂uv/∂y. Returns false if not projectable.
bool project_inverse_depth(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec6& y, Vec2& uv,
                           Mat27* J_x = nullptr, Mat26* J_y = nullptr);
/// Measurement of an XYZ feature. J_x (2×7), J_y (2×3).
bool project_xyz(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec3& p, Vec2& uv,
                 Mat27* J_x = nullptr, Mat23* J_y = nullptr);

/// p = x0 + m(θ, φ)/ρ and J = ∂p/∂y (3×6).
Vec3 inverse_depth_to_xyz(const Vec6& y, Mat36* J = nullptr);

/// Linearity index L = 4 σ_d |cos α| / d of an inverse-depth feature seen from camera centre r
/// (Civera T-RO 2008 §V): d = |p − r|, σ_d = σ_ρ/ρ², α the angle between m and p − r.
double linearity_index(const Vec6& y, double sigma_rho, const Vec3& r);

/// New inverse-depth feature from a pixel (undelayed initialisation): y = (r, θ, φ, ρ0) with
/// (θ, φ) of the world ray R(q) unproject(uv). J_x (6×7) = ∂y/∂[r; q], J_uv (6×2) = ∂y/∂uv,
/// ∂y/∂ρ0 = e₆. Returns false if the pixel cannot be unprojected.
bool init_inverse_depth(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec2& uv, double rho0, Vec6& y,
                        Mat6x7* J_x = nullptr, Eigen::Matrix<double, 6, 2>* J_uv = nullptr);

/// Measurement of a feature in a second camera with known pose T_w_c2 (not part of the state).
/// J_y = ∂uv/∂y; J_pose (2×6) = ∂uv/∂[δp; δθ] with the project's pose-error convention
/// (p = p̂ + δp, R_w_c2 = exp(δθ) R̂_w_c2).
bool project_inverse_depth_second(const geometry::Camera& cam2, const geometry::SE3& T_w_c2, const Vec6& y, Vec2& uv,
                                  Mat26* J_y = nullptr, Mat26* J_pose = nullptr);
bool project_xyz_second(const geometry::Camera& cam2, const geometry::SE3& T_w_c2, const Vec3& p, Vec2& uv,
                        Mat23* J_y = nullptr, Mat26* J_pose = nullptr);

/// ∂δθ/∂q (3×4): the world-frame rotation error δθ of q = q(δθ) ⊗ q̂ to first order,
/// δθ = 2 vec(δq ⊗ q̂*). Maps the quaternion block of the covariance to the project's
/// [δp; δθ] convention.
Mat34 rotation_error_jacobian(const Quat& q_hat);

/// ∂(q/|q|)/∂q (4×4, [w x y z]).
Eigen::Matrix4d normalization_jacobian(const Quat& q);

}  // namespace parallax::ekf
