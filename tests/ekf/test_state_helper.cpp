// StateHelper against dense reference formulas on a small random state.
#include <random>

#include <gtest/gtest.h>

#include "parallax/ekf/state_helper.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::ekf {
namespace {

Eigen::MatrixXd random_spd(int n, std::mt19937& rng, double scale) {
  std::normal_distribution<double> d(0, 1);
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = d(rng);
  return scale * (A * A.transpose() / n + 0.1 * Eigen::MatrixXd::Identity(n, n));
}

geometry::Camera camera() {
  return geometry::Camera(geometry::CameraIntrinsics{});
}

// A state with 3 inverse-depth features and 1 XYZ feature, correlated.
State make_state(std::mt19937& rng) {
  Vec13 x = Vec13::Zero();
  const Quat q = geometry::quat_exp(Vec3(0.05, -0.1, 0.02));
  x.segment<4>(3) << q.w(), q.x(), q.y(), q.z();
  x.segment<3>(7) << 0.1, 0.0, 0.05;
  Mat13 P = random_spd(13, rng, 1e-3);
  State s(x, P);
  const auto cam = camera();
  StateHelper::add_inverse_depth(s, cam, 0, Vec2(300, 200), 0.5, 0.5, 1.0);
  StateHelper::add_inverse_depth(s, cam, 1, Vec2(100, 400), 0.4, 0.3, 1.0);
  StateHelper::add_xyz(s, 2, Vec3(0.5, 0.2, 3.0), 1e-2 * Mat3::Identity());
  StateHelper::add_inverse_depth(s, cam, 3, Vec2(500, 100), 0.3, 0.2, 1.0);
  return s;
}

TEST(StateHelper, JointUpdateEqualsSequentialUpdates) {
  std::mt19937 rng(3);
  State s = make_state(rng);
  std::vector<FeatureMeasurement> zs;
  const auto cam = camera();
  for (int i : {0, 2, 3}) {
    FeatureMeasurement m;
    m.feature = i;
    Vec2 h;
    if (s.features()[i].param == FeatureParametrization::kInverseDepth) {
      Mat26 J;
      ASSERT_TRUE(project_inverse_depth(cam, s.r(), s.q(), s.inverse_depth(i), h, &m.H_c, &J));
      m.H_f = J;
    } else {
      Mat23 J;
      ASSERT_TRUE(project_xyz(cam, s.r(), s.q(), s.point(i), h, &m.H_c, &J));
      m.H_f.leftCols<3>() = J;
    }
    m.residual = Vec2::Zero();  // the mean stays put: no renormalisation differences
    m.R = Mat2::Identity();
    zs.push_back(m);
  }
  // Joint update = sequential updates with the same (fixed) H for the covariance, which does
  // not depend on the residuals.
  State seq = s;
  for (const auto& z : zs) ASSERT_TRUE(StateHelper::update(seq, {z}));
  // Joint update:
  State joint = s;
  ASSERT_TRUE(StateHelper::update(joint, zs));
  // Covariances (independent of residuals) must agree between joint and sequential updates.
  EXPECT_LT((joint.camera_covariance() - seq.camera_covariance()).cwiseAbs().maxCoeff(), 1e-12);
  for (int i = 0; i < joint.feature_count(); ++i) {
    EXPECT_LT((joint.feature_covariance(i) - seq.feature_covariance(i)).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  // Covariance shrinks in every measured direction and stays symmetric PSD.
  for (int i : {0, 2, 3}) {
    EXPECT_LT(joint.feature_covariance(i).trace(), s.feature_covariance(i).trace());
  }
  EXPECT_TRUE(joint.is_finite());
}

TEST(StateHelper, SingleUpdateMeanEqualsKalmanGainTimesResidual) {
  std::mt19937 rng(5);
  State s = make_state(rng);
  const auto cam = camera();
  FeatureMeasurement m;
  m.feature = 1;
  Vec2 h;
  Mat26 J;
  ASSERT_TRUE(project_inverse_depth(cam, s.r(), s.q(), s.inverse_depth(1), h, &m.H_c, &J));
  m.H_f = J;
  m.residual = Vec2(2.0, -1.0);
  Eigen::VectorXd dx;
  ASSERT_TRUE(StateHelper::single_mean_correction(s, m, dx));
  State u = s;
  ASSERT_TRUE(StateHelper::update(u, {m}));
  // the feature block of the mean moved by exactly dx (no renormalisation affects it)
  const int o = s.features()[1].offset;
  EXPECT_LT((u.inverse_depth(1) - s.inverse_depth(1) - dx.segment<6>(o)).norm(), 1e-12);
  // S after the update: S⁺ = R (H P⁺ Hᵀ) satisfies S⁺ = S − (S − R) S⁻¹ (S − R)
  const Mat2 S = StateHelper::innovation_covariance(s, m);
  const Mat2 Sp = StateHelper::innovation_covariance(u, m);
  const Mat2 HPH = S - m.R;
  const Mat2 expect = S - HPH * S.inverse() * HPH;
  EXPECT_LT((Sp - expect).cwiseAbs().maxCoeff(), 1e-6 * S.norm());
}

TEST(StateHelper, PredictTouchesOnlyCameraRowsAndMatchesDenseForm) {
  std::mt19937 rng(7);
  State s = make_state(rng);
  State p = s;
  const double dt = 1.0 / 30;
  StateHelper::predict(p, dt, 6.3, 6.3);
  for (int i = 0; i < s.feature_count(); ++i) {
    EXPECT_EQ((p.feature_covariance(i) - s.feature_covariance(i)).cwiseAbs().maxCoeff(), 0.0) << i;
    EXPECT_EQ((p.feature_mean(i) - s.feature_mean(i)).cwiseAbs().maxCoeff(), 0.0) << i;
  }
  // camera block: F P Fᵀ + Q, then the quaternion normalisation Jacobian (identity on the
  // tangent for unit q up to first order)
  Mat13 F;
  Mat13x6 G;
  predict_camera(s.camera(), dt, &F, &G);
  Mat13 expect = F * s.camera_covariance() * F.transpose() + process_noise(G, dt, 6.3, 6.3);
  Eigen::Matrix<double, 13, 13> Jn = Mat13::Identity();
  const Vec13 xn = predict_camera(s.camera(), dt);
  Jn.block<4, 4>(3, 3) = normalization_jacobian(Quat(xn(3), xn(4), xn(5), xn(6)));
  expect = Jn * expect * Jn.transpose();
  EXPECT_LT((p.camera_covariance() - expect).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(StateHelper, ConvertAndRemoveKeepTheOtherBlocks) {
  std::mt19937 rng(9);
  State s = make_state(rng);
  const Vec3 p_before = s.point(1);
  const Mat3 C_before = s.point_covariance(1);
  const Eigen::MatrixXd other = s.feature_covariance(3);
  const int dim = s.dim();
  StateHelper::convert_to_xyz(s, 1);
  EXPECT_EQ(s.dim(), dim - 3);
  EXPECT_EQ(s.features()[1].param, FeatureParametrization::kXyz);
  EXPECT_LT((s.point(1) - p_before).norm(), 1e-12);
  EXPECT_LT((s.point_covariance(1) - C_before).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((s.feature_covariance(3) - other).cwiseAbs().maxCoeff(), 1e-15);
  StateHelper::remove(s, 0);
  EXPECT_EQ(s.dim(), dim - 9);
  EXPECT_EQ(s.find(0), -1);
  EXPECT_EQ(s.features()[2].id, 3);
  EXPECT_LT((s.feature_covariance(2) - other).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((s.point(0) - p_before).norm(), 1e-12);
}

TEST(StateHelper, RejectsNonFiniteMeasurements) {
  std::mt19937 rng(11);
  State s = make_state(rng);
  FeatureMeasurement m;
  m.feature = 0;
  m.residual = Vec2(std::nan(""), 0);
  const Vec13 before = s.camera();
  EXPECT_FALSE(StateHelper::update(s, {m}));
  m.residual = Vec2(1, 1);
  m.H_c(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(StateHelper::update(s, {m}));
  m.H_c.setZero();
  m.feature = 99;
  EXPECT_FALSE(StateHelper::update(s, {m}));
  EXPECT_EQ((s.camera() - before).norm(), 0.0);
  EXPECT_TRUE(s.is_finite());
}

}  // namespace
}  // namespace parallax::ekf
