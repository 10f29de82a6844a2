#include <random>

#include <gtest/gtest.h>

#include "jacobian_check.hpp"

#include "parallax/geometry/se3.hpp"

namespace parallax::geometry {
namespace {

Vec3 random_vec(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0.0, scale);
  return {n(rng), n(rng), n(rng)};
}

TEST(So3, ExpLogRoundTrip) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    Vec3 phi = random_vec(rng, 1.0);
    if (phi.norm() > 3.0) phi *= 3.0 / phi.norm();
    EXPECT_LT((quat_log(quat_exp(phi)) - phi).norm(), 1e-10) << phi.transpose();
    EXPECT_LT((so3_log(so3_exp(phi)) - phi).norm(), 1e-9);
  }
  // Near zero (Taylor branch) and exactly zero.
  const Vec3 tiny(1e-10, -2e-10, 3e-11);
  EXPECT_LT((quat_log(quat_exp(tiny)) - tiny).norm(), 1e-18);
  EXPECT_EQ(quat_log(Quat::Identity()), Vec3::Zero());
}

TEST(So3, ExpMatchesAngleAxis) {
  const Vec3 phi(0.3, -0.2, 0.9);
  const Mat3 R = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  EXPECT_LT((so3_exp(phi) - R).norm(), 1e-12);
  EXPECT_TRUE(is_rotation(so3_exp(phi)));
  EXPECT_FALSE(is_rotation(2.0 * Mat3::Identity()));
}

TEST(So3, LeftJacobianAgainstNumeric) {
  const Vec3 phi(0.4, 0.1, -0.7);
  // exp(φ + δ) exp(φ)⁻¹ ≈ exp(J_l δ)
  auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    return so3_log(so3_exp(phi + Vec3(d)) * so3_exp(phi).transpose());
  };
  EXPECT_TRUE(test::jacobian_matches(f, Eigen::VectorXd::Zero(3), so3_left_jacobian(phi)));
  EXPECT_LT((so3_left_jacobian(phi) * so3_left_jacobian_inverse(phi) - Mat3::Identity()).norm(), 1e-12);
}

TEST(So3, QuaternionMultiplicationMatrices) {
  const Quat p = quat_exp(Vec3(0.1, 0.2, 0.3)), q = quat_exp(Vec3(-0.5, 0.4, 0.2));
  auto wxyz = [](const Quat& x) { return Vec4(x.w(), x.x(), x.y(), x.z()); };
  EXPECT_LT((quat_left_matrix(p) * wxyz(q) - wxyz(p * q)).norm(), 1e-12);
  EXPECT_LT((quat_right_matrix(q) * wxyz(p) - wxyz(p * q)).norm(), 1e-12);
}

TEST(So3, RotateJacobianWrtQuaternion) {
  const Quat q = quat_exp(Vec3(0.3, -0.6, 0.2));
  const Vec3 a(1.0, -2.0, 0.5);
  auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    // Bilinear (unnormalised) rotation q a q*, as used by the EKF.
    Quat qq(x[0], x[1], x[2], x[3]);
    Quat av(0, a.x(), a.y(), a.z());
    return (qq * av * qq.conjugate()).vec();
  };
  EXPECT_TRUE(test::jacobian_matches(f, Vec4(q.w(), q.x(), q.y(), q.z()), d_rotate_by_dq(q, a)));
}

TEST(SE3, ExpLogRoundTripAndComposition) {
  std::mt19937 rng(2);
  for (int i = 0; i < 100; ++i) {
    Vec6 xi;
    xi << random_vec(rng, 2.0), random_vec(rng, 0.8);
    const SE3 T = SE3::exp(xi);
    EXPECT_LT((T.log() - xi).norm(), 1e-9);
    const SE3 U = SE3::exp(Vec6::Constant(0.1 * i));
    const Vec3 p = random_vec(rng, 3.0);
    EXPECT_LT(((T * U) * p - T * (U * p)).norm(), 1e-12);
    EXPECT_LT((T.inverse() * (T * p) - p).norm(), 1e-12);
    EXPECT_LT(((T * T.inverse()).matrix() - Mat4::Identity()).norm(), 1e-12);
    EXPECT_LT(((T * U).matrix() - T.matrix() * U.matrix()).norm(), 1e-12);
  }
}

TEST(SE3, AdjointProperty) {
  Vec6 a, b;
  a << 0.5, -1, 2, 0.2, 0.3, -0.4;
  b << 0.01, 0.02, -0.03, 0.004, -0.002, 0.001;
  const SE3 T = SE3::exp(a);
  const SE3 lhs = T * SE3::exp(b) * T.inverse();
  const SE3 rhs = SE3::exp(T.adjoint() * b);
  EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-12);
}

// The pose Jacobian of a point in a camera (the one the matcher, the alignment and the EKF
// use) against central differences of p_c(δp, δθ) = (exp(δθ) R̂)ᵀ (p_w − ĉ − δp), for a
// Euclidean point (w = 1) and a homogeneous one (d = w (p_w − ĉ), p_c ∝ Rᵀ d).
TEST(SE3, PointInCameraPoseJacobianMatchesCentralDifferences) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    Vec6 xi;
    xi.head<3>() = random_vec(rng, 2.0);
    xi.tail<3>() = random_vec(rng, 1.0);
    const SE3 T = SE3::exp(xi);
    const Vec3 p_w = T.translation() + random_vec(rng, 3.0);
    const double w = trial % 2 == 0 ? 1.0 : 0.3 + 0.1 * trial;
    auto f = [&](const Eigen::VectorXd& e) -> Eigen::VectorXd {
      const Mat3 R = so3_exp(Vec3(e.tail<3>())) * T.rotation();
      const Vec3 c = T.translation() + Vec3(e.head<3>());
      return R.transpose() * (w * (p_w - c));
    };
    const Eigen::Matrix<double, 3, 6> J = point_in_camera_pose_jacobian(T, w * (p_w - T.translation()), w);
    EXPECT_TRUE(test::jacobian_matches(f, Eigen::VectorXd::Zero(6), J)) << "trial " << trial;
  }
}

TEST(SE3, CovarianceValidity) {
  Mat6 P = Mat6::Identity();
  EXPECT_TRUE(is_valid_covariance(P));
  P(0, 1) = 0.5;  // asymmetric
  EXPECT_FALSE(is_valid_covariance(P));
  P = -Mat6::Identity();
  EXPECT_FALSE(is_valid_covariance(P));
  P = Mat6::Identity();
  P(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(is_valid_covariance(P));
}

}  // namespace
}  // namespace parallax::geometry
