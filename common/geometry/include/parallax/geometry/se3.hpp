#pragma once
/// Rigid transforms. Naming: T_a_b maps points from frame b into frame a (p_a = T_a_b · p_b);
/// T_w_c is world-from-camera, so its translation is the camera centre in the world.
///
/// Tangent vectors are ξ = [ρ; φ] (translation part first). exp/log follow Barfoot,
/// "State Estimation for Robotics", §7.1.
///
/// Pose covariance convention (used by every pose covariance in Parallax, on the wire too):
/// a 6×6 matrix over [δp; δθ] with p = p̂ + δp (camera centre in the world) and
/// R_w_c = exp(δθ) · R̂_w_c (rotation error expressed in the world frame).
#include "parallax/geometry/so3.hpp"

namespace parallax::geometry {

class SE3 {
 public:
  SE3() : q_(Quat::Identity()), t_(Vec3::Zero()) {}
  /// q is normalised on construction.
  SE3(const Quat& q, const Vec3& t) : q_(q.normalized()), t_(t) {}
  SE3(const Mat3& R, const Vec3& t) : q_(Quat(R).normalized()), t_(t) {}

  /// q is stored as given, bit for bit (no renormalisation): for a q that is already unit,
  /// e.g. the DDS converters, so that a pose survives a wire round trip exactly.
  static SE3 from_unit_quaternion(const Quat& q, const Vec3& t) {
    SE3 T;
    T.q_ = q;
    T.t_ = t;
    return T;
  }

  static SE3 exp(const Vec6& xi);
  Vec6 log() const;

  SE3 inverse() const;
  SE3 operator*(const SE3& other) const { return {q_ * other.q_, q_ * other.t_ + t_}; }
  Vec3 operator*(const Vec3& p) const { return q_ * p + t_; }

  const Quat& quaternion() const { return q_; }
  Mat3 rotation() const { return q_.toRotationMatrix(); }
  const Vec3& translation() const { return t_; }
  Mat4 matrix() const;
  /// Adjoint: Ad(T) ξ = log(T exp(ξ) T⁻¹) to first order, for ξ = [ρ; φ].
  Mat6 adjoint() const;

  bool is_finite() const { return q_.coeffs().allFinite() && t_.allFinite(); }

 private:
  Quat q_;
  Vec3 t_;
};

/// Pose Jacobian of a point seen by a camera, under the pose-error convention above
/// (c = ĉ + δp, R_w_c = exp(δθ)·R̂_w_c): for p_c = R_w_cᵀ (p_w − c),
///     ∂p_c/∂δp = −R̂ᵀ,   ∂p_c/∂δθ = R̂ᵀ [p_w − ĉ]×.
/// A point given in homogeneous form, p_c ∝ R_w_cᵀ d_w with d_w = w·(p_w − ĉ) (e.g. an
/// inverse-depth feature, d_w = ρ(x0 − ĉ) + m and w = ρ), has ∂/∂δp = −w R̂ᵀ, ∂/∂δθ = R̂ᵀ [d_w]×.
/// The one place this Jacobian is written: the matcher's pose band, the view alignment and
/// the EKF's second-camera measurement use it.
Eigen::Matrix<double, 3, 6> point_in_camera_pose_jacobian(const SE3& T_w_c, const Vec3& d_w, double w = 1.0);

/// Is a 6×6 matrix a valid covariance (finite, symmetric within tol, positive semi-definite)?
bool is_valid_covariance(const Eigen::Ref<const Eigen::MatrixXd>& P, double tol = 1e-9);

}  // namespace parallax::geometry
