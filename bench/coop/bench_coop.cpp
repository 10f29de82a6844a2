// One robot keyframe × one human keyframe (office.pbtxt, frame 300, true human pose) with
// 100 features whose inverse depth has σ_ρ = 5 % of ρ (3σ interval ~ ±15 %: tens of
// candidates per feature): the whole initializer (common region, segments, smoothing, steered
// BRIEF along the segments, triangulation) against OpenCV ORB (500 features) detect+describe
// on both images + brute-force Hamming with cross-check, in the same run. Single thread.
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>

#include "parallax/config/scenario.hpp"
#include "sim_pair.hpp"

using namespace parallax;

namespace {

const test::SimPair& pair() {
  static const test::SimPair p = [] {
    cv::setNumThreads(1);
    const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt");
    auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
    test::SimPairOptions so;
    so.robot_frame = so.human_frame = 300;
    so.max_features = 100;
    so.rel_sigma = 0.05;
    return test::make_sim_pair(file.scenario, renderer, so, coop::CoopOptions{}.brief);
  }();
  return p;
}

void BM_CoopInitialize(benchmark::State& state) {
  const test::SimPair& p = pair();
  const coop::CoopOptions o;
  coop::CoopDiagnostics d;
  for (auto _ : state) {
    LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
    benchmark::DoNotOptimize(u);
  }
  state.counters["features"] = static_cast<double>(p.robot.features.size());
  state.counters["initialized"] = d.status_counts[0];
  state.counters["candidates_per_feature"] = static_cast<double>(d.total_candidates) / p.robot.features.size();
  state.counters["smoothing_ms"] = d.timings.smoothing_ms;
  state.counters["matching_ms"] = d.timings.matching_ms;
}
BENCHMARK(BM_CoopInitialize)->Unit(benchmark::kMillisecond);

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
