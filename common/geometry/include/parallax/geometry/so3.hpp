#pragma once
/// SO(3) and quaternion utilities (Hamilton quaternions, right-handed, active rotations).
///
/// exp: rotation vector φ (axis·angle, rad) → unit quaternion q = [cos(|φ|/2), sin(|φ|/2) φ/|φ|].
/// log: inverse of exp, |φ| ∈ [0, π]. Both are numerically safe near zero (Taylor branch).
#include "parallax/geometry/types.hpp"

namespace parallax::geometry {

/// [v]× such that skew(a)·b = a × b.
Mat3 skew(const Vec3& v);

/// Unit quaternion from a rotation vector (rad).
Quat quat_exp(const Vec3& phi);
/// Rotation vector from a unit quaternion; the result has norm ≤ π.
Vec3 quat_log(const Quat& q);

/// Rotation matrix from a rotation vector (Rodrigues).
Mat3 so3_exp(const Vec3& phi);
/// Rotation vector of a rotation matrix.
Vec3 so3_log(const Mat3& R);

/// Left Jacobian of SO(3): J_l(φ) with exp(φ + δ) ≈ exp(J_l δ) exp(φ).
Mat3 so3_left_jacobian(const Vec3& phi);
/// Inverse of the left Jacobian.
Mat3 so3_left_jacobian_inverse(const Vec3& phi);

/// ∂(q ⊗ p)/∂p as a 4×4 matrix acting on [w x y z] (left-multiplication matrix of q).
Eigen::Matrix4d quat_left_matrix(const Quat& q);
/// ∂(p ⊗ q)/∂p as a 4×4 matrix acting on [w x y z] (right-multiplication matrix of q).
Eigen::Matrix4d quat_right_matrix(const Quat& q);

/// ∂(R(q)·v)/∂q for a (not necessarily unit) quaternion q = [w x y z], R(q) the rotation
/// of the *normalised* q is NOT assumed: this is the derivative of q v q* (bilinear form),
/// exact for unit q and the form used by Civera's EKF (dRq_times_a_by_dq).
Eigen::Matrix<double, 3, 4> d_rotate_by_dq(const Quat& q, const Vec3& v);

/// Is R a rotation (orthonormal, det +1) within tol?
bool is_rotation(const Mat3& R, double tol = 1e-6);

}  // namespace parallax::geometry
