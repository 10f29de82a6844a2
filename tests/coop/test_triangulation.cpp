// Midpoint triangulation: exactness, analytic Jacobians against central differences, and the
// first-order covariance against a Monte-Carlo estimate.
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "jacobian_check.hpp"

#include "parallax/coop/triangulation.hpp"
#include "parallax/geometry/so3.hpp"

using namespace parallax;
using namespace parallax::coop;
using geometry::Camera;
using geometry::CameraIntrinsics;
using geometry::SE3;

namespace {

CameraIntrinsics cam_k(bool distorted) {
  CameraIntrinsics k;
  k.fx = 480;
  k.fy = 470;
  k.cx = 318.2;
  k.cy = 241.9;
  if (distorted) {
    k.model = geometry::DistortionModel::kRadTan;
    k.distortion = {-0.2, 0.05, 0.0008, -0.0004, 0.0};
  }
  return k;
}

struct Pair {
  Camera cam1{cam_k(false)}, cam2{cam_k(true)};
  PoseWithCovariance pose1, pose2;
  Pair() {
    pose1.T_w_c = SE3(geometry::quat_exp(Vec3(0.02, 0.1, -0.03)), Vec3(0.1, -0.2, 0.05));
    pose2.T_w_c = SE3(geometry::quat_exp(Vec3(-0.03, -0.25, 0.04)), Vec3(1.1, -0.1, 0.2));
    Vec6 s;
    s << 0.01, 0.02, 0.015, 0.004, 0.003, 0.005;  // m, rad
    pose2.cov = s.cwiseAbs2().asDiagonal();
    pose1.cov = 0.5 * pose2.cov;
  }
};

}  // namespace

TEST(Triangulation, ExactCorrespondencesRecoverThePoint) {
  Pair p;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> ux(-1.0, 1.5), uz(2.0, 8.0);
  int n = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3 X(ux(rng), ux(rng) * 0.6, uz(rng));
    TriangulationInput in;
    in.pose1 = p.pose1;
    in.pose2 = p.pose2;
    if (!p.cam1.project(p.pose1.T_w_c.inverse() * X, in.uv1) || !p.cam2.project(p.pose2.T_w_c.inverse() * X, in.uv2))
      continue;
    const Triangulation t = triangulate(p.cam1, p.cam2, in);
    ASSERT_TRUE(t.ok);
    EXPECT_LT((t.p_w - X).norm(), 1e-9) << X.transpose();
    EXPECT_LT(t.gap, 1e-9);
    EXPECT_FALSE(t.behind);
    const Vec3 a = p.pose1.T_w_c.translation() - X, b = p.pose2.T_w_c.translation() - X;
    EXPECT_NEAR(t.parallax_rad, std::acos(a.normalized().dot(b.normalized())), 1e-9);
    ++n;
  }
  EXPECT_GT(n, 100);
}

TEST(Triangulation, BehindCameraIsFlagged) {
  Pair p;
  // Rays that meet behind camera 1: pixels of a point in front of camera 2 only.
  TriangulationInput in;
  in.pose1.T_w_c = SE3(Quat::Identity(), Vec3::Zero());
  in.pose2.T_w_c = SE3(geometry::quat_exp(Vec3(0, std::numbers::pi, 0)), Vec3(1, 0, 4));  // faces camera 1
  const Vec3 X(0.5, 0.1, -2.0);  // behind camera 1, in front of camera 2
  ASSERT_TRUE(p.cam2.project(in.pose2.T_w_c.inverse() * X, in.uv2));
  // Camera 1 sees the mirror direction: the pixel of −X (ray through it passes behind).
  ASSERT_TRUE(p.cam1.project(-X, in.uv1));
  const Triangulation t = triangulate(p.cam1, p.cam2, in);
  ASSERT_TRUE(t.ok);
  EXPECT_TRUE(t.behind);
}

TEST(Triangulation, MidpointJacobianMatchesNumeric) {
  const Vec3 c1(0.1, 0.2, -0.1), d1(0.2, -0.1, 1.0), c2(1.0, -0.1, 0.3), d2(-0.3, 0.05, 1.1);
  Eigen::Matrix<double, 3, 12> J;
  Vec3 X;
  ASSERT_TRUE(ray_midpoint(c1, d1, c2, d2, X, &J));
  Eigen::VectorXd x0(12);
  x0 << c1, d1, c2, d2;
  auto f = [](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    Vec3 out;
    ray_midpoint(x.segment<3>(0), x.segment<3>(3), x.segment<3>(6), x.segment<3>(9), out);
    return out;
  };
  EXPECT_TRUE(test::jacobian_matches(f, x0, J));
}

