// The EKF on the synthetic office world (deploy/scenarios/office.pbtxt's robot), fixed seeds.
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "synthetic_sequence.hpp"

#include "parallax/coop/initializer.hpp"
#include "parallax/geometry/so3.hpp"
#include "parallax/sim/renderer.hpp"
#include "parallax/slam/keyframe.hpp"
#include "parallax/slam/recorder.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::slam::test {
namespace {

// χ² quantiles for the ANEES bounds of N = 5 runs × 3 dof: χ²(15) at 2.5 % and 97.5 %.
constexpr double kChi2_15_lo = 6.262, kChi2_15_hi = 27.488;

/// The EKF after the first n frames of seq (default RunOptions: seed 1, known target).
std::unique_ptr<MonoSlam> run_first_frames(const SyntheticSequence& seq, int n,
                                           std::vector<LandmarkRecord>* landmarks = nullptr,
                                           const EkfOptions& ekf = EkfOptions{}) {
  MonoSlam* raw = nullptr;
  RunOptions o;
  o.frames = n;
  o.ekf = ekf;
  const RunResult r = run_sequence(seq, o, &raw);
  if (landmarks) *landmarks = r.landmarks;
  return std::unique_ptr<MonoSlam>(raw);
}

struct SeedRuns {
  std::vector<double> nees_sum;
};

void five_seeds(bool known, SeedRuns& out) {
  const SyntheticSequence& seq = office_sequence(-1);
  ASSERT_GE(seq.clean.size(), 600u);
  ASSERT_GE(seq.known.size(), 3u) << "the known target must be in the first frame";
  std::printf("office: %zu frames, %.2f m travelled, rendered in %.1f s, %zu target points\n", seq.clean.size(),
              seq.distance, seq.render_seconds, seq.known.size());
  out.nees_sum.assign(seq.clean.size(), 0.0);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    RunOptions o;
    o.seed = seed;
    o.known_target = known;
    const RunResult r = run_sequence(seq, o);
    std::printf(
        "  %s seed %llu: rmse %.4f m (%.2f %% of %.2f m)%s, mean NEES %.2f, max err %.3f m, %.1f features in view, "
        "%.2f ms/frame (predict %.2f, search %.2f, update %.2f, map %.2f)\n",
        known ? "known target, SE(3)" : "no target,    Sim(3)", static_cast<unsigned long long>(seed), r.rmse,
        100 * r.rmse / seq.distance, seq.distance, known ? "" : (" scale " + std::to_string(r.scale)).c_str(),
        r.mean_nees, r.max_position_error, r.mean_features_in_view, r.ekf_ms_per_frame, r.predict_ms, r.search_ms,
        r.update_ms, r.map_ms);
    EXPECT_FALSE(r.diverged) << "seed " << seed;
    ASSERT_EQ(r.estimate.size(), seq.clean.size()) << "seed " << seed;
    EXPECT_LE(r.rmse, 0.02 * seq.distance) << "seed " << seed << (known ? " (SE(3))" : " (Sim(3))");
    EXPECT_GE(r.mean_features_in_view, 20.0);
    for (std::size_t i = 0; i < r.nees_position.size(); ++i) out.nees_sum[i] += r.nees_position[i];
  }
}

TEST(Office, FiveSeedsKnownTargetSe3AndConsistency) {
  SeedRuns runs;
  five_seeds(true, runs);
  // Average NEES over the 5 runs per frame, then over the run (Bar-Shalom ANEES): inside the
  // two-sided 95 % bounds of χ²(3·5)/5.
  double anees = 0;
  for (double v : runs.nees_sum) anees += v / 5.0;
  anees /= runs.nees_sum.size();
  std::printf("  camera position ANEES over 5 runs: %.2f (95 %% bounds [%.2f, %.2f])\n", anees, kChi2_15_lo / 5,
              kChi2_15_hi / 5);
  EXPECT_GE(anees, kChi2_15_lo / 5);
  EXPECT_LE(anees, kChi2_15_hi / 5);
}

// Without the target the scale is unobservable (set in the first frames by the ρ0 prior and
// the velocity prior); evaluated with one Sim(3) alignment over the whole run. Issue 4's
// target: RMSE ≤ 2 % of the distance travelled.
TEST(Office, FiveSeedsNoTargetSim3) {
  SeedRuns runs;
  five_seeds(false, runs);
}

