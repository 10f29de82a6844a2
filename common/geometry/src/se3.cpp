#include "parallax/geometry/se3.hpp"

#include <Eigen/Eigenvalues>

namespace parallax::geometry {

SE3 SE3::exp(const Vec6& xi) {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  return {quat_exp(phi), so3_left_jacobian(phi) * rho};
}

Vec6 SE3::log() const {
  Vec6 xi;
  const Vec3 phi = quat_log(q_);
  xi.head<3>() = so3_left_jacobian_inverse(phi) * t_;
  xi.tail<3>() = phi;
  return xi;
}

SE3 SE3::inverse() const {
  const Quat qi = q_.conjugate();
  return {qi, -(qi * t_)};
}

Mat4 SE3::matrix() const {
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = rotation();
  M.topRightCorner<3, 1>() = t_;
  return M;
}

Eigen::Matrix<double, 3, 6> point_in_camera_pose_jacobian(const SE3& T_w_c, const Vec3& d_w, double w) {
  const Mat3 Rt = T_w_c.rotation().transpose();
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = -w * Rt;
  J.rightCols<3>() = Rt * skew(d_w);
  return J;
}

Mat6 SE3::adjoint() const {
  Mat6 A = Mat6::Zero();
  const Mat3 R = rotation();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = skew(t_) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

bool is_valid_covariance(const Eigen::Ref<const Eigen::MatrixXd>& P, double tol) {
  if (P.rows() != P.cols() || !P.allFinite()) return false;
  const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > tol * scale) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (P + P.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff() >= -tol * scale;
}

}  // namespace parallax::geometry
