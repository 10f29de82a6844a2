#pragma once
/// Precision, recall, sub-pixel error and time of one matcher configuration over a set of
/// keyframe pairs with ground truth (sim_pair.hpp, real_pairs.hpp). Shared by the accuracy
/// tests (targets) and bench_scorers (the comparison table in docs/matching.md).
#include <algorithm>
#include <vector>

#include "sim_pair.hpp"

namespace parallax::test {

struct ScorerScore {
  long long initialized = 0, correct = 0, eligible = 0, eligible_correct = 0, features = 0;
  std::vector<double> subpixel_errors;  ///< |uv − truth| of the correct matches
  double ms = 0.0;                      ///< initializer wall time summed over the pairs
  double precision() const { return initialized ? static_cast<double>(correct) / initialized : 0.0; }
  double recall() const { return eligible ? static_cast<double>(eligible_correct) / eligible : 0.0; }
  double median_subpixel() const {
    if (subpixel_errors.empty()) return 0.0;
    std::vector<double> e = subpixel_errors;
    std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
    return e[e.size() / 2];
  }
  double ms_per_100_features() const { return features ? 100.0 * ms / features : 0.0; }
  void add(const ScorerScore& o) {
    initialized += o.initialized, correct += o.correct, eligible += o.eligible, eligible_correct += o.eligible_correct;
    features += o.features, ms += o.ms;
    subpixel_errors.insert(subpixel_errors.end(), o.subpixel_errors.begin(), o.subpixel_errors.end());
  }
};

inline ScorerScore evaluate_pair(const SimPair& p, const coop::CoopOptions& o, double tol_px = 2.0,
                                 coop::CoopDiagnostics* diag = nullptr) {
  coop::CoopDiagnostics local;
  coop::CoopDiagnostics& d = diag ? *diag : local;
  const LandmarkUpdate u = coop::initialize(p.robot, p.human, o, &d);
  ScorerScore s;
  const MatchScore m = score(p, u, o.min_parallax_rad, tol_px);
  s.initialized = m.initialized, s.correct = m.correct, s.eligible = m.eligible,
  s.eligible_correct = m.eligible_correct;
  s.features = static_cast<long long>(u.matches.size());
  s.ms = d.timings.total_ms;
  for (std::size_t i = 0; i < u.matches.size(); ++i) {
    if (u.matches[i].status != MatchStatus::kInitialized || !p.truth[i].seen2 || !p.truth[i].judged) continue;
    const double e = (u.matches[i].uv_second - p.truth[i].uv2).norm();
    if (e <= tol_px) s.subpixel_errors.push_back(e);
  }
  return s;
}

inline ScorerScore evaluate(const std::vector<SimPair>& pairs, const coop::CoopOptions& o, double tol_px = 2.0) {
  ScorerScore total;
  for (const auto& p : pairs) total.add(evaluate_pair(p, o, tol_px));
  return total;
}

/// The synthetic pairs of a scenario: for each (seed, frame), robot and human at the same
/// frame, `features` features with σ_ρ = rel_sigma·ρ, the human's true pose.
inline std::vector<SimPair> scenario_pairs(const std::string& path,
                                           const std::vector<std::pair<std::uint64_t, int>>& seed_frames,
                                           const coop::DescribeOptions& describe, int features = 100,
                                           double rel_sigma = 0.3, bool reported = false) {
  auto file = config::load_scenario(path);
  std::vector<SimPair> out;
  std::uint64_t last_seed = ~0ull;
  std::shared_ptr<const sim::Renderer> renderer;
  for (const auto& [seed, frame] : seed_frames) {
    if (seed != last_seed || !renderer) {
      file.scenario.seed = seed;
      renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
      last_seed = seed;
    }
    SimPairOptions so;
    so.robot_frame = so.human_frame = frame;
    so.max_features = features;
    so.rel_sigma = rel_sigma;
    so.seed = seed * 1000 + static_cast<std::uint64_t>(frame);
    so.reported_human_pose = reported;
    out.push_back(make_sim_pair(file.scenario, renderer, so, describe));
  }
  return out;
}

/// The office pairs of AccuracyOffice: seeds 1–5, frames 60·seed and 60·seed + 300.
inline std::vector<std::pair<std::uint64_t, int>> office_seed_frames() {
  std::vector<std::pair<std::uint64_t, int>> v;
  for (std::uint64_t s = 1; s <= 5; ++s) {
    v.emplace_back(s, 60 * static_cast<int>(s));
    v.emplace_back(s, 60 * static_cast<int>(s) + 300);
  }
  return v;
}

}  // namespace parallax::test