// A second camera of known pose seeing the robot's fresh features: the cooperative update must
// shrink their error and covariance; deleted features and bad input are counted, never applied.
/// A cooperative update for the inverse-depth features of `slam` after frames 0…last of seq:
/// a second camera 1.2 m to the robot's right, turned 15° back towards the scene, its reported
/// pose noisy; each match is the true projection with 0.5 px noise. `before`: each matched
/// feature's error and σ before the update.
struct CoopCase {
  struct Before {
    FeatureId id;
    double err, sigma;
    Vec3 gt;
  };
  LandmarkUpdate update;
  std::vector<Before> before;
};

CoopCase true_second_view_update(const SyntheticSequence& seq, const MonoSlam& slam,
                                 const std::vector<LandmarkRecord>& landmarks) {
  const State& s = slam.state();
  const int last = 7;
  const geometry::Camera cam(seq.intrinsics);
  // Ground truth of each landmark: true camera at birth + true depth along the true ray.
  auto gt_point = [&](FeatureId id, Vec3& p) {
    const auto& rec = landmarks[static_cast<std::size_t>(id)];
    const int f = static_cast<int>(rec.birth_frame);
    const int u = static_cast<int>(std::lround(rec.birth_uv.x())), v = static_cast<int>(std::lround(rec.birth_uv.y()));
    const float z = seq.depth[f].at<float>(v, u);
    Vec3 ray;
    if (!(z > 0) || !cam.unproject(rec.birth_uv, ray)) return false;
    p = seq.T_w_c[f] * (z * ray);
    return true;
  };
  // Second camera: the robot's true pose at the last frame moved 1.2 m to its right and turned
  // 15° back towards the scene; its reported pose carries 1 cm / 0.3° noise with that covariance.
  const geometry::SE3& T_r = seq.T_w_c[last];
  const geometry::SE3 T_c2_true(T_r.quaternion() * geometry::quat_exp(Vec3(0, -0.26, 0)), T_r * Vec3(1.2, 0.0, 0.0));
  std::mt19937 rng(17);
  std::normal_distribution<double> n01(0, 1);
  const double sp = 0.01, sr = 0.005;
  SecondView view;
  view.agent_id = 101;
  view.intrinsics = seq.intrinsics;
  view.pose.T_w_c = geometry::SE3(geometry::quat_exp(-sr * Vec3(n01(rng), n01(rng), n01(rng))) * T_c2_true.quaternion(),
                                  T_c2_true.translation() - sp * Vec3(n01(rng), n01(rng), n01(rng)));
  view.pose.cov.setZero();
  view.pose.cov.diagonal() << sp * sp, sp * sp, sp * sp, sr * sr, sr * sr, sr * sr;
  CoopCase out;
  LandmarkUpdate& up = out.update;
  std::vector<CoopCase::Before>& before = out.before;
  up.views.push_back(view);
  for (int i = 0; i < s.feature_count(); ++i) {
    if (s.features()[i].param != FeatureParametrization::kInverseDepth) continue;
    const FeatureId id = s.features()[i].id;
    Vec3 p;
    Vec2 uv;
    if (!gt_point(id, p) || !cam.project(T_c2_true.inverse() * p, uv) || !cam.in_image(uv, 5)) continue;
    LandmarkMatch m;
    m.feature_id = id;
    m.status = MatchStatus::kInitialized;
    m.view_index = 0;
    m.uv_second = uv + 0.5 * Vec2(n01(rng), n01(rng));
    m.p_w = p;
    up.matches.push_back(m);
    before.push_back({id, (s.point(i) - p).norm(), std::sqrt(s.point_covariance(i).trace()), p});
  }
  return out;
}