TEST(Triangulation, FullJacobianMatchesNumeric) {
  Pair p;
  const Vec3 X(0.4, 0.1, 4.0);
  TriangulationInput in;
  in.pose1 = p.pose1;
  in.pose2 = p.pose2;
  ASSERT_TRUE(p.cam1.project(p.pose1.T_w_c.inverse() * X, in.uv1));
  ASSERT_TRUE(p.cam2.project(p.pose2.T_w_c.inverse() * X, in.uv2));
  in.uv2 += Vec2(0.7, -0.4);  // rays that do not meet exactly
  const Triangulation t = triangulate(p.cam1, p.cam2, in);
  ASSERT_TRUE(t.ok);
  auto f = [&](const Eigen::VectorXd& e) -> Eigen::VectorXd {
    TriangulationInput q = in;
    q.uv1 += e.segment<2>(0);
    q.uv2 += e.segment<2>(2);
    q.pose1.T_w_c = SE3(Quat(geometry::so3_exp(e.segment<3>(7)) * in.pose1.T_w_c.rotation()),
                        in.pose1.T_w_c.translation() + e.segment<3>(4));
    q.pose2.T_w_c = SE3(Quat(geometry::so3_exp(e.segment<3>(13)) * in.pose2.T_w_c.rotation()),
                        in.pose2.T_w_c.translation() + e.segment<3>(10));
    return triangulate(p.cam1, p.cam2, q).p_w;
  };
  EXPECT_TRUE(test::jacobian_matches(f, Eigen::VectorXd::Zero(16), t.J, 1e-6, 1e-6, 1e-4));
}

// Σ_X from first-order propagation against the sample covariance of 20000 noisy
// triangulations (pixel noise σ = 1 px in both images, pose-2 noise from its covariance).
TEST(Triangulation, CovarianceMatchesMonteCarlo) {
  Pair p;
  const Vec3 X(0.3, -0.2, 3.5);
  TriangulationInput in;
  in.pose1 = p.pose1;
  in.pose2 = p.pose2;
  in.pixel_sigma = 1.0;
  ASSERT_TRUE(p.cam1.project(p.pose1.T_w_c.inverse() * X, in.uv1));
  ASSERT_TRUE(p.cam2.project(p.pose2.T_w_c.inverse() * X, in.uv2));
  for (bool with_pose1 : {false, true}) {
    in.include_pose1_covariance = with_pose1;
    const Triangulation t = triangulate(p.cam1, p.cam2, in);
    ASSERT_TRUE(t.ok);
    std::mt19937 rng(123);
    std::normal_distribution<double> g(0, 1);
    const Eigen::LLT<Mat6> L2(p.pose2.cov), L1(p.pose1.cov);
    const int n = 20000;
    std::vector<Vec3> xs;
    Vec3 mean = Vec3::Zero();
    for (int i = 0; i < n; ++i) {
      TriangulationInput q = in;
      q.uv1 += Vec2(g(rng), g(rng));
      q.uv2 += Vec2(g(rng), g(rng));
      Vec6 z2, z1;
      for (int k = 0; k < 6; ++k) z2[k] = g(rng);
      for (int k = 0; k < 6; ++k) z1[k] = g(rng);
      const Vec6 e2 = L2.matrixL() * z2;
      q.pose2.T_w_c = SE3(Quat(geometry::so3_exp(e2.tail<3>()) * in.pose2.T_w_c.rotation()),
                          in.pose2.T_w_c.translation() + e2.head<3>());
      if (with_pose1) {
        const Vec6 e1 = L1.matrixL() * z1;
        q.pose1.T_w_c = SE3(Quat(geometry::so3_exp(e1.tail<3>()) * in.pose1.T_w_c.rotation()),
                            in.pose1.T_w_c.translation() + e1.head<3>());
      }
      const Triangulation s = triangulate(p.cam1, p.cam2, q);
      ASSERT_TRUE(s.ok);
      xs.push_back(s.p_w);
      mean += s.p_w;
    }
    mean /= n;
    Mat3 C = Mat3::Zero();
    for (const auto& x : xs) C += (x - mean) * (x - mean).transpose();
    C /= (n - 1);
    // Relative Frobenius error; the sampling error of a covariance from 20000 samples is ~1-2%.
    const double rel = (C - t.cov).norm() / t.cov.norm();
    EXPECT_LT(rel, 0.06) << "with_pose1=" << with_pose1 << "\nMC:\n" << C << "\nanalytic:\n" << t.cov;
    EXPECT_LT((mean - X).norm(), 0.05 * std::sqrt(t.cov.trace()) + 1e-3);
  }
}
