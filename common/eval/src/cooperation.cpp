#include "parallax/eval/cooperation.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace parallax::eval {

namespace {

using Key = std::tuple<long long, long long, long long>;
Key key_of(const LandmarkRecord& l) {
  return Key{l.birth_frame, std::llround(l.birth_u * 1000.0), std::llround(l.birth_v * 1000.0)};
}
bool scored(const LandmarkRecord& l) {
  return std::isfinite(l.depth) && std::isfinite(l.gt_depth) && l.gt_depth > 0.0 && std::isfinite(l.birth_u) &&
         std::isfinite(l.birth_v) && std::abs(l.birth_u) < 1e9 && std::abs(l.birth_v) < 1e9;
}

/// (id → age → |error|, σ) of a run's convergence samples.
using History = std::map<FeatureId, std::map<int, std::pair<double, double>>>;
History history_of(const std::vector<ConvergenceSample>& samples) {
  History h;
  for (const auto& s : samples) h[s.id][s.age] = {s.depth_error, s.depth_sigma};
  return h;
}

/// First age with σ < 5 % of the depth (depth = truth + error); +∞ if none.
double frames_to_5pct(const History& h, const LandmarkRecord& l) {
  const auto it = h.find(l.id);
  if (it == h.end()) return std::numeric_limits<double>::infinity();
  for (const auto& [age, v] : it->second) {
    const double depth = l.gt_depth + v.first;
    if (std::isfinite(depth) && depth > 0 && std::isfinite(v.second) && v.second < 0.05 * depth) return age;
  }
  return std::numeric_limits<double>::infinity();
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

CooperationComparison compare_cooperation(const std::vector<LandmarkRecord>& coop,
                                          const std::vector<ConvergenceSample>& coop_convergence,
                                          const std::vector<LandmarkRecord>& solo,
                                          const std::vector<ConvergenceSample>& solo_convergence,
                                          const std::vector<int>& ages) {
  CooperationComparison c;
  c.all = paired_depth_errors(coop, solo);
  std::multimap<Key, const LandmarkRecord*> in_solo;
  for (const auto& l : solo) {
    if (scored(l)) in_solo.emplace(key_of(l), &l);
  }
  std::vector<std::pair<const LandmarkRecord*, const LandmarkRecord*>> pairs;
  for (const auto& l : coop) {
    if (!scored(l)) continue;
    const auto it = in_solo.find(key_of(l));
    if (it == in_solo.end()) continue;
    pairs.emplace_back(&l, it->second);
    in_solo.erase(it);
  }
  const History hc = history_of(coop_convergence), hs = history_of(solo_convergence);
  for (int age : ages) {
    AgeDepthError e;
    e.age = age;
    double sc = 0, ss = 0;
    for (const auto& [a, b] : pairs) {
      const auto ia = hc.find(a->id), ib = hs.find(b->id);
      if (ia == hc.end() || ib == hs.end()) continue;
      const auto ja = ia->second.find(age), jb = ib->second.find(age);
      if (ja == ia->second.end() || jb == ib->second.end()) continue;
      if (!std::isfinite(ja->second.first) || !std::isfinite(jb->second.first)) continue;
      sc += std::abs(ja->second.first);
      ss += std::abs(jb->second.first);
      ++e.pairs;
    }
    if (e.pairs > 0) e.coop_m = sc / static_cast<double>(e.pairs), e.solo_m = ss / static_cast<double>(e.pairs);
    c.at_age.push_back(e);
  }
  {
    double sc = 0, ss = 0;
    for (const auto& [a, b] : pairs) {
      if (std::isfinite(a->deleted_frame) || std::isfinite(b->deleted_frame)) continue;
      sc += std::abs(a->depth - a->gt_depth);
      ss += std::abs(b->depth - b->gt_depth);
      ++c.final_map.pairs;
    }
    if (c.final_map.pairs > 0) {
      c.final_map.a_mean_m = sc / static_cast<double>(c.final_map.pairs);
      c.final_map.b_mean_m = ss / static_cast<double>(c.final_map.pairs);
    }
  }
  std::vector<double> fc, fs;
  for (const auto& [a, b] : pairs) {
    fc.push_back(frames_to_5pct(hc, *a));
    fs.push_back(frames_to_5pct(hs, *b));
  }
  c.coop_frames_to_5pct = median(fc);
  c.solo_frames_to_5pct = median(fs);
  c.coop_landmarks = coop.size();
  for (const auto& l : coop) {
    if (std::isfinite(l.coop_frame)) ++c.with_coop_update;
    if (l.coop_reverts > 0) ++c.with_reverted_update;
  }
  return c;
}

}  // namespace parallax::eval
