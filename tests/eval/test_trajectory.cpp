// TUM I/O, association, Umeyama alignment, ATE, RPE and statistics, on real files written
// from a known ground truth, a known similarity transform and known noise.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "parallax/base/errors.hpp"
#include "parallax/eval/stats.hpp"
#include "parallax/eval/trajectory_metrics.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::eval {
namespace {

namespace fs = std::filesystem;
using geometry::SE3;

fs::path out_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "eval" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// A robot-like camera path: a wavy loop with height and heading changes, 10 Hz.
Trajectory make_ground_truth(int n, double t0 = 100.0) {
  Trajectory gt;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * std::numbers::pi * k / n;
    const Vec3 p(4.0 * std::cos(a), -1.2 + 0.3 * std::sin(3.0 * a), 3.0 * std::sin(a));
    const Vec3 phi(0.05 * std::sin(2 * a), a + std::numbers::pi / 2, 0.03 * std::cos(a));
    gt.push_back(from_seconds(t0 + 0.1 * k), SE3(geometry::quat_exp(phi), p));
  }
  return gt;
}

AteOptions ate_options(Alignment a) {
  AteOptions o;
  o.alignment = a;
  return o;
}

RpeOptions rpe_options(double delta, DeltaUnit unit, Alignment a) {
  RpeOptions o;
  o.delta = delta;
  o.unit = unit;
  o.alignment = a;
  return o;
}

Sim3 make_sim3() {
  Sim3 S;
  S.R = geometry::so3_exp(Vec3(0.3, -0.7, 0.2));
  S.t = Vec3(1.5, -0.4, 2.0);
  S.s = 2.5;
  return S;
}

/// est = S⁻¹(gt), so that S(est) = gt exactly.
Trajectory apply_inverse(const Trajectory& gt, const Sim3& S) {
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    const Vec3 p = S.R.transpose() * (gt.poses[k].translation() - S.t) / S.s;
    est.push_back(gt.stamps[k], SE3(Mat3(S.R.transpose() * gt.poses[k].rotation()), p));
  }
  return est;
}

TEST(Stats, MatchNumpyDefinitions) {
  const std::vector<double> v = {10, 3, 1, 7, 2, 9, 4, 8, 6, 5, std::nan("")};
  const Stats s = summarize(v);
  EXPECT_EQ(s.count, 10u);
  EXPECT_EQ(s.skipped, 1u);
  EXPECT_DOUBLE_EQ(s.mean, 5.5);
  EXPECT_DOUBLE_EQ(s.median, 5.5);
  EXPECT_NEAR(s.p90, 9.1, 1e-12);  // np.percentile(range(1, 11), 90)
  EXPECT_NEAR(s.p99, 9.91, 1e-12);
  EXPECT_NEAR(s.rmse, std::sqrt(38.5), 1e-12);
  EXPECT_NEAR(s.std, std::sqrt(8.25), 1e-12);  // population std
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 10.0);
  EXPECT_TRUE(summarize(std::vector<double>{}).empty());
}

TEST(Stats, TopicRates) {
  const auto r = topic_rates({{"keyframes", 5000}, {"updates", 1000}}, 10.0);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].topic, "keyframes");
  EXPECT_DOUBLE_EQ(r[0].bytes_per_s, 500.0);
  EXPECT_DOUBLE_EQ(r[1].bytes_per_s, 100.0);
  EXPECT_DOUBLE_EQ(topic_rates({{"x", 5}}, 0.0)[0].bytes_per_s, 0.0);
}

