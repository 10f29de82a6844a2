#include "parallax/geometry/so3.hpp"

#include <cmath>

namespace parallax::geometry {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Quat quat_exp(const Vec3& phi) {
  const double theta = phi.norm();
  const double half = 0.5 * theta;
  double w;
  double k;  // sin(θ/2)/θ
  if (theta < 1e-8) {
    w = 1.0 - theta * theta / 8.0;
    k = 0.5 - theta * theta / 48.0;
  } else {
    w = std::cos(half);
    k = std::sin(half) / theta;
  }
  Quat q(w, k * phi.x(), k * phi.y(), k * phi.z());
  return q.normalized();
}

Vec3 quat_log(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // shortest rotation, |φ| ≤ π
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-8) {
    // θ ≈ 2 s / w, φ ≈ 2 v / w (1 - s²/(3w²))
    const double w = q.w();
    return (2.0 / w) * (1.0 - s * s / (3.0 * w * w)) * v;
  }
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * v;
}

Mat3 so3_exp(const Vec3& phi) {
  return quat_exp(phi).toRotationMatrix();
}

Vec3 so3_log(const Mat3& R) {
  return quat_log(Quat(R));
}

Mat3 so3_left_jacobian(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 S = skew(phi);
  if (theta < 1e-6) return Mat3::Identity() + 0.5 * S + S * S / 6.0;
  const double t2 = theta * theta;
  return Mat3::Identity() + (1.0 - std::cos(theta)) / t2 * S + (theta - std::sin(theta)) / (t2 * theta) * S * S;
}

Mat3 so3_left_jacobian_inverse(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 S = skew(phi);
  if (theta < 1e-6) return Mat3::Identity() - 0.5 * S + S * S / 12.0;
  const double t2 = theta * theta;
  const double c = (1.0 / t2) - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  return Mat3::Identity() - 0.5 * S + c * S * S;
}

Eigen::Matrix4d quat_left_matrix(const Quat& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  Eigen::Matrix4d L;
  L << w, -x, -y, -z,  //
      x, w, -z, y,     //
      y, z, w, -x,     //
      z, -y, x, w;
  return L;
}

Eigen::Matrix4d quat_right_matrix(const Quat& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  Eigen::Matrix4d R;
  R << w, -x, -y, -z,  //
      x, w, z, -y,     //
      y, -z, w, x,     //
      z, y, -x, w;
  return R;
}

Eigen::Matrix<double, 3, 4> d_rotate_by_dq(const Quat& q, const Vec3& a) {
  // R(q) a for R(q) = the (unnormalised) bilinear rotation matrix of q = [w x y z]:
  // R = [w²+x²-y²-z², 2(xy-wz), 2(xz+wy); 2(xy+wz), w²-x²+y²-z², 2(yz-wx); 2(xz-wy), 2(yz+wx), w²-x²-y²+z²]
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double ax = a.x(), ay = a.y(), az = a.z();
  Eigen::Matrix<double, 3, 4> J;
  // columns: ∂/∂w, ∂/∂x, ∂/∂y, ∂/∂z
  J.col(0) << 2 * (w * ax - z * ay + y * az), 2 * (z * ax + w * ay - x * az), 2 * (-y * ax + x * ay + w * az);
  J.col(1) << 2 * (x * ax + y * ay + z * az), 2 * (y * ax - x * ay - w * az), 2 * (z * ax + w * ay - x * az);
  J.col(2) << 2 * (-y * ax + x * ay + w * az), 2 * (x * ax + y * ay + z * az), 2 * (-w * ax + z * ay - y * az);
  J.col(3) << 2 * (-z * ax - w * ay + x * az), 2 * (w * ax - z * ay + y * az), 2 * (x * ax + y * ay + z * az);
  return J;
}

bool is_rotation(const Mat3& R, double tol) {
  if (!R.allFinite()) return false;
  if ((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() > tol) return false;
  return std::abs(R.determinant() - 1.0) <= tol;
}

}  // namespace parallax::geometry
