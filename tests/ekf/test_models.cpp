// Jacobians of the EKF models against central differences (tests/support/jacobian_check.hpp).
#include <gtest/gtest.h>

#include "jacobian_check.hpp"

#include "parallax/ekf/models.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::ekf {
namespace {

using Eigen::VectorXd;
using test::jacobian_matches;

Quat q_of(const VectorXd& v, int o) {
  return Quat(v(o), v(o + 1), v(o + 2), v(o + 3));
}

geometry::Camera distorted_camera() {
  geometry::CameraIntrinsics k;
  k.model = geometry::DistortionModel::kRadTan;
  k.distortion = {-0.1, 0.02, 0.001, -0.0005, 0.0};
  return geometry::Camera(k);
}

Vec13 camera_state() {
  Vec13 x;
  const Quat q = geometry::quat_exp(Vec3(0.2, -0.3, 0.1));
  x << 0.3, -0.2, 0.5, q.w(), q.x(), q.y(), q.z(), 0.4, -0.1, 0.2, 0.3, -0.5, 0.2;
  return x;
}

TEST(Models, QuatFromRotvecJacobian) {
  for (const Vec3& v : {Vec3(0.3, -0.2, 0.5), Vec3(1e-4, 2e-4, -1e-4), Vec3(2.0, 0.1, -1.0)}) {
    Eigen::Matrix<double, 4, 3> J;
    quat_from_rotvec(v, &J);
    auto f = [](const VectorXd& a) {
      const Quat q = quat_from_rotvec(a);
      return VectorXd(Vec4(q.w(), q.x(), q.y(), q.z()));
    };
    EXPECT_TRUE(jacobian_matches(f, v, J));
  }
}

TEST(Models, MotionModelJacobians) {
  const Vec13 x = camera_state();
  const double dt = 1.0 / 30;
  Mat13 F;
  Mat13x6 G;
  predict_camera(x, dt, &F, &G);
  auto fx = [dt](const VectorXd& a) { return VectorXd(predict_camera(Vec13(a), dt)); };
  EXPECT_TRUE(jacobian_matches(fx, x, F));
  // noise: V enters v (and r via v Δt), Ω enters ω (and q via ω Δt)
  auto fn = [&x, dt](const VectorXd& n) {
    Vec13 xx = x;
    xx.segment<3>(7) += n.head<3>();
    xx.segment<3>(10) += n.tail<3>();
    return VectorXd(predict_camera(xx, dt));
  };
  EXPECT_TRUE(jacobian_matches(fn, VectorXd::Zero(6), G));
}

TEST(Models, MotionModelKeepsUnitQuaternion) {
  Vec13 x = camera_state();
  for (int i = 0; i < 1000; ++i) x = predict_camera(x, 0.05);
  EXPECT_NEAR(x.segment<4>(3).norm(), 1.0, 1e-9);
  // constant velocity: position advanced by v·t exactly
  EXPECT_NEAR((x.head<3>() - (camera_state().head<3>() + 50.0 * camera_state().segment<3>(7))).norm(), 0.0, 1e-9);
}

TEST(Models, InverseDepthProjectionJacobians) {
  for (const auto& cam : {geometry::Camera(geometry::CameraIntrinsics{}), distorted_camera()}) {
    const Vec13 xc = camera_state();
    const Vec3 r = xc.head<3>();
    const Quat q = q_of(xc, 3);
    // A feature anchored elsewhere, in front of the camera.
    const Vec3 p_c(0.2, -0.1, 2.5);
    const Vec3 p_w = rotation_bilinear(q) * p_c + r;
    const Vec3 anchor = r + Vec3(-0.2, 0.1, -0.05);
    const Vec3 d = (p_w - anchor).normalized();
    Vec6 y;
    y << anchor, std::atan2(d.x(), d.z()), std::atan2(-d.y(), std::hypot(d.x(), d.z())), 1.0 / (p_w - anchor).norm();
    Vec2 uv;
    Mat27 J_x;
    Mat26 J_y;
    ASSERT_TRUE(project_inverse_depth(cam, r, q, y, uv, &J_x, &J_y));
    Vec2 uv_xyz;
    ASSERT_TRUE(project_xyz(cam, r, q, p_w, uv_xyz));
    EXPECT_NEAR((uv - uv_xyz).norm(), 0.0, 1e-9);  // same point, same pixel
    VectorXd rq(7);
    rq << r, q.w(), q.x(), q.y(), q.z();
    auto f_x = [&](const VectorXd& a) {
      Vec2 o;
      project_inverse_depth(cam, a.head<3>(), q_of(a, 3), y, o);
      return VectorXd(o);
    };
    auto f_y = [&](const VectorXd& a) {
      Vec2 o;
      project_inverse_depth(cam, r, q, Vec6(a), o);
      return VectorXd(o);
    };
    EXPECT_TRUE(jacobian_matches(f_x, rq, J_x, 1e-6, 1e-5, 1e-4));
    EXPECT_TRUE(jacobian_matches(f_y, y, J_y, 1e-6, 1e-5, 1e-4));
  }
}

TEST(Models, XyzProjectionJacobians) {
  for (const auto& cam : {geometry::Camera(geometry::CameraIntrinsics{}), distorted_camera()}) {
    const Vec13 xc = camera_state();
    const Vec3 r = xc.head<3>();
    const Quat q = q_of(xc, 3);
    const Vec3 p_w = rotation_bilinear(q) * Vec3(-0.3, 0.2, 1.7) + r;
    Vec2 uv;
    Mat27 J_x;
    Mat23 J_y;
    ASSERT_TRUE(project_xyz(cam, r, q, p_w, uv, &J_x, &J_y));
    VectorXd rq(7);
    rq << r, q.w(), q.x(), q.y(), q.z();
    auto f_x = [&](const VectorXd& a) {
      Vec2 o;
      project_xyz(cam, a.head<3>(), q_of(a, 3), p_w, o);
      return VectorXd(o);
    };
    auto f_y = [&](const VectorXd& a) {
      Vec2 o;
      project_xyz(cam, r, q, Vec3(a), o);
      return VectorXd(o);
    };
    EXPECT_TRUE(jacobian_matches(f_x, rq, J_x, 1e-6, 1e-5, 1e-4));
    EXPECT_TRUE(jacobian_matches(f_y, p_w, J_y, 1e-6, 1e-5, 1e-4));
  }
}

TEST(Models, InverseDepthToXyzJacobian) {
  Vec6 y;
  y << 0.1, -0.4, 0.3, 0.7, -0.2, 0.35;
  Mat36 J;
  const Vec3 p = inverse_depth_to_xyz(y, &J);
  EXPECT_NEAR((p - y.head<3>()).norm(), 1.0 / 0.35, 1e-12);  // |m| = 1
  auto f = [](const VectorXd& a) { return VectorXd(inverse_depth_to_xyz(Vec6(a))); };
  EXPECT_TRUE(jacobian_matches(f, y, J));
}

TEST(Models, InitInverseDepthJacobiansAndRoundTrip) {
  const auto cam = distorted_camera();
  const Vec13 xc = camera_state();
  const Vec3 r = xc.head<3>();
  const Quat q = q_of(xc, 3);
  const Vec2 uv(410.3, 122.7);
  Vec6 y;
  Mat6x7 J_x;
  Eigen::Matrix<double, 6, 2> J_uv;
  ASSERT_TRUE(init_inverse_depth(cam, r, q, uv, 0.5, y, &J_x, &J_uv));
  Vec2 back;
  ASSERT_TRUE(project_inverse_depth(cam, r, q, y, back));
  EXPECT_NEAR((back - uv).norm(), 0.0, 1e-6);  // the ray reprojects onto its pixel
  VectorXd rq(7);
  rq << r, q.w(), q.x(), q.y(), q.z();
  auto f_x = [&](const VectorXd& a) {
    Vec6 o;
    init_inverse_depth(cam, a.head<3>(), q_of(a, 3), uv, 0.5, o);
    return VectorXd(o);
  };
  auto f_uv = [&](const VectorXd& a) {
    Vec6 o;
    init_inverse_depth(cam, r, q, Vec2(a), 0.5, o);
    return VectorXd(o);
  };
  EXPECT_TRUE(jacobian_matches(f_x, rq, J_x, 1e-6, 1e-6, 1e-4));
  EXPECT_TRUE(jacobian_matches(f_uv, uv, J_uv, 1e-4, 1e-7, 1e-4));
}

TEST(Models, SecondCameraJacobians) {
  const auto cam = distorted_camera();
  const geometry::SE3 T_w_c2(geometry::quat_exp(Vec3(0.1, 0.6, -0.05)), Vec3(-1.0, 0.2, 0.4));
  const Vec3 p_w = T_w_c2 * Vec3(0.1, 0.15, 2.0);
  const Vec3 anchor(0.5, -0.2, 0.1);
  const Vec3 d = (p_w - anchor).normalized();
  Vec6 y;
  y << anchor, std::atan2(d.x(), d.z()), std::atan2(-d.y(), std::hypot(d.x(), d.z())), 1.0 / (p_w - anchor).norm();
  Vec2 uv, uv_xyz;
  Mat26 J_y, J_pose, J_pose_xyz;
  Mat23 J_p;
  ASSERT_TRUE(project_inverse_depth_second(cam, T_w_c2, y, uv, &J_y, &J_pose));
  ASSERT_TRUE(project_xyz_second(cam, T_w_c2, p_w, uv_xyz, &J_p, &J_pose_xyz));
  EXPECT_NEAR((uv - uv_xyz).norm(), 0.0, 1e-9);
  auto f_y = [&](const VectorXd& a) {
    Vec2 o;
    project_inverse_depth_second(cam, T_w_c2, Vec6(a), o);
    return VectorXd(o);
  };
  EXPECT_TRUE(jacobian_matches(f_y, y, J_y, 1e-6, 1e-5, 1e-4));
  // pose perturbation in the project convention: p = p̂ + δp, R = exp(δθ) R̂
  auto perturbed = [&](const VectorXd& e) {
    return geometry::SE3(geometry::quat_exp(e.tail<3>()) * T_w_c2.quaternion(), T_w_c2.translation() + e.head<3>());
  };
  auto f_pose = [&](const VectorXd& e) {
    Vec2 o;
    project_inverse_depth_second(cam, perturbed(e), y, o);
    return VectorXd(o);
  };
  auto f_pose_xyz = [&](const VectorXd& e) {
    Vec2 o;
    project_xyz_second(cam, perturbed(e), p_w, o);
    return VectorXd(o);
  };
  auto f_p = [&](const VectorXd& a) {
    Vec2 o;
    project_xyz_second(cam, T_w_c2, Vec3(a), o);
    return VectorXd(o);
  };
  EXPECT_TRUE(jacobian_matches(f_pose, VectorXd::Zero(6), J_pose, 1e-6, 1e-5, 1e-4));
  EXPECT_TRUE(jacobian_matches(f_pose_xyz, VectorXd::Zero(6), J_pose_xyz, 1e-6, 1e-5, 1e-4));
  EXPECT_TRUE(jacobian_matches(f_p, p_w, J_p, 1e-6, 1e-5, 1e-4));
}

TEST(Models, RotationErrorJacobian) {
  const Quat q_hat = geometry::quat_exp(Vec3(0.4, -0.2, 0.9));
  const Mat34 J = rotation_error_jacobian(q_hat);
  // δθ(q) = log(q ⊗ q̂*) ; its Jacobian at q̂ must equal J
  auto f = [&](const VectorXd& a) {
    const Quat q(a(0), a(1), a(2), a(3));
    return VectorXd(geometry::quat_log(q.normalized() * q_hat.conjugate()));
  };
  // normalisation removes the radial direction; compare on the tangent (J is applied to
  // covariances of unit quaternions, whose radial component is zero)
  const Eigen::Matrix4d Jn = normalization_jacobian(q_hat);
  EXPECT_TRUE(jacobian_matches(f, Vec4(q_hat.w(), q_hat.x(), q_hat.y(), q_hat.z()), J * Jn));
}

TEST(Models, LinearityIndexShrinksWithParallax) {
  Vec6 y;
  y << 0, 0, 0, 0, 0, 0.5;  // point at (0, 0, 2)
  const double L_near = linearity_index(y, 0.1, Vec3(0.05, 0, 0));
  const double L_far = linearity_index(y, 0.1, Vec3(1.0, 0, 0));
  EXPECT_GT(L_near, L_far);
  // L = 4 σ_d |cos α| / d with σ_d = 0.1/0.25, d = |(−1, 0, 2)|, cos α = 2/d
  const double d = std::sqrt(5.0);
  EXPECT_NEAR(L_far, 4.0 * 0.4 * (2.0 / d) / d, 1e-12);
}

}  // namespace
}  // namespace parallax::ekf