TEST(Tum, ParsesSecondsExactly) {
  EXPECT_EQ(*parse_seconds("1305031102.175304"), 1305031102175304000LL);
  EXPECT_EQ(*parse_seconds("0.000000001"), 1);
  EXPECT_EQ(*parse_seconds("12"), 12'000'000'000LL);
  EXPECT_EQ(*parse_seconds("-0.5"), -500'000'000LL);
  EXPECT_EQ(*parse_seconds("1.0000000015"), 1'000'000'002LL);  // rounded at the 10th decimal
  EXPECT_EQ(*parse_seconds("1.5e2"), 150'000'000'000LL);
  EXPECT_FALSE(parse_seconds("1.2.3"));
  EXPECT_FALSE(parse_seconds("abc"));
  EXPECT_FALSE(parse_seconds(""));
}

TEST(Tum, RoundTripThroughFile) {
  const fs::path d = out_dir("tum_roundtrip");
  const Trajectory gt = make_ground_truth(50);
  write_tum(d / "gt.txt", gt);
  const TumFile f = read_tum(d / "gt.txt");
  EXPECT_TRUE(f.rejected.empty());
  ASSERT_EQ(f.trajectory.size(), gt.size());
  for (std::size_t k = 0; k < gt.size(); ++k) {
    EXPECT_EQ(f.trajectory.stamps[k], gt.stamps[k]);
    EXPECT_LT((f.trajectory.poses[k].translation() - gt.poses[k].translation()).norm(), 1e-8);
    EXPECT_LT(f.trajectory.poses[k].quaternion().angularDistance(gt.poses[k].quaternion()), 1e-8);
  }
}

TEST(Tum, RejectsMalformedLinesWithLineNumbers) {
  const fs::path d = out_dir("tum_bad");
  {
    std::ofstream o(d / "t.txt");
    o << "# timestamp tx ty tz qx qy qz qw\n"
      << "1.0 0 0 0 0 0 0 1\n"
      << "2.0 1 0 0 0 0 0 1\n"
      << "1.5 1 0 0 0 0 0 1\n"     // line 4: goes back in time
      << "3.0 1 0 zero 0 0 0 1\n"  // line 5: not a number
      << "4.0 1 0 0 0 0 0 0\n"     // line 6: zero quaternion
      << "\n"
      << "5.0,2,0,0,0,0,0,1\n"  // line 8: commas are accepted
      << "6.0 3 0 0 0 0";       // line 9: truncated
  }
  const TumFile f = read_tum(d / "t.txt");
  ASSERT_EQ(f.trajectory.size(), 3u);
  EXPECT_EQ(f.trajectory.stamps[2], from_seconds(5.0));
  ASSERT_EQ(f.rejected.size(), 4u);
  EXPECT_EQ(f.rejected[0].line, 4u);
  EXPECT_EQ(f.rejected[1].line, 5u);
  EXPECT_NE(f.rejected[1].reason.find("tz"), std::string::npos);
  EXPECT_EQ(f.rejected[2].line, 6u);
  EXPECT_EQ(f.rejected[3].line, 9u);
  EXPECT_NE(f.rejected[3].reason.find("truncated"), std::string::npos);
  try {
    read_tum_strict(d / "t.txt");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("t.txt:4:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_tum(d / "missing.txt"), ConfigError);
}

TEST(Association, OffsetsAndMissingStamps) {
  const Trajectory gt = make_ground_truth(100);
  // Estimate 4 ms late, every third pose missing.
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    if (k % 3 == 1) continue;
    est.push_back(gt.stamps[k] + 4'000'000, gt.poses[k]);
  }
  Association a = associate(gt, est);
  ASSERT_EQ(a.size(), est.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(est.stamps[a.est[k]] - gt.stamps[a.ref[k]], 4'000'000);
  }
  // Tighter than the lag: nothing associates.
  EXPECT_EQ(associate(gt, est, {.max_diff_s = 0.003}).size(), 0u);

  // A clock offset of 0.5 s, compensated with offset_s = −0.5.
  Trajectory late;
  for (std::size_t k = 0; k < gt.size(); ++k) late.push_back(gt.stamps[k] + 500'000'000, gt.poses[k]);
  const Association none = associate(gt, late);
  const Association fixed = associate(gt, late, {.max_diff_s = 0.01, .offset_s = -0.5});
  EXPECT_EQ(fixed.size(), gt.size());
  EXPECT_EQ(fixed.ref.front(), 0u);
  EXPECT_EQ(fixed.est.front(), 0u);
  // Without the offset, the 0.5 s shift lands exactly on gt stamp k+5 (10 Hz): pairs are
  // formed, but with the wrong partners — which is why evo exposes --t_offset.
  ASSERT_EQ(none.size(), gt.size() - 5);
  EXPECT_EQ(none.ref.front(), 5u);
  EXPECT_EQ(none.est.front(), 0u);

  // Denser estimate (two candidates within 10 ms of one gt stamp): pairs stay one-to-one
  // and take the closer candidate.
  Trajectory dense;
  for (std::size_t k = 0; k < 10; ++k) {
    dense.push_back(gt.stamps[k] - 6'000'000, gt.poses[k]);
    dense.push_back(gt.stamps[k] + 2'000'000, gt.poses[k]);
  }
  Trajectory gt10;
  for (std::size_t k = 0; k < 10; ++k) gt10.push_back(gt.stamps[k], gt.poses[k]);
  const Association ad = associate(gt10, dense);
  ASSERT_EQ(ad.size(), 10u);
  for (std::size_t k = 0; k < ad.size(); ++k) {
    EXPECT_EQ(ad.ref[k], k);
    EXPECT_EQ(ad.est[k], 2 * k + 1);
  }
}

TEST(Umeyama, RecoversKnownSim3AndSE3ExactlyOnNoiselessFiles) {
  const fs::path d = out_dir("umeyama");
  const Trajectory gt = make_ground_truth(200);
  const Sim3 S = make_sim3();
  write_tum(d / "groundtruth.txt", gt);
  write_tum(d / "trajectory.txt", apply_inverse(gt, S));
  const Trajectory g = read_tum_strict(d / "groundtruth.txt");
  const Trajectory e = read_tum_strict(d / "trajectory.txt");

  const AteResult sim3 = compute_ate(g, e, ate_options(Alignment::kSim3));
  ASSERT_TRUE(sim3.valid) << sim3.reason;
  EXPECT_EQ(sim3.pairs, gt.size());
  EXPECT_NEAR(sim3.transform.s, S.s, 1e-7);
  EXPECT_LT((sim3.transform.R - S.R).norm(), 1e-7);
  EXPECT_LT((sim3.transform.t - S.t).norm(), 1e-7);
  EXPECT_NEAR(sim3.scale_error, 1.5, 1e-7);
  EXPECT_LT(sim3.translation_m.max, 1e-7);
  EXPECT_LT(sim3.rotation_deg.max, 1e-5);

  // SE(3): scale 1.
  Sim3 T = S;
  T.s = 1.0;
  write_tum(d / "trajectory_se3.txt", apply_inverse(gt, T));
  const AteResult se3 = compute_ate(g, read_tum_strict(d / "trajectory_se3.txt"), ate_options(Alignment::kSE3));
  ASSERT_TRUE(se3.valid);
  EXPECT_LT((se3.transform.R - T.R).norm(), 1e-7);
  EXPECT_LT((se3.transform.t - T.t).norm(), 1e-7);
  EXPECT_EQ(se3.transform.s, 1.0);
  EXPECT_LT(se3.translation_m.max, 1e-7);
  // The Sim(3)-transformed estimate cannot be explained by SE(3): large residual.
  EXPECT_GT(compute_ate(g, e, ate_options(Alignment::kSE3)).translation_m.rmse, 1.0);
}

TEST(Umeyama, DegenerateInputIsReportedNotCrashed) {
  std::vector<Vec3> line = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(3, 0, 0)};
  Sim3 S;
  EXPECT_FALSE(umeyama(line, line, true, &S));
  EXPECT_FALSE(umeyama({Vec3::Zero(), Vec3::Ones()}, {Vec3::Zero(), Vec3::Ones()}, false, &S));
  Trajectory gt;
  for (int k = 0; k < 5; ++k) gt.push_back(from_seconds(k), SE3(Quat::Identity(), Vec3(k, 0, 0)));
  const AteResult r = compute_ate(gt, gt, ate_options(Alignment::kSim3));
  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.reason.find("degenerate"), std::string::npos);
  // Straight-line data is fine with no alignment or origin alignment.
  EXPECT_TRUE(compute_ate(gt, gt, ate_options(Alignment::kNone)).valid);
  EXPECT_TRUE(compute_ate(gt, gt, ate_options(Alignment::kOrigin)).valid);
}

TEST(Ate, MatchesHandComputation) {
  // Four poses; estimate displaced by known vectors.
  Trajectory gt, est;
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 1), Vec3(0, 0, 1)};
  const std::vector<Vec3> err = {Vec3(0.3, 0, 0), Vec3(0, 0.4, 0), Vec3(0, 0, 1.2), Vec3(0, 0, 0)};
  for (int k = 0; k < 4; ++k) {
    gt.push_back(from_seconds(k), SE3(Quat::Identity(), p[k]));
    est.push_back(from_seconds(k), SE3(Quat::Identity(), p[k] + err[k]));
  }
  const AteResult none = compute_ate(gt, est, ate_options(Alignment::kNone));
  ASSERT_TRUE(none.valid);
  // errors 0.3, 0.4, 1.2, 0 → rmse sqrt((0.09 + 0.16 + 1.44) / 4) = 0.65, mean 0.475.
  EXPECT_NEAR(none.translation_m.rmse, 0.65, 1e-12);
  EXPECT_NEAR(none.translation_m.mean, 0.475, 1e-12);
  EXPECT_NEAR(none.translation_m.median, 0.35, 1e-12);
  EXPECT_NEAR(none.translation_m.max, 1.2, 1e-12);

  // Origin alignment: the first estimated pose is moved onto the first true one, so every
  // error becomes err_k − err_0: |(-0.3,0.4,0)| = 0.5, |(-0.3,0,1.2)| = 1.2369…, 0.3.
  const AteResult origin = compute_ate(gt, est, ate_options(Alignment::kOrigin));
  ASSERT_TRUE(origin.valid);
  EXPECT_NEAR(origin.error_m[0], 0.0, 1e-12);
  EXPECT_NEAR(origin.error_m[1], 0.5, 1e-12);
  EXPECT_NEAR(origin.error_m[2], std::sqrt(0.09 + 1.44), 1e-12);
  EXPECT_NEAR(origin.error_m[3], 0.3, 1e-12);
}

