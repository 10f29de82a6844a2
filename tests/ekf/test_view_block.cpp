// A second view's pose error n as a block of the state (StateHelper::add_view): measurements
// z_i = c_i + A_i y_i + J_i n + e_i (e_i ~ N(0, σ²I)) of features y_i, fused one by one
// through the block, against independent dense Kalman formulas:
//  (a) = one stacked update with the full R = σ²I + J Σ Jᵀ (n marginalised), and with n in the
//      state, the stacked update of the augmented state;
//  (b) fusing k, then (after a robot measurement) removing one = fusing the other k − 1 (same
//      robot measurement), including n and the other features;
//  (c) the other state operations (add, remove, convert, predict) keep the view block's rows
//      right and give the camera and features what they give without it.
#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "parallax/ekf/second_view.hpp"
#include "parallax/ekf/state_helper.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::ekf {
namespace {

Eigen::MatrixXd random_matrix(int r, int c, std::mt19937& rng) {
  std::normal_distribution<double> d(0, 1);
  Eigen::MatrixXd A(r, c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) A(i, j) = d(rng);
  return A;
}

Eigen::MatrixXd random_spd(int n, std::mt19937& rng, double scale) {
  const Eigen::MatrixXd A = random_matrix(n, n, rng);
  return scale * (A * A.transpose() / n + 0.1 * Eigen::MatrixXd::Identity(n, n));
}

// Camera with its quaternion rows and columns of P zero (so that updates of the features never
// move q and its renormalisation is the identity: the filter is then exactly linear in the
// features), and four features correlated through the camera position.
State make_state(std::mt19937& rng) {
  Vec13 x = Vec13::Zero();
  const Quat q = geometry::quat_exp(Vec3(0.05, -0.1, 0.02));
  x.segment<4>(3) << q.w(), q.x(), q.y(), q.z();
  x.segment<3>(7) << 0.1, 0.0, 0.05;
  Mat13 P = random_spd(13, rng, 1e-2);
  P.middleRows<4>(3).setZero();
  P.middleCols<4>(3).setZero();
  State s(x, P);
  const geometry::Camera cam{geometry::CameraIntrinsics{}};
  StateHelper::add_inverse_depth(s, cam, 0, Vec2(300, 200), 0.5, 0.5, 1.0);
  StateHelper::add_inverse_depth(s, cam, 1, Vec2(100, 400), 0.4, 0.3, 1.0);
  StateHelper::add_xyz(s, 2, Vec3(0.5, 0.2, 3.0), 1e-2 * Mat3::Identity());
  StateHelper::add_inverse_depth(s, cam, 3, Vec2(500, 100), 0.3, 0.2, 1.0);
  return s;
}

// One linear measurement of feature `feature`: z = c + A y + J n + e.
struct LinearMeasurement {
  int feature = 0;
  Vec2 c = Vec2::Zero();
  Eigen::Matrix<double, 2, Eigen::Dynamic> A;
  Mat26 J = Mat26::Zero();
  Vec2 z = Vec2::Zero();
};

std::vector<LinearMeasurement> make_measurements(const State& s, std::mt19937& rng) {
  std::vector<LinearMeasurement> out;
  std::normal_distribution<double> d(0, 1);
  for (int i : {0, 1, 2, 3}) {
    LinearMeasurement m;
    m.feature = i;
    const int k = s.features()[i].size();
    m.A = 3.0 * random_matrix(2, k, rng);
    m.J = 2.0 * random_matrix(2, 6, rng);
    m.c = Vec2(d(rng), d(rng));
    // a measurement near its prediction, not on it: the means move
    m.z = m.c + m.A * s.feature_mean(i) + Vec2(0.3 * d(rng), 0.3 * d(rng));
    out.push_back(m);
  }
  return out;
}

StateHelper::FeatureModel linear_model(const LinearMeasurement& m) {
  return [m](const Eigen::VectorXd& y, Vec2& h, Eigen::Matrix<double, 2, Eigen::Dynamic>& H) {
    h = m.c + m.A * y;
    H = m.A;
    return true;
  };
}

constexpr double kSigma = 0.7;

void fuse(State& s, int view, const LinearMeasurement& m) {
  const StateHelper::Nuisance nu{s.views()[view].offset, m.J};
  const auto r = StateHelper::iterated_feature_update(s, m.feature, linear_model(m), m.z,
                                                      kSigma * kSigma * Mat2::Identity(), 5, 1e12, {}, &nu);
  ASSERT_TRUE(r.applied);
}

// Removes m again (the EKF update with −R on the joint linear model).
bool remove(State& s, int view, const LinearMeasurement& m) {
  const StateHelper::Nuisance nu{s.views()[view].offset, m.J};
  const Eigen::VectorXd y = s.feature_mean(m.feature);
  const Vec2 innovation = m.z - m.c - m.A * y - m.J * s.view_mean(view);
  return StateHelper::remove_feature_measurement(s, m.feature, m.A, innovation, kSigma * kSigma * Mat2::Identity(),
                                                 &nu);
}

// Dense stacked Kalman update: x, P of dimension n; rows `Hrows` (rows × n), z − H x = ν.
void kalman(Eigen::VectorXd& x, Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& z,
            const Eigen::MatrixXd& R) {
  const Eigen::MatrixXd S = H * P * H.transpose() + R;
  const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
  x = x + K * (z - H * x);
  P = P - K * S * K.transpose();
  P = (0.5 * (P + P.transpose())).eval();
}

Mat6 view_prior(std::mt19937& rng) {
  return random_spd(6, rng, 1e-2);
}

double max_abs(const Eigen::MatrixXd& A) {
  return A.cwiseAbs().maxCoeff();
}

TEST(ViewBlock, SequentialThroughTheBlockEqualsOneStackedUpdateWithTheFullR) {
  std::mt19937 rng(11);
  State s = make_state(rng);
  const auto ms = make_measurements(s, rng);
  const Mat6 Sigma = view_prior(rng);
  const int n = s.dim();
  // ground truth 1: n marginalised, R = σ²I + J Σ Jᵀ with its cross terms J_i Σ J_jᵀ
  const int rows = 2 * static_cast<int>(ms.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, n);
  Eigen::MatrixXd Jst(rows, 6);
  Eigen::VectorXd zc(rows);  // z − c
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const auto& f = s.features()[ms[i].feature];
    H.block(2 * i, f.offset, 2, f.size()) = ms[i].A;
    Jst.middleRows(2 * i, 2) = ms[i].J;
    zc.segment(2 * i, 2) = ms[i].z - ms[i].c;
  }
  const Eigen::MatrixXd R = kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows) + Jst * Sigma * Jst.transpose();
  Eigen::VectorXd x_ref = s.mean();
  Eigen::MatrixXd P_ref = s.covariance();
  kalman(x_ref, P_ref, H, zc, R);
  // ground truth 2: the augmented state [x; n], H_a = [H, J], R = σ²I
  Eigen::VectorXd xa = Eigen::VectorXd::Zero(n + 6);
  xa.head(n) = s.mean();
  Eigen::MatrixXd Pa = Eigen::MatrixXd::Zero(n + 6, n + 6);
  Pa.topLeftCorner(n, n) = s.covariance();
  Pa.bottomRightCorner(6, 6) = Sigma;
  Eigen::MatrixXd Ha(rows, n + 6);
  Ha << H, Jst;
  kalman(xa, Pa, Ha, zc, kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows));

  const int v = StateHelper::add_view(s, 42, Sigma);
  ASSERT_EQ(v, 0);
  EXPECT_EQ(StateHelper::add_view(s, 42, Sigma), -1) << "one block per key";
  EXPECT_EQ(s.feature_count(), 4) << "a view block is not a feature";
  for (const auto& m : ms) fuse(s, v, m);
  EXPECT_LT(max_abs(s.mean() - xa), 1e-9);
  EXPECT_LT(max_abs(s.covariance() - Pa), 1e-9);
  StateHelper::remove_view(s, v);
  EXPECT_EQ(s.dim(), n);
  EXPECT_EQ(s.view_count(), 0);
  EXPECT_LT(max_abs(s.mean() - x_ref), 1e-9);
  EXPECT_LT(max_abs(s.covariance() - P_ref), 1e-9);
}

