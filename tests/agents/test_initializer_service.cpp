// InitializerService (agents/common) on office.pbtxt pairs with the human's reported pose:
// the alignment memory — a human keyframe's aligned pose kept per robot and used for that
// robot's later keyframes.
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "sim_pair.hpp"

#include "parallax/agent/initializer_service.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::initializer {
namespace {

struct Pairs {
  test::SimPair big;    ///< 100 features: enough matches to align the human view
  RobotKeyframe small;  ///< 6 of the other features: too few to align on its own
};

const Pairs& pairs() {
  static const Pairs p = [] {
    const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt");
    auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
    test::SimPairOptions so;
    so.robot_frame = so.human_frame = 300;
    so.max_features = 100;
    so.reported_human_pose = true;
    Pairs out;
    out.big = test::make_sim_pair(file.scenario, renderer, so, coop::CoopOptions{}.brief);
    // The small keyframe: the robot 10 frames later, its 6 strongest corners.
    so.robot_frame = 310;
    so.max_features = 6;
    so.seed = 7;
    out.small = test::make_sim_pair(file.scenario, renderer, so, coop::CoopOptions{}.brief).robot;
    out.small.seq = 310;
    return out;
  }();
  return p;
}

double rotation_error(const geometry::SE3& a, const geometry::SE3& b) {
  return geometry::so3_log(a.rotation().transpose() * b.rotation()).norm();
}

double mean_band(const coop::CoopDiagnostics& d) {
  double sum = 0;
  int n = 0;
  for (const auto& f : d.features) {
    if (!f.has_segment) continue;
    sum += f.band_px;
    ++n;
  }
  return n ? sum / n : 0.0;
}

TEST(InitializerService, KeptAlignmentIsUsedForTheSameRobotsLaterKeyframes) {
  const Pairs& p = pairs();
  ASSERT_FALSE(p.big.human.pose.cov.isZero(0)) << "the reported human pose must carry a covariance";
  ServiceOptions with, without;
  without.remember_alignment = false;
  InitializerService a(with), b(without);
  for (InitializerService* s : {&a, &b}) {
    ASSERT_EQ(s->add_human_keyframe(p.big.human), InitializerService::Added::kAdded);
    coop::CoopDiagnostics d;
    s->process(p.big.robot, 1, &d);
    ASSERT_EQ(d.views.size(), 1u);
    ASSERT_TRUE(d.views[0].aligned) << d.views[0].align_inliers << " inliers";
  }
  const auto kept = a.alignment(p.big.human.human_id, p.big.human.seq, p.big.robot.robot_id);
  ASSERT_TRUE(kept.has_value());
  EXPECT_FALSE(b.alignment(p.big.human.human_id, p.big.human.seq, p.big.robot.robot_id).has_value());
  EXPECT_FALSE(a.alignment(p.big.human.human_id, p.big.human.seq, p.big.robot.robot_id + 1).has_value());
  // Ground truth: the kept pose is closer to the human's true pose than the reported one
  // (rotation and position), and its covariance is tighter — much tighter in rotation, which
  // the matches constrain best ([δp; δθ] order).
  const geometry::SE3& truth = p.big.T_w_human_true;
  EXPECT_LT(rotation_error(kept->T_w_c, truth), 0.5 * rotation_error(p.big.human.pose.T_w_c, truth));
  EXPECT_LT((kept->T_w_c.translation() - truth.translation()).norm(),
            (p.big.human.pose.T_w_c.translation() - truth.translation()).norm());
  EXPECT_LT(kept->cov.trace(), p.big.human.pose.cov.trace());
  const double rot_kept = kept->cov.bottomRightCorner<3, 3>().trace();
  const double rot_reported = p.big.human.pose.cov.bottomRightCorner<3, 3>().trace();
  EXPECT_LT(rot_kept, 0.5 * rot_reported);

  // The small keyframe cannot align on its own (too few matches) …
  coop::CoopDiagnostics da, db;
  const LandmarkUpdate ua = a.process(p.small, 2, &da), ub = b.process(p.small, 2, &db);
  ASSERT_EQ(db.views.size(), 1u);
  EXPECT_FALSE(db.views[0].aligned);
  // … but with the memory it is matched against the kept pose: that is the pose its update
  // carries, and its band is narrower.
  ASSERT_EQ(ua.views.size(), 1u);
  EXPECT_FALSE(da.views[0].aligned);
  EXPECT_TRUE(ua.views[0].pose.T_w_c.translation().isApprox(kept->T_w_c.translation(), 1e-12));
  EXPECT_LT(rotation_error(ua.views[0].pose.T_w_c, truth), rotation_error(ub.views[0].pose.T_w_c, truth));
  const double band_a = mean_band(da), band_b = mean_band(db);
  std::printf("[ service ] small keyframe: band %.2f px with the kept alignment, %.2f px without\n", band_a, band_b);
  EXPECT_GT(band_b, 0.0);
  EXPECT_LT(band_a, 0.7 * band_b);
  EXPECT_EQ(a.counters().aligned_reused, 1);
  EXPECT_EQ(b.counters().aligned_reused, 0);

  // Another robot does not get robot 1's alignment.
  RobotKeyframe other = p.small;
  other.robot_id = p.small.robot_id + 1;
  coop::CoopDiagnostics dc;
  const LandmarkUpdate uc = a.process(other, 3, &dc);
  ASSERT_EQ(uc.views.size(), 1u);
  EXPECT_TRUE(uc.views[0].pose.T_w_c.translation().isApprox(p.big.human.pose.T_w_c.translation(), 1e-12));
  EXPECT_EQ(a.counters().aligned_reused, 1);
}

}  // namespace
}  // namespace parallax::initializer