TEST(Ate, Sim3WithNoiseMatchesNoiseLevel) {
  const fs::path d = out_dir("ate_noise");
  const Trajectory gt = make_ground_truth(600);
  const Sim3 S = make_sim3();
  Trajectory est = apply_inverse(gt, S);
  std::mt19937 rng(7);
  const double sigma = 0.01;  // metres in the ground-truth frame
  std::normal_distribution<double> n(0.0, sigma / S.s);
  for (auto& T : est.poses) T = SE3(T.quaternion(), T.translation() + Vec3(n(rng), n(rng), n(rng)));
  write_tum(d / "trajectory.txt", est);
  const AteResult r = compute_ate(gt, read_tum_strict(d / "trajectory.txt"));
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.transform.s, S.s, 2e-3 * S.s);
  // E‖n‖² = 3σ² for isotropic noise; the 7 alignment dof absorb a negligible part of 1800.
  EXPECT_NEAR(r.translation_m.rmse, std::sqrt(3.0) * sigma, 0.1 * std::sqrt(3.0) * sigma);
}

TEST(Rpe, ConstantDriftPerFrame) {
  // Each estimated step is the true step followed by a constant error D.
  const Trajectory gt = make_ground_truth(120);
  const SE3 D(geometry::quat_exp(Vec3(0, 0.1 * std::numbers::pi / 180.0, 0)), Vec3(0.01, 0.0, 0.005));
  Trajectory est;
  est.push_back(gt.stamps[0], gt.poses[0]);
  for (std::size_t k = 1; k < gt.size(); ++k) {
    est.push_back(gt.stamps[k], est.poses.back() * (gt.poses[k - 1].inverse() * gt.poses[k]) * D);
  }
  for (Alignment a : {Alignment::kNone, Alignment::kSE3}) {
    const RpeResult r = compute_rpe(gt, est, rpe_options(1, DeltaUnit::kFrames, a));
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_EQ(r.pairs, gt.size() - 1);
    EXPECT_NEAR(r.translation_m.min, D.translation().norm(), 1e-9);
    EXPECT_NEAR(r.translation_m.max, D.translation().norm(), 1e-9);
    EXPECT_NEAR(r.rotation_deg.mean, 0.1, 1e-7);
    EXPECT_LT(r.rotation_deg.std, 1e-7);
  }
  // ATE grows with the drift, RPE does not: the estimate really drifts.
  EXPECT_GT(compute_ate(gt, est, ate_options(Alignment::kNone)).translation_m.max, 0.5);
}