// A block with a non-zero prior mean n ~ N(n0, Σ) (the view's reported pose relative to the
// pose its measurements are linearised at): the same dense formulas with n0 as the prior mean
// of the augmented state, and, n marginalised, the data z − c − J n0 with R = σ²I + J Σ Jᵀ; the
// probation's delayed test and revert keep the prior mean (= the state fused without it).
TEST(ViewBlock, ANonZeroPriorMeanEntersAsThePredictionsOffset) {
  std::mt19937 rng(17);
  State s = make_state(rng);
  const auto ms = make_measurements(s, rng);
  const Mat6 Sigma = view_prior(rng);
  Vec6 n0;
  n0 << 0.05, -0.03, 0.02, 0.01, -0.02, 0.015;
  const int n = s.dim();
  const int rows = 2 * static_cast<int>(ms.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, n);
  Eigen::MatrixXd Jst(rows, 6);
  Eigen::VectorXd zc(rows);
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const auto& f = s.features()[ms[i].feature];
    H.block(2 * i, f.offset, 2, f.size()) = ms[i].A;
    Jst.middleRows(2 * i, 2) = ms[i].J;
    zc.segment(2 * i, 2) = ms[i].z - ms[i].c;
  }
  // ground truth 1: the augmented state [x; n] with the prior mean n0
  Eigen::VectorXd xa(n + 6);
  xa << s.mean(), n0;
  Eigen::MatrixXd Pa = Eigen::MatrixXd::Zero(n + 6, n + 6);
  Pa.topLeftCorner(n, n) = s.covariance();
  Pa.bottomRightCorner(6, 6) = Sigma;
  Eigen::MatrixXd Ha(rows, n + 6);
  Ha << H, Jst;
  kalman(xa, Pa, Ha, zc, kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows));
  // ground truth 2: n marginalised, the data shifted by its prior mean's share J n0
  Eigen::VectorXd x_ref = s.mean();
  Eigen::MatrixXd P_ref = s.covariance();
  kalman(x_ref, P_ref, H, zc - Jst * n0,
         kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows) + Jst * Sigma * Jst.transpose());
  // and it matters: without n0 the features end elsewhere
  Eigen::VectorXd x_zero = s.mean();
  Eigen::MatrixXd P_zero = s.covariance();
  kalman(x_zero, P_zero, H, zc,
         kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows) + Jst * Sigma * Jst.transpose());
  ASSERT_GT(max_abs(x_zero - x_ref), 1e-3);

  const State s0 = s;
  EXPECT_EQ(StateHelper::add_view(s, 5, Vec6::Constant(std::nan("")), Sigma), -1) << "a finite mean only";
  const int v = StateHelper::add_view(s, 5, n0, Sigma);
  ASSERT_EQ(v, 0);
  EXPECT_LT(max_abs(s.view_mean(v) - n0), 1e-15);
  for (const auto& m : ms) fuse(s, v, m);
  EXPECT_LT(max_abs(s.mean() - xa), 1e-9);
  EXPECT_LT(max_abs(s.covariance() - Pa), 1e-9);

  // the delayed test and revert of one of them, against the state fused without it
  const int removed = 2;  // the XYZ feature
  State others = s0;
  StateHelper::add_view(others, 5, n0, Sigma);
  for (int i = 0; i < static_cast<int>(ms.size()); ++i)
    if (i != removed) fuse(others, 0, ms[static_cast<std::size_t>(i)]);
  const LinearMeasurement& lm = ms[removed];
  SecondViewMeasurement m;
  m.z = lm.z;
  m.R_pixel = kSigma * kSigma * Mat2::Identity();
  m.J_pose = lm.J;
  m.R = m.R_pixel + lm.J * Sigma * lm.J.transpose();
  SecondViewLinearization lin;
  lin.param = s.features()[lm.feature].param;
  lin.y_lin = s0.feature_mean(lm.feature);
  lin.H_y = lm.A;
  lin.h_lin = lm.c + lm.A * lin.y_lin;
  lin.J_p = lm.A;
  lin.p_lin = lin.y_lin;
  const StateHelper::Nuisance view{s.views()[v].offset, lm.J};
  const auto& f = others.features()[lm.feature];
  const int k = f.size();
  const int no = others.views()[0].offset;
  Eigen::MatrixXd Pj(k + 6, k + 6);
  Pj.topLeftCorner(k, k) = others.covariance().block(f.offset, f.offset, k, k);
  Pj.topRightCorner(k, 6) = others.covariance().block(f.offset, no, k, 6);
  Pj.bottomLeftCorner(6, k) = others.covariance().block(no, f.offset, 6, k);
  Pj.bottomRightCorner(6, 6) = others.covariance().block(no, no, 6, 6);
  Eigen::MatrixXd Hj(2, k + 6);
  Hj << lm.A, lm.J;
  const Vec2 nu = lm.z - lm.c - lm.A * others.feature_mean(lm.feature) - lm.J * others.mean().segment<6>(no);
  const double chi2_ref = nu.dot((Hj * Pj * Hj.transpose() + m.R_pixel).ldlt().solve(nu));
  EXPECT_NEAR(second_view_delayed_chi2(s, lm.feature, m, lin, nullptr, &view), chi2_ref, 1e-9 * (1.0 + chi2_ref));
  ASSERT_TRUE(remove_second_view(s, lm.feature, m, lin, &view));
  EXPECT_LT(max_abs(s.mean() - others.mean()), 1e-9);
  EXPECT_LT(max_abs(s.covariance() - others.covariance()), 1e-9);
}

