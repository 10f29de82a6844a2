// The second-view measurement of a fresh, far inverse-depth feature: the iterated update takes a
// long step (ρ from 0.5 to ~0.07), and its probation's test and revert must use the linear
// measurement that was fused, so that right after fusion the test has no teeth and passes,
// and a revert puts back the prior exactly.
#include <gtest/gtest.h>

#include "parallax/ekf/second_view.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::ekf {
namespace {

State robot_at_origin() {
  Vec13 x = Vec13::Zero();
  x(3) = 1.0;  // q = identity
  Mat13 P = 1e-6 * Mat13::Identity();
  P(3, 3) = 0.0;  // q's covariance tangent to the unit sphere, as the filter keeps it
  return State(x, P);
}

struct FarFeature {
  State s = robot_at_origin();
  SecondViewMeasurement m;
  int feature = -1;
  Vec3 truth = Vec3::Zero();
};

// Robot camera at the origin looking along +z (q = identity) with a small pose uncertainty; a
// feature born at ρ = rho0 ± sigma_rho whose true point is 15 m away; a second camera 1.5 m to the side
// and 3 m behind, looking the same way, that sees the true point exactly.
FarFeature far_feature(double rho0, double sigma_rho) {
  FarFeature f;
  const geometry::Camera cam{geometry::CameraIntrinsics{}};
  const Vec2 uv(350, 210);
  f.feature = StateHelper::add_inverse_depth(f.s, cam, 7, uv, rho0, sigma_rho, 1.0);
  Vec3 ray;
  EXPECT_TRUE(cam.unproject(uv, ray));
  f.truth = 15.0 * ray.normalized();
  SecondView view;
  view.intrinsics = geometry::CameraIntrinsics{};
  view.pose.T_w_c = geometry::SE3(Quat::Identity(), Vec3(1.5, 0.0, -3.0));
  view.pose.cov = Mat6::Zero();
  view.pose.cov.diagonal() << 1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5;
  Vec2 z;
  EXPECT_TRUE(geometry::Camera(view.intrinsics).project(view.pose.T_w_c.inverse() * f.truth, z));
  EXPECT_TRUE(make_second_view_measurement(f.s, f.feature, view, z, f.truth, 1.0, f.m));
  return f;
}

// Fused with `iterations` Gauss-Newton steps at most; returns the kept linearisation.
SecondViewLinearization fuse(FarFeature& f, int iterations, StateHelper::IteratedResult& r) {
  r = StateHelper::iterated_feature_update(f.s, f.feature, second_view_model(f.s, f.feature, f.m), f.m.z, f.m.R,
                                           iterations, 1e9);
  SecondViewLinearization lin;
  EXPECT_TRUE(r.applied);
  EXPECT_TRUE(linearize_second_view(f.s, f.feature, f.m, r.y_lin, lin));
  return lin;
}

// A caller that must be able to take the update back checks it can before the state changes:
// refused there, the state is exactly as before; accepted, the update is the one without the
// check, and the check saw the linearisation point the update then reports.
TEST(SecondView, UpdateRefusedBeforeCommitLeavesTheStateUntouched) {
  FarFeature f = far_feature(0.5, 0.3);
  const State before = f.s;
  const auto refused =
      StateHelper::iterated_feature_update(f.s, f.feature, second_view_model(f.s, f.feature, f.m), f.m.z, f.m.R, 20,
                                           1e9, [](const Eigen::VectorXd&) { return false; });
  EXPECT_FALSE(refused.applied);
  EXPECT_TRUE(refused.refused_before_commit);
  EXPECT_EQ(f.s.feature_mean(f.feature), before.feature_mean(f.feature));
  EXPECT_EQ(f.s.feature_covariance(f.feature), before.feature_covariance(f.feature));
  EXPECT_EQ(f.s.camera_covariance(), before.camera_covariance());

  FarFeature g = far_feature(0.5, 0.3);
  Eigen::VectorXd seen;
  const auto checked = StateHelper::iterated_feature_update(g.s, g.feature, second_view_model(g.s, g.feature, g.m),
                                                            g.m.z, g.m.R, 20, 1e9, [&](const Eigen::VectorXd& y) {
                                                              seen = y;
                                                              return true;
                                                            });
  FarFeature h = far_feature(0.5, 0.3);
  const auto plain = StateHelper::iterated_feature_update(h.s, h.feature, second_view_model(h.s, h.feature, h.m), h.m.z,
                                                          h.m.R, 20, 1e9);
  ASSERT_TRUE(checked.applied && plain.applied);
  EXPECT_EQ(seen, checked.y_lin);
  EXPECT_EQ(g.s.feature_mean(g.feature), h.s.feature_mean(h.feature));
  EXPECT_EQ(g.s.feature_covariance(g.feature), h.s.feature_covariance(h.feature));
  EXPECT_NE(g.s.feature_mean(g.feature), before.feature_mean(f.feature));  // it did move
}

// A fresh feature (ρ = 0.5 ± 0.3, truth 0.067): the update takes a long step, converged or not
// (3, 5 or 20 iterations). Right after it, the delayed test is the fusion's own χ² against the
// prior and has no teeth; the measurement holds nearly all that is known of ρ, so the removal
// is refused as ill-conditioned (the robot then puts the feature back as it was).
TEST(SecondView, RightAfterALongIteratedStepTheTestIsTheFusionsAndHasNoTeeth) {
  for (int iterations : {3, 5, 20}) {
    SCOPED_TRACE(iterations);
    FarFeature f = far_feature(0.5, 0.3);
    StateHelper::IteratedResult r;
    const SecondViewLinearization lin = fuse(f, iterations, r);
    EXPECT_LT(f.s.feature_mean(f.feature)(5), 0.2) << "the update did not take the long step this test is about";
    double teeth = 0;
    const double chi2 = second_view_delayed_chi2(f.s, f.feature, f.m, lin, &teeth);
    EXPECT_NEAR(chi2, r.chi2, 1e-6 * (1 + r.chi2));
    EXPECT_GT(teeth, 10.0);
    State copy = f.s;
    EXPECT_FALSE(remove_second_view(copy, f.feature, f.m, lin));
  }
}

// A feature already known to ±4 % in ρ (0.075 ± 0.003, truth 0.067): the removal is
// well-conditioned and puts back the prior — mean, covariance and the camera's — exactly.
TEST(SecondView, RevertRightAfterFusionRestoresThePriorExactly) {
  for (int iterations : {1, 2, 20}) {
    SCOPED_TRACE(iterations);
    FarFeature f = far_feature(0.075, 0.003);
    const Eigen::VectorXd y0 = f.s.feature_mean(f.feature);
    const Eigen::MatrixXd P0 = f.s.feature_covariance(f.feature);
    const Mat13 Pc0 = f.s.camera_covariance();
    StateHelper::IteratedResult r;
    const SecondViewLinearization lin = fuse(f, iterations, r);
    EXPECT_GT((f.s.feature_mean(f.feature) - y0).norm(), 1e-3) << "the update changed nothing";
    EXPECT_NEAR(second_view_delayed_chi2(f.s, f.feature, f.m, lin), r.chi2, 1e-6 * (1 + r.chi2));
    ASSERT_TRUE(remove_second_view(f.s, f.feature, f.m, lin));
    const Eigen::VectorXd y1 = f.s.feature_mean(f.feature);
    EXPECT_LT((y1 - y0).norm(), 1e-7) << "after the revert ρ = " << y1(5) << ", before the update " << y0(5);
    EXPECT_LT((f.s.feature_covariance(f.feature) - P0).norm(), 1e-7 * P0.norm());
    EXPECT_LT((f.s.camera_covariance() - Pc0).norm(), 1e-6 * Pc0.norm());
  }
}

}  // namespace
}  // namespace parallax::ekf