TEST(Rpe, ConstantDriftOverFramesAndMetres) {
  // Straight line along z at 0.125 m per frame (exact in binary), constant orientation;
  // drift 1 cm sideways per frame.
  Trajectory gt, est;
  for (int k = 0; k < 101; ++k) {
    gt.push_back(from_seconds(0.1 * k), SE3(Quat::Identity(), Vec3(0, 0, 0.125 * k)));
    est.push_back(from_seconds(0.1 * k), SE3(Quat::Identity(), Vec3(0.01 * k, 0, 0.125 * k)));
  }
  const RpeResult f2 = compute_rpe(gt, est, rpe_options(2, DeltaUnit::kFrames, Alignment::kNone));
  ASSERT_TRUE(f2.valid);
  EXPECT_EQ(f2.pairs, 50u);
  EXPECT_NEAR(f2.translation_m.mean, 0.02, 1e-9);
  const RpeResult m1 = compute_rpe(gt, est, rpe_options(1.0, DeltaUnit::kMetres, Alignment::kNone));
  ASSERT_TRUE(m1.valid);
  EXPECT_EQ(m1.pairs, 12u);  // 12.5 m of path in 1 m segments of 8 frames each
  EXPECT_NEAR(m1.translation_m.mean, 0.08, 1e-9);
  EXPECT_NEAR(m1.translation_m.std, 0.0, 1e-6);
  const RpeResult big = compute_rpe(gt, est, rpe_options(20.0, DeltaUnit::kMetres, Alignment::kNone));
  EXPECT_FALSE(big.valid);
  EXPECT_NE(big.reason.find("no pose pairs"), std::string::npos);
}

}  // namespace
}  // namespace parallax::eval