// z0 = H_c [r; q] + H_f y + e of a feature by the robot, linear: its residual at the estimate.
void robot_measurement(State& s, int feature, const Mat27& Hc, const Eigen::Matrix<double, 2, 6>& Hf, const Vec2& z0) {
  FeatureMeasurement fm;
  fm.feature = feature;
  fm.H_c = Hc;
  fm.H_f = Hf;
  const int k = s.features()[feature].size();
  fm.residual = z0 - Hc * s.mean().head<7>() - Hf.leftCols(k) * s.feature_mean(feature);
  fm.R = 0.5 * Mat2::Identity();
  ASSERT_TRUE(StateHelper::update(s, {fm}));
}

TEST(ViewBlock, RemovingOneOfKEqualsFusingTheOthers) {
  for (int removed = 0; removed < 4; ++removed) {
    std::mt19937 rng(23 + removed);
    const State s0 = make_state(rng);
    const auto ms = make_measurements(s0, rng);
    const Mat6 Sigma = view_prior(rng);
    Mat27 Hc = random_matrix(2, 7, rng);
    Hc.middleCols<4>(3).setZero();  // q is not in play (see make_state)
    const Eigen::Matrix<double, 2, 6> Hf = random_matrix(2, 6, rng);
    const int robot_feature = removed == 0 ? 1 : 0;  // another (inverse-depth) feature
    const Vec2 z0 = Hc * s0.mean().head<7>() + Hf * s0.feature_mean(robot_feature) + Vec2(0.2, -0.1);

    State all = s0;
    const int v = StateHelper::add_view(all, 7, Sigma);
    for (const auto& m : ms) fuse(all, v, m);
    robot_measurement(all, ms[removed].feature, Hc, Hf, z0);  // the robot's own look at it
    robot_measurement(all, robot_feature, Hc, Hf, z0);
    ASSERT_TRUE(remove(all, v, ms[removed])) << removed;

    State others = s0;
    const int w = StateHelper::add_view(others, 7, Sigma);
    for (std::size_t i = 0; i < ms.size(); ++i)
      if (static_cast<int>(i) != removed) fuse(others, w, ms[i]);
    robot_measurement(others, ms[removed].feature, Hc, Hf, z0);
    robot_measurement(others, robot_feature, Hc, Hf, z0);

    EXPECT_LT(max_abs(all.mean() - others.mean()), 1e-9) << removed;
    EXPECT_LT(max_abs(all.covariance() - others.covariance()), 1e-9) << removed;
    EXPECT_LT(max_abs(all.view_covariance(v) - others.view_covariance(w)), 1e-9) << removed;
  }
}