TEST(Office, CooperativeUpdateReducesDepthErrorAndSigma) {
  // a few frames in: the features are fresh inverse-depth ones (the case the update is for)
  const SyntheticSequence& seq = office_sequence(8);
  std::vector<LandmarkRecord> landmarks;
  const std::unique_ptr<MonoSlam> slam = run_first_frames(seq, 8, &landmarks);
  const State& s = slam->state();
  CoopCase c = true_second_view_update(seq, *slam, landmarks);
  LandmarkUpdate& up = c.update;
  const auto& before = c.before;
  ASSERT_GE(before.size(), 5u) << "too few inverse-depth features visible in the second camera";
  // a feature that does not exist (deleted), and an unmatched status
  LandmarkMatch gone;
  gone.feature_id = 1'000'000;
  gone.status = MatchStatus::kInitialized;
  gone.view_index = 0;
  up.matches.push_back(gone);
  LandmarkMatch nomatch;
  nomatch.status = MatchStatus::kNoMatch;
  up.matches.push_back(nomatch);

  const CoopStats cs = slam->apply_cooperative(up);
  EXPECT_EQ(cs.ignored_deleted, 1);
  EXPECT_EQ(cs.not_initialized, 1);
  EXPECT_EQ(cs.rejected, 0);
  EXPECT_GE(cs.applied, static_cast<int>(0.8 * before.size())) << "gated: " << cs.gated;
  double err0 = 0, err1 = 0, sig0 = 0, sig1 = 0;
  int with_information = 0;
  for (const auto& b : before) {
    const int i = s.find(b.id);
    ASSERT_GE(i, 0);
    err0 += b.err;
    sig0 += b.sigma;
    err1 += (s.point(i) - b.gt).norm();
    sig1 += std::sqrt(s.point_covariance(i).trace());
    with_information += slam->has_cooperative_information(b.id) && slam->on_probation(b.id);
  }
  const double k = 1.0 / before.size();
  std::printf(
      "cooperative update of %zu features: mean error %.3f → %.3f m, mean σ %.3f → %.3f m (applied %d, gated %d)\n",
      before.size(), k * err0, k * err1, k * sig0, k * sig1, cs.applied, cs.gated);
  EXPECT_LT(err1, 0.5 * err0);
  EXPECT_LT(sig1, 0.5 * sig0);
  EXPECT_TRUE(s.is_finite());
  EXPECT_EQ(slam->counters().coop.applied, cs.applied);
  EXPECT_EQ(with_information, cs.applied) << "every applied update holds information and is on probation";
}

// coop_min_gain: an update is refused (counted as little_gain, the state untouched) where the
// robot's own prediction of the measurement is not that many times as uncertain as it. At 1e6
// every feature is refused; at 1.0 only those the robot knows better than the second view.
TEST(Office, CooperativeUpdateWithLittleGainIsRefusedAndCounted) {
  const SyntheticSequence& seq = office_sequence(8);
  std::vector<LandmarkRecord> landmarks;
  EkfOptions o;
  o.coop_min_gain = 1e6;
  const std::unique_ptr<MonoSlam> slam = run_first_frames(seq, 8, &landmarks, o);
  const CoopCase c = true_second_view_update(seq, *slam, landmarks);
  ASSERT_GE(c.before.size(), 5u);
  auto mean = [](const State& st) {
    const ekf::Vec13 camera = st.camera();  // by value: one copy, not two temporaries
    std::vector<double> x(camera.data(), camera.data() + camera.size());
    for (int i = 0; i < st.feature_count(); ++i) {
      const Eigen::VectorXd y = st.feature_mean(i);
      x.insert(x.end(), y.data(), y.data() + y.size());
    }
    return x;
  };
  const std::vector<double> x0 = mean(slam->state());
  const CoopStats cs = slam->apply_cooperative(c.update);
  EXPECT_EQ(cs.little_gain, static_cast<int>(c.before.size()));
  EXPECT_EQ(cs.applied, 0);
  EXPECT_EQ(slam->counters().coop.little_gain, cs.little_gain);
  EXPECT_EQ(mean(slam->state()), x0) << "a refused update changed the state";

  o.coop_min_gain = 1.0;
  const std::unique_ptr<MonoSlam> some = run_first_frames(seq, 8, &landmarks, o);
  const CoopStats cs1 = some->apply_cooperative(true_second_view_update(seq, *some, landmarks).update);
  EXPECT_GT(cs1.applied, 0) << "fresh inverse-depth features are far less certain than a second view";
  EXPECT_EQ(cs1.applied + cs1.little_gain + cs1.gated, static_cast<int>(c.before.size()));
}