namespace parallax::initializer {
namespace {

/// 40 keyframes of one human, 0.5 s apart (the office keyframe at frame 300 under new seqs).
std::vector<HumanKeyframe> human_stream() {
  std::vector<HumanKeyframe> out;
  for (int k = 0; k < 40; ++k) {
    HumanKeyframe h = pairs().big.human;
    h.seq = static_cast<KeyframeSeq>(k);
    h.stamp = from_seconds(0.5 * k);
    out.push_back(std::move(h));
  }
  return out;
}

std::vector<KeyframeSeq> chosen_seqs(const LandmarkUpdate& u) {
  std::vector<KeyframeSeq> s;
  for (const auto& v : u.views) s.push_back(v.seq);
  return s;
}

// Deterministic runs: a human process may publish its whole sequence before a robot's keyframe
// arrives. With causal selection the robot keyframe (t = 10 s) is answered from the same human
// keyframes as in real time — the newest with stamp ≤ t — and keyframes no robot can select
// any more are dropped; without it, it gets the newest of whatever is held.
TEST(InitializerService, CausalSelectionGivesTheRealTimeAnswerWhateverTheHumanIsAhead) {
  const RobotKeyframe& kf = pairs().big.robot;
  ASSERT_EQ(kf.stamp, from_seconds(10.0));
  const auto stream = human_stream();
  ServiceOptions o;
  o.causal = true;
  // Real time: the human keyframes up to the robot's stamp, then the robot keyframe.
  InitializerService live(o);
  for (const auto& h : stream) {
    if (h.stamp <= kf.stamp) live.add_human_keyframe(h);
  }
  const LandmarkUpdate a = live.process(kf, 0);
  // The human ran ahead: all 40 first.
  InitializerService ahead(o);
  for (const auto& h : stream) ahead.add_human_keyframe(h);
  EXPECT_EQ(ahead.history_size(101), 40u);  // no robot heard from yet: only the cap applies
  const LandmarkUpdate b = ahead.process(kf, 0);
  ASSERT_EQ(chosen_seqs(a).size(), 2u);
  EXPECT_EQ(chosen_seqs(a), (std::vector<KeyframeSeq>{20, 19}));
  EXPECT_EQ(chosen_seqs(b), chosen_seqs(a));
  ASSERT_EQ(a.matches.size(), b.matches.size());
  for (std::size_t i = 0; i < a.matches.size(); ++i) {
    EXPECT_EQ(a.matches[i].status, b.matches[i].status) << i;
    EXPECT_EQ(a.matches[i].uv_second, b.matches[i].uv_second) << i;
  }
  // Only the 16 newest with stamp ≤ 10 s (seqs 5–20) can still be selected, plus the 19 newer.
  EXPECT_EQ(ahead.history_size(101), 16u + 19u);
  EXPECT_EQ(ahead.find(101, 4), nullptr);
  EXPECT_NE(ahead.find(101, 5), nullptr);
  // Without causal selection the racing human's newest keyframes are chosen.
  InitializerService plain{ServiceOptions{}};
  for (const auto& h : stream) plain.add_human_keyframe(h);
  EXPECT_EQ(chosen_seqs(plain.process(kf, 0)), (std::vector<KeyframeSeq>{39, 38}));
  // The cap bounds the history while no robot is known.
  o.causal_cap_per_human = 20;
  InitializerService capped(o);
  for (const auto& h : stream) capped.add_human_keyframe(h);
  EXPECT_EQ(capped.history_size(101), 20u);
  EXPECT_EQ(capped.counters().causal_cap_dropped, 20);
  o.causal_cap_per_human = 8;
  EXPECT_THROW(InitializerService{o}, std::invalid_argument);
}

// Memory bounds: a human's history is cut by bytes as well as by count (oldest first), a
// keyframe alone over the budget is refused, and a human beyond max_humans is refused; the
// counters say which. Sizes from the keyframe's own image (office: 640x480, patch scorer: the
// prepared view shares the image).
TEST(InitializerService, HistoryIsBoundedInBytesAndHumans) {
  const auto stream = human_stream();
  ServiceOptions o;
  InitializerService probe(o);
  ASSERT_EQ(probe.add_human_keyframe(stream[0]), InitializerService::Added::kAdded);
  const std::size_t one = probe.history_bytes(101);
  ASSERT_GE(one, stream[0].image.total());  // the image at least
  ASSERT_LT(one, 2 * stream[0].image.total());

  o.max_bytes_per_human = 3 * one + one / 2;  // room for 3 keyframes
  o.max_humans = 2;
  InitializerService s(o);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(s.add_human_keyframe(stream[k]), InitializerService::Added::kAdded) << k;
  EXPECT_EQ(s.history_size(101), 3u);
  EXPECT_LE(s.history_bytes(101), o.max_bytes_per_human);
  EXPECT_EQ(s.find(101, 6), nullptr);  // the oldest went
  EXPECT_NE(s.find(101, 7), nullptr);
  EXPECT_EQ(s.counters().human_budget_dropped, 7);

  // A keyframe alone over the budget (a 4x larger image) is refused, the history untouched.
  HumanKeyframe big = stream[10];
  cv::resize(stream[10].image, big.image, cv::Size(), 2.0, 2.0);
  EXPECT_EQ(s.add_human_keyframe(big), InitializerService::Added::kTooLarge);
  EXPECT_EQ(s.counters().human_refused_too_large, 1);
  EXPECT_EQ(s.history_size(101), 3u);

  // A second human is held, a third refused; the held ones go on.
  HumanKeyframe second = stream[0], third = stream[0];
  second.human_id = 102;
  third.human_id = 103;
  EXPECT_EQ(s.add_human_keyframe(second), InitializerService::Added::kAdded);
  EXPECT_EQ(s.add_human_keyframe(third), InitializerService::Added::kTooManyHumans);
  EXPECT_EQ(s.counters().human_refused_too_many, 1);
  EXPECT_EQ(s.history_size(103), 0u);
  EXPECT_EQ(s.add_human_keyframe(stream[10]), InitializerService::Added::kAdded);
  // Once a human is dropped, another may take its place.
  s.drop_human(102);
  EXPECT_EQ(s.add_human_keyframe(third), InitializerService::Added::kAdded);
  EXPECT_EQ(s.add_human_keyframe(third), InitializerService::Added::kDuplicate);

  o.max_humans = 0;
  EXPECT_THROW(InitializerService{o}, std::invalid_argument);
}

}  // namespace
}  // namespace parallax::initializer