// The probation's delayed test and revert (second_view.hpp) on the joint [y; n]: the test is
// the χ² of z against the state as if the measurement had never been fused (its prediction
// c + A y + J n, covariance [A J] P [A J]ᵀ + σ²I), and the revert gives that state.
TEST(ViewBlock, DelayedTestAndRevertOfAProbationAreThoseWithoutTheMeasurement) {
  std::mt19937 rng(41);
  const State s0 = make_state(rng);
  auto ms = make_measurements(s0, rng);
  const Mat6 Sigma = view_prior(rng);
  const int removed = 1;
  // a wrong match: off by a few pixels
  ms[removed].z += Vec2(4.0, -3.0);
  State all = s0;
  const int v = StateHelper::add_view(all, 9, Sigma);
  for (const auto& m : ms) fuse(all, v, m);
  State others = s0;
  StateHelper::add_view(others, 9, Sigma);
  for (int i = 0; i < static_cast<int>(ms.size()); ++i)
    if (i != removed) fuse(others, 0, ms[static_cast<std::size_t>(i)]);

  const LinearMeasurement& lm = ms[removed];
  SecondViewMeasurement m;
  m.z = lm.z;
  m.R_pixel = kSigma * kSigma * Mat2::Identity();
  m.J_pose = lm.J;
  m.R = m.R_pixel + lm.J * Sigma * lm.J.transpose();
  SecondViewLinearization lin;
  lin.param = all.features()[lm.feature].param;
  lin.y_lin = s0.feature_mean(lm.feature);
  lin.H_y = lm.A;
  lin.h_lin = lm.c + lm.A * lin.y_lin;
  const StateHelper::Nuisance view{all.views()[v].offset, lm.J};

  // ground truth: the prediction of z by the state without it
  const auto& f = others.features()[lm.feature];
  const int k = f.size();
  const int no = others.views()[0].offset;
  Eigen::MatrixXd Pa(k + 6, k + 6);
  Pa.topLeftCorner(k, k) = others.covariance().block(f.offset, f.offset, k, k);
  Pa.topRightCorner(k, 6) = others.covariance().block(f.offset, no, k, 6);
  Pa.bottomLeftCorner(6, k) = others.covariance().block(no, f.offset, 6, k);
  Pa.bottomRightCorner(6, 6) = others.covariance().block(no, no, 6, 6);
  Eigen::MatrixXd Ha(2, k + 6);
  Ha << lm.A, lm.J;
  const Vec2 nu = lm.z - lm.c - lm.A * others.feature_mean(lm.feature) - lm.J * others.mean().segment<6>(no);
  const Mat2 S = Ha * Pa * Ha.transpose() + m.R_pixel;
  const double chi2_ref = nu.dot(S.ldlt().solve(nu));
  ASSERT_GT(chi2_ref, 1.0) << "the wrong match is seen";
  const double chi2 = second_view_delayed_chi2(all, lm.feature, m, lin, nullptr, &view);
  EXPECT_NEAR(chi2, chi2_ref, 1e-9 * chi2_ref);
  // without the view block (the marginal test, R) the χ² is another one
  EXPECT_GT(std::abs(second_view_delayed_chi2(all, lm.feature, m, lin) - chi2_ref), 1e-3 * chi2_ref);

  ASSERT_TRUE(remove_second_view(all, lm.feature, m, lin, &view));
  EXPECT_LT(max_abs(all.mean() - others.mean()), 1e-9);
  EXPECT_LT(max_abs(all.covariance() - others.covariance()), 1e-9);
}