TEST(Office, BadInputIsRejectedCountedAndNeverReachesTheState) {
  const SyntheticSequence& seq = office_sequence(12);
  MonoSlam slam(seq.intrinsics, EkfOptions{}, seq.T_w_c[0], seq.known);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(slam.process_frame(seq.stamps[i], seq.clean[i]).accepted);
  const ekf::Vec13 x0 = slam.state().camera();
  const int dim0 = slam.state().dim();
  cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0));
  cv::Mat colour;
  cv::Mat gray16(seq.clean[10].size(), CV_16UC1, cv::Scalar(0));
  cv::merge(std::vector<cv::Mat>{seq.clean[10], seq.clean[10], seq.clean[10]}, colour);
  EXPECT_FALSE(slam.process_frame(seq.stamps[10], small).accepted);
  EXPECT_FALSE(slam.process_frame(seq.stamps[10], colour).accepted);
  EXPECT_FALSE(slam.process_frame(seq.stamps[10], gray16).accepted);
  EXPECT_FALSE(slam.process_frame(seq.stamps[10], cv::Mat()).accepted);
  const FrameStats back = slam.process_frame(seq.stamps[8], seq.clean[10]);  // time goes backwards
  EXPECT_FALSE(back.accepted);
  EXPECT_NE(back.reject_reason.find("not after"), std::string::npos) << back.reject_reason;
  EXPECT_FALSE(slam.process_frame(seq.stamps[9], seq.clean[10]).accepted);  // repeated stamp
  EXPECT_EQ(slam.counters().frames_rejected, 6);
  EXPECT_EQ(slam.frame_index(), 9);
  EXPECT_EQ((slam.state().camera() - x0).norm(), 0.0);
  EXPECT_EQ(slam.state().dim(), dim0);

  // non-finite or inconsistent cooperative updates
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SecondView good;
  good.intrinsics = seq.intrinsics;
  good.pose.T_w_c = seq.T_w_c[9] * geometry::SE3(Quat::Identity(), Vec3(0.5, 0, 0));
  good.pose.cov = 1e-4 * Mat6::Identity();
  const FeatureId fid = slam.state().features().back().id;
  auto one = [&](SecondView v, Vec2 uv, int view_index = 0) {
    LandmarkUpdate u;
    u.views.push_back(v);
    LandmarkMatch m;
    m.feature_id = fid;
    m.status = MatchStatus::kInitialized;
    m.view_index = view_index;
    m.uv_second = uv;
    m.p_w = Vec3::Constant(nan);
    u.matches.push_back(m);
    return slam.apply_cooperative(u);
  };
  EXPECT_EQ(one(good, Vec2(nan, 100)).rejected, 1);
  SecondView bad_cov = good;
  bad_cov.pose.cov(2, 2) = nan;
  EXPECT_EQ(one(bad_cov, Vec2(300, 200)).rejected, 1);
  SecondView neg_cov = good;
  neg_cov.pose.cov(0, 0) = -1.0;
  EXPECT_EQ(one(neg_cov, Vec2(300, 200)).rejected, 1);
  SecondView bad_k = good;
  bad_k.intrinsics.fx = 0;
  EXPECT_EQ(one(bad_k, Vec2(300, 200)).rejected, 1);
  EXPECT_EQ(one(good, Vec2(300, 200), 3).rejected, 1);  // view index out of range
  SecondView inf_pose = good;
  inf_pose.pose.T_w_c = geometry::SE3(Quat::Identity(), Vec3(std::numeric_limits<double>::infinity(), 0, 0));
  EXPECT_EQ(one(inf_pose, Vec2(300, 200)).rejected, 1);
  EXPECT_EQ(slam.counters().coop.rejected, 6);
  EXPECT_EQ(slam.counters().coop.applied, 0);
  EXPECT_EQ((slam.state().camera() - x0).norm(), 0.0);
  EXPECT_TRUE(slam.state().is_finite());
  // and the filter carries on
  EXPECT_TRUE(slam.process_frame(seq.stamps[10], seq.clean[10]).accepted);
  EXPECT_TRUE(slam.state().is_finite());
}

// Anchors (make_keyframe's `anchors`): after 40 frames most features have converged; the
// keyframe carries the uncertain ones first, then at most N converged ones flagged `anchor`,
// the most certain first, each with both descriptors.
TEST(Office, KeyframeAnchorsAreTheMostCertainConvergedFeatures) {
  const SyntheticSequence& seq = office_sequence(40);
  const std::unique_ptr<MonoSlam> slam = run_first_frames(seq, 40);
  const double ratio = EkfOptions{}.keyframe_sigma_ratio;
  auto keyframe = [&](int anchors) {
    RobotKeyframe k = select_keyframe(*slam, 1, 0, {ratio, -1});
    k.image = seq.clean[39];
    coop::describe_keyframe(k, coop::DescribeOptions{}, anchors);
    return k;
  };
  const RobotKeyframe none = keyframe(0);
  const RobotKeyframe kf = keyframe(12);
  for (const auto& f : none.features) EXPECT_FALSE(f.anchor);
  ASSERT_GT(kf.features.size(), none.features.size());
  const std::size_t n_anchor = kf.features.size() - none.features.size();
  EXPECT_EQ(n_anchor, 12u) << "40 frames in, at least 12 converged features are in view";
  const State& s = slam->state();
  double last = -1;
  for (std::size_t k = 0; k < kf.features.size(); ++k) {
    const auto& f = kf.features[k];
    EXPECT_EQ(f.anchor, k >= none.features.size()) << "uncertain features first, then the anchors";
    if (!f.anchor) continue;
    const int i = s.find(f.id);
    ASSERT_GE(i, 0);
    EXPECT_TRUE(f.has_descriptor_half);
    double r;
    if (f.parametrization == FeatureParametrization::kInverseDepth) {
      r = std::sqrt(f.inverse_depth_cov(5, 5)) / f.inverse_depth(5);
      EXPECT_LE(r, ratio);
    } else {
      r = std::sqrt(f.p_w_cov.trace()) / (f.p_w - s.r()).norm();
      EXPECT_EQ(s.features()[i].param, FeatureParametrization::kXyz);
    }
    EXPECT_LE((f.p_w - s.point(i)).norm(), 1e-12);
    EXPECT_GE(r, last) << "most certain first";
    last = r;
  }
}

