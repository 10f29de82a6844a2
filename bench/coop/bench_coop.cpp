// One robot keyframe × one human keyframe (office.pbtxt, frame 300, true human pose) with
// 100 features whose inverse depth has σ_ρ = 5 % of ρ (3σ interval ~ ±15 %: tens of
// candidates per feature): the whole initializer (common region, segments, smoothing, steered
// BRIEF along the segments, triangulation) against OpenCV ORB (500 features) detect+describe
// on both images + brute-force Hamming with cross-check, in the same run. Single thread.
#include <algorithm>
#include <map>

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>

#include "../office_pair.hpp"

#include "parallax/coop/scorer.hpp"

using namespace parallax;

namespace {

const test::SimPair& pair() {
  static const test::SimPair p = bench::office_pair(100, 0.05, false);
  return p;
}

/// The timed loop of the whole initializer on one pair, and its counters.
coop::CoopDiagnostics run_initialize(benchmark::State& state, const test::SimPair& p, const coop::CoopOptions& o) {
  coop::CoopDiagnostics d;
  for (auto _ : state) {
    LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
    benchmark::DoNotOptimize(u);
  }
  state.counters["features"] = static_cast<double>(p.robot.features.size());
  state.counters["initialized"] = d.status_counts[0];
  state.counters["candidates_per_feature"] = static_cast<double>(d.total_candidates) / p.robot.features.size();
  return d;
}

void BM_CoopInitialize(benchmark::State& state) {
  coop::CoopOptions o;
  o.threads = 1;  // the figure is for one core
  const coop::CoopDiagnostics d = run_initialize(state, pair(), o);
  state.counters["smoothing_ms"] = d.timings.smoothing_ms;
  state.counters["matching_ms"] = d.timings.matching_ms;
}
BENCHMARK(BM_CoopInitialize)->Unit(benchmark::kMillisecond);

// The matching issue's speed target: 100 features, σ_ρ = 10 % of ρ, true human pose, one
// thread, ≤ 5 ms and faster than BM_OrbBruteForce in the same run; for each scorer with its
// default verification (arg 0: steered BRIEF, 1: warped-patch ZNCC + Lucas-Kanade, the
// default, 2: SIFT).
void BM_CoopInitializeTarget(benchmark::State& state) {
  static const test::SimPair p = bench::office_pair(100, 0.10, false);
  coop::CoopOptions o;
  o.threads = 1;
  o.scorer = state.range(0) == 0 ? coop::ScorerKind::kBrief
                                 : (state.range(0) == 1 ? coop::ScorerKind::kPatchNcc : coop::ScorerKind::kSift);
  o.lk.enabled = state.range(0) == 1;
  test::SimPair q = p;
  coop::describe_features(q.robot, coop::describe_options(o));
  run_initialize(state, q, o);
}
BENCHMARK(BM_CoopInitializeTarget)->Arg(0)->Arg(1)->Arg(2)->ArgName("scorer")->Unit(benchmark::kMillisecond);

// The conditions of a live run: features as uncertain as a robot keyframes them (σ_ρ/ρ =
// 10 %…100 %, a fresh feature is at 100 %) and the human's reported pose with its covariance
// (σ 2 cm, 0.01 rad in office.pbtxt), which widens every segment into a band. Args: σ_ρ/ρ in
// percent, reported pose (0/1), coarse_stride (1: every segment pixel described), BRIEF
// row_batches (1: eight row neighbours per pass, the default; 0: one pixel at a time).
const test::SimPair& live_pair(int rel_sigma_pct, bool reported) {
  static std::map<std::pair<int, bool>, test::SimPair> cache;
  auto it = cache.find({rel_sigma_pct, reported});
  if (it == cache.end())
    it = cache.emplace(std::pair{rel_sigma_pct, reported}, bench::office_pair(100, rel_sigma_pct / 100.0, reported))
             .first;
  return it->second;
}

void BM_CoopInitializeLive(benchmark::State& state) {
  const test::SimPair& p = live_pair(static_cast<int>(state.range(0)), state.range(1) != 0);
  coop::CoopOptions o;
  o.coarse_stride = static_cast<int>(state.range(2));
  o.brief.row_batches = state.range(3) != 0;
  o.threads = 1;
  coop::CoopDiagnostics d;
  for (auto _ : state) {
    LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
    benchmark::DoNotOptimize(u);
  }
  const test::MatchScore sc = test::score(p, coop::initialize(p.robot, p.human, o), o.min_parallax_rad);
  state.counters["features"] = static_cast<double>(p.robot.features.size());
  state.counters["initialized"] = d.status_counts[0];
  state.counters["precision"] = sc.initialized ? static_cast<double>(sc.correct) / sc.initialized : 0.0;
  state.counters["recall"] = sc.eligible ? static_cast<double>(sc.eligible_correct) / sc.eligible : 0.0;
  state.counters["pixels_per_feature"] = static_cast<double>(d.total_pixels) / p.robot.features.size();
  state.counters["candidates_per_feature"] = static_cast<double>(d.total_candidates) / p.robot.features.size();
  state.counters["matching_ms"] = d.timings.matching_ms;
  state.counters["aligned"] = d.views[0].aligned;
  // Mean band half-width (ε, or ε + k·σ⊥ with a pose covariance) and segment length in image 2.
  double band = 0, length = 0;
  int n = 0;
  for (const auto& fd : d.features) {
    if (!fd.has_segment) continue;
    band += fd.band_px;
    length += (fd.uv_far - fd.uv_near).norm();
    ++n;
  }
  state.counters["band_px"] = band / std::max(n, 1);
  state.counters["segment_px"] = length / std::max(n, 1);
  state.counters["align_inliers"] = d.views[0].align_inliers;
}
BENCHMARK(BM_CoopInitializeLive)
    ->ArgsProduct({{10, 30, 100}, {0, 1}, {1, 2, 3}, {1, 0}})
    ->ArgNames({"sigma_pct", "reported", "stride", "row_batches"})
    ->Unit(benchmark::kMillisecond);

// The live pairs with the per-feature matching on 1 or 2 workers (CoopOptions::threads):
// wall-clock time, since the work is shared between cores.
void BM_CoopThreads(benchmark::State& state) {
  const test::SimPair& p = live_pair(static_cast<int>(state.range(0)), state.range(1) != 0);
  coop::CoopOptions o;
  o.threads = static_cast<int>(state.range(2));
  for (auto _ : state) {
    LandmarkUpdate u = coop::initialize(p.robot, p.human, o);
    benchmark::DoNotOptimize(u);
  }
}
BENCHMARK(BM_CoopThreads)
    ->ArgsProduct({{10, 100}, {0, 1}, {1, 2}})
    ->ArgNames({"sigma_pct", "reported", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// BRIEF alone on the office human image: 512 pixels, as runs of `run` consecutive pixels of
// a row (8: a dense band along a shallow segment; 1: isolated pixels), one affine map,
// row_batches on/off.
void BM_BriefBatch(benchmark::State& state) {
  const test::SimPair& p = pair();
  const int run = static_cast<int>(state.range(0));
  vision::BriefOptions bo;
  bo.row_batches = state.range(1) != 0;
  const vision::Brief brief(bo);
  const cv::Mat s = brief.smooth(p.human.image);
  std::vector<Vec2> uvs;
  for (int k = 0; static_cast<int>(uvs.size()) < 512; ++k) {
    const int y = 60 + (k * 7) % 360, x0 = 60 + (k * 37) % 500;
    for (int i = 0; i < run; ++i) uvs.emplace_back(x0 + i, y);
  }
  Mat2 A;
  A << 0.9, -0.35, 0.2, 1.15;
  std::vector<Descriptor> out;
  std::vector<std::uint8_t> ok;
  for (auto _ : state) {
    brief.describe_many_affine(s, uvs, A, out, ok);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["per_descriptor_ns"] = benchmark::Counter(
      static_cast<double>(uvs.size()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BriefBatch)->ArgsProduct({{1, 2, 4, 8}, {1, 0}})->ArgNames({"run", "row_batches"});

void BM_OrbBruteForce(benchmark::State& state) {
  const test::SimPair& p = pair();
  auto orb = cv::ORB::create(500);
  cv::BFMatcher bf(cv::NORM_HAMMING, true);
  std::size_t n = 0;
  for (auto _ : state) {
    std::vector<cv::KeyPoint> k1, k2;
    cv::Mat d1, d2;
    orb->detectAndCompute(p.robot.image, cv::noArray(), k1, d1);
    orb->detectAndCompute(p.human.image, cv::noArray(), k2, d2);
    std::vector<cv::DMatch> m;
    bf.match(d1, d2, m);
    n = m.size();
    benchmark::DoNotOptimize(m);
  }
  state.counters["matches"] = static_cast<double>(n);
}
BENCHMARK(BM_OrbBruteForce)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