TEST(ViewBlock, WithoutTheBlockTheRemovalCannotTakeOutWhatItToldTheOthers) {
  // The failure the block is for: the marginal removal (R = σ²I + J Σ Jᵀ, after n was
  // marginalised) leaves the other features of the view off.
  std::mt19937 rng(5);
  const State s0 = make_state(rng);
  const auto ms = make_measurements(s0, rng);
  const Mat6 Sigma = view_prior(rng);
  State all = s0;
  const int v = StateHelper::add_view(all, 7, Sigma);
  for (const auto& m : ms) fuse(all, v, m);
  State marginal = all;
  StateHelper::remove_view(marginal, v);
  const auto& m = ms[1];
  const Mat2 R = kSigma * kSigma * Mat2::Identity() + m.J * Sigma * m.J.transpose();
  ASSERT_TRUE(StateHelper::remove_feature_measurement(marginal, m.feature, m.A,
                                                      m.z - m.c - m.A * marginal.feature_mean(m.feature), R));
  ASSERT_TRUE(remove(all, v, m));
  StateHelper::remove_view(all, v);
  EXPECT_GT(max_abs(all.feature_covariance(0) - marginal.feature_covariance(0)), 1e-6);
}

// Everything but the view block's rows: the state as it would be without it.
State without_views(State s) {
  while (s.view_count() > 0) StateHelper::remove_view(s, s.view_count() - 1);
  return s;
}