TEST(Office, KeyframeAndRunFolder) {
  const SyntheticSequence& seq = office_sequence(6);
  MonoSlam slam(seq.intrinsics, EkfOptions{}, seq.T_w_c[0], seq.known);
  const std::string dir = std::string(PARALLAX_TEST_OUTPUT_DIR) + "/ekf_run_folder";
  std::filesystem::remove_all(dir);
  SlamRecorder rec(dir);
  for (int i = 0; i < 6; ++i) {
    const FrameStats st = slam.process_frame(seq.stamps[i], seq.clean[i]);
    rec.on_frame(slam, st, seq.T_w_c[i], seq.depth[i]);
  }
  RobotKeyframe kf = select_keyframe(slam, 1, 0, {EkfOptions{}.keyframe_sigma_ratio, 0});
  kf.image = seq.clean[5];
  coop::describe_features(kf, vision::BriefOptions{});
  ASSERT_GE(kf.features.size(), 5u);
  EXPECT_EQ(kf.stamp, seq.stamps[5]);
  EXPECT_TRUE(geometry::is_valid_covariance(kf.pose.cov));
  EXPECT_LT((kf.pose.cov.topLeftCorner<3, 3>() - slam.state().camera_covariance().topLeftCorner<3, 3>()).norm(), 1e-15);
  for (const auto& f : kf.features) {
    EXPECT_EQ(f.parametrization, FeatureParametrization::kInverseDepth);
    const int i = slam.state().find(f.id);
    ASSERT_GE(i, 0);
    EXPECT_GT(std::sqrt(f.inverse_depth_cov(5, 5)) / f.inverse_depth(5), EkfOptions{}.keyframe_sigma_ratio);
    EXPECT_TRUE(geometry::is_valid_covariance(f.inverse_depth_cov));
    int bits = 0;
    for (auto b : f.descriptor) bits += __builtin_popcount(b);
    EXPECT_GT(bits, 0);
    EXPECT_TRUE(seq.intrinsics.width > f.uv.x() && f.uv.x() >= 0);
  }
  rec.write(slam, RunSummary{});
  auto header = [&](const char* name) {
    std::ifstream f(dir + "/" + name);
    std::string line;
    std::getline(f, line);
    return line;
  };
  auto lines = [&](const char* name) {
    std::ifstream f(dir + "/" + name);
    std::string line;
    int n = 0;
    while (std::getline(f, line)) ++n;
    return n;
  };
  EXPECT_EQ(header("map.csv"),
            "id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,parametrization,birth_frame,coop_updates,gt_x,gt_y,gt_z");
  EXPECT_EQ(header("landmarks.csv"),
            "id,birth_frame,birth_u,birth_v,deleted_frame,frames_to_converge,coop_frame,depth,depth_sigma,gt_depth,"
            "gt_x,gt_y,gt_z,coop_reverts");
  EXPECT_EQ(header("convergence.csv"), "id,age,depth_sigma,depth_error");
  EXPECT_EQ(
      header("frames.csv"),
      "frame,stamp,features_in_state,predicted,matched,inliers,new_features,deleted,coop_applied,time_ms,coop_reverted,"
      "nees_position");
  EXPECT_EQ(lines("frames.csv"), 7);
  EXPECT_EQ(lines("trajectory.txt"), 7);
  EXPECT_EQ(lines("groundtruth.txt"), 7);
  EXPECT_EQ(lines("map.csv"), slam.state().feature_count() + 1);
  const auto& records = rec.ledger().records();
  EXPECT_EQ(lines("landmarks.csv"), static_cast<int>(records.size()) + 1);
  // every non-known landmark got its true depth from the depth map
  int with_gt = 0;
  for (const auto& r : records) with_gt += r.gt_depth.has_value();
  EXPECT_GE(with_gt, static_cast<int>(records.size()) - 4);
  std::ifstream mj(dir + "/metrics.json");
  std::string all((std::istreambuf_iterator<char>(mj)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("\"role\": \"robot\""), std::string::npos);
  EXPECT_NE(all.find("\"frames\": 6"), std::string::npos);
}

}  // namespace
}  // namespace parallax::slam::test