void expect_same_camera_and_features(const State& a, const State& b, const char* what) {
  ASSERT_EQ(a.feature_count(), b.feature_count()) << what;
  EXPECT_LT(max_abs(a.covariance().topLeftCorner<13, 13>() - b.covariance().topLeftCorner<13, 13>()), 1e-12) << what;
  EXPECT_LT(max_abs(a.mean().head<13>() - b.mean().head<13>()), 1e-12) << what;
  for (int i = 0; i < a.feature_count(); ++i) {
    ASSERT_EQ(a.features()[i].id, b.features()[i].id) << what;
    EXPECT_LT(max_abs(a.feature_covariance(i) - b.feature_covariance(i)), 1e-12) << what << " feature " << i;
    EXPECT_LT(max_abs(a.feature_mean(i) - b.feature_mean(i)), 1e-12) << what << " feature " << i;
    const auto& fa = a.features()[i];
    EXPECT_LT(max_abs(a.covariance().block(0, fa.offset, 13, fa.size()) -
                      b.covariance().block(0, b.features()[i].offset, 13, fa.size())),
              1e-12)
        << what << " camera × feature " << i;
  }
}

TEST(ViewBlock, OtherOperationsKeepItsRowsAndLeaveTheRestAsWithoutIt) {
  std::mt19937 rng(31);
  State s = make_state(rng);
  const auto ms = make_measurements(s, rng);
  const int v = StateHelper::add_view(s, 3, view_prior(rng));
  for (const auto& m : ms) fuse(s, v, m);
  // the block before the others' operations: its covariance, its cross-covariance with feature 3
  const auto cross = [](const State& st, int feature) {
    const auto& f = st.features()[feature];
    return Eigen::MatrixXd(st.covariance().block(st.views()[0].offset, f.offset, 6, f.size()));
  };
  const auto cross_cam = [](const State& st) {
    return Eigen::MatrixXd(st.covariance().block(st.views()[0].offset, 0, 6, 13));
  };
  const Mat6 Pnn = s.view_covariance(0);
  const Vec6 n_hat = s.view_mean(0);
  ASSERT_GT(max_abs(cross(s, 3)), 1e-6) << "the fusion correlated the view with the features";
  ASSERT_GT(max_abs(cross_cam(s)), 1e-6) << "… and, through them, with the camera";
  const geometry::Camera cam{geometry::CameraIntrinsics{}};

  // a feature added after the view block
  State ref = without_views(s);
  const Eigen::MatrixXd Pc_n = cross_cam(s);
  ASSERT_EQ(StateHelper::add_inverse_depth(s, cam, 10, Vec2(200, 300), 0.4, 0.3, 1.0), 4);
  StateHelper::add_inverse_depth(ref, cam, 10, Vec2(200, 300), 0.4, 0.3, 1.0);
  ASSERT_EQ(StateHelper::add_xyz(s, 11, Vec3(1, 2, 3), 0.1 * Mat3::Identity()), 5);
  StateHelper::add_xyz(ref, 11, Vec3(1, 2, 3), 0.1 * Mat3::Identity());
  EXPECT_EQ(s.feature_count(), 6);
  EXPECT_EQ(s.view_count(), 1);
  expect_same_camera_and_features(without_views(s), ref, "add");
  EXPECT_EQ(max_abs(s.view_covariance(0) - Pnn), 0.0);
  // the new inverse-depth feature: P_ny = P_n,[r q] G_xᵀ (as its cross-covariance with anything)
  {
    Vec6 y;
    Mat6x7 Gx;
    Eigen::Matrix<double, 6, 2> Guv;
    ASSERT_TRUE(init_inverse_depth(cam, s.r(), s.q(), Vec2(200, 300), 0.4, y, &Gx, &Guv));
    EXPECT_LT(max_abs(cross(s, 4) - Pc_n.leftCols<7>() * Gx.transpose()), 1e-12);
    EXPECT_EQ(max_abs(cross(s, 5)), 0.0);
  }

  // remove a feature before the view block: the block's offset moves, its rows stay
  const Eigen::MatrixXd c3 = cross(s, 3);
  const int off = s.views()[0].offset;
  StateHelper::remove(s, 0);
  StateHelper::remove(ref, 0);
  EXPECT_EQ(s.views()[0].offset, off - 6);
  expect_same_camera_and_features(without_views(s), ref, "remove");
  EXPECT_EQ(max_abs(s.view_covariance(0) - Pnn), 0.0);
  EXPECT_EQ(max_abs(s.view_mean(0) - n_hat), 0.0);
  EXPECT_EQ(max_abs(cross(s, 2) - c3), 0.0) << "feature 3 is now feature 2";

  // convert an inverse-depth feature (now index 0, id 1): P_np ← P_ny Jᵀ
  {
    Mat36 J;
    inverse_depth_to_xyz(s.inverse_depth(0), &J);
    const Eigen::MatrixXd expect = cross(s, 0) * J.transpose();
    const Eigen::MatrixXd c2 = cross(s, 2);
    StateHelper::convert_to_xyz(s, 0);
    StateHelper::convert_to_xyz(ref, 0);
    EXPECT_EQ(s.views()[0].offset, off - 9);
    expect_same_camera_and_features(without_views(s), ref, "convert");
    EXPECT_LT(max_abs(cross(s, 0) - expect), 1e-12);
    EXPECT_EQ(max_abs(cross(s, 2) - c2), 0.0);
    EXPECT_EQ(max_abs(s.view_covariance(0) - Pnn), 0.0);
  }

  // predict: static block (no process noise), P_nc ← P_nc Fᵀ (then the q normalisation)
  {
    Mat13 F;
    Mat13x6 G;
    const Vec13 xn = predict_camera(s.camera(), 1.0 / 30, &F, &G);
    Mat13 Jn = Mat13::Identity();
    Jn.block<4, 4>(3, 3) = normalization_jacobian(Quat(xn(3), xn(4), xn(5), xn(6)));
    const Eigen::MatrixXd expect = cross_cam(s) * F.transpose() * Jn.transpose();
    const Eigen::MatrixXd c1 = cross(s, 1);
    StateHelper::predict(s, 1.0 / 30, 6.3, 6.3);
    StateHelper::predict(ref, 1.0 / 30, 6.3, 6.3);
    expect_same_camera_and_features(without_views(s), ref, "predict");
    EXPECT_LT(max_abs(cross_cam(s) - expect), 1e-12);
    EXPECT_EQ(max_abs(cross(s, 1) - c1), 0.0);
    EXPECT_EQ(max_abs(s.view_covariance(0) - Pnn), 0.0);
    EXPECT_EQ(max_abs(s.view_mean(0) - n_hat), 0.0);
  }

  // a joint camera + feature update moves the block through its correlations, as without it
  {
    FeatureMeasurement fm;
    fm.feature = 1;
    fm.H_c = random_matrix(2, 7, rng);
    fm.H_f = random_matrix(2, 6, rng);
    fm.residual = Vec2(0.1, -0.2);
    fm.R = Mat2::Identity();
    ASSERT_TRUE(StateHelper::update(s, {fm}));
    ASSERT_TRUE(StateHelper::update(ref, {fm}));
    expect_same_camera_and_features(without_views(s), ref, "update");
  }

  // a second block, then the first removed: the second's offset moves
  const int w = StateHelper::add_view(s, 4, 0.5 * Mat6::Identity());
  ASSERT_EQ(w, 1);
  const int off_w = s.views()[1].offset;
  EXPECT_EQ(off_w, s.dim() - 6);
  StateHelper::remove_view(s, 0);
  EXPECT_EQ(s.view_count(), 1);
  EXPECT_EQ(s.views()[0].key, 4u);
  EXPECT_EQ(s.find_view(3), -1);
  EXPECT_EQ(s.views()[0].offset, off_w - 6);
  EXPECT_EQ(max_abs(s.view_covariance(0) - 0.5 * Mat6::Identity()), 0.0);
  expect_same_camera_and_features(without_views(s), ref, "second block");
}

}  // namespace
}  // namespace parallax::ekf
