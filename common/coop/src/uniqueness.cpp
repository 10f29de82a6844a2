#include "parallax/coop/uniqueness.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "parallax/geometry/rounding.hpp"

namespace parallax::coop {

Uniqueness best_and_second(const Segment& seg, const std::vector<double>& cost, int radius_px, int basin_px,
                           UniquenessScratch& s, int candidates) {
  Uniqueness u;
  const std::size_t npx = seg.pixels.size();
  int best = -1;
  for (std::size_t i = 0; i < npx; ++i) {
    if (cost[i] < 0) continue;
    if (best < 0 || cost[i] < cost[static_cast<std::size_t>(best)]) best = static_cast<int>(i);
  }
  if (best < 0) return u;
  const Vec2 o = seg.uv_near;
  Vec2 d = seg.uv_far - seg.uv_near;
  d = d.norm() > 1e-9 ? Vec2(d.normalized()) : Vec2(1, 0);
  constexpr double kEmpty = std::numeric_limits<double>::infinity();
  int bmin = std::numeric_limits<int>::max(), bmax = std::numeric_limits<int>::min();
  s.bins.resize(npx);
  for (std::size_t i = 0; i < npx; ++i) {
    if (cost[i] < 0) continue;
    s.bins[i] = geometry::round_to_int((seg.pixels[i] - o).dot(d));
    bmin = std::min(bmin, s.bins[i]);
    bmax = std::max(bmax, s.bins[i]);
  }
  const int nb = bmax - bmin + 1;
  s.profile.assign(static_cast<std::size_t>(nb), kEmpty);
  for (std::size_t i = 0; i < npx; ++i) {
    if (cost[i] >= 0) {
      double& p = s.profile[static_cast<std::size_t>(s.bins[i] - bmin)];
      p = std::min(p, cost[i]);
    }
  }
  s.filtered.resize(static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    double m = s.profile[static_cast<std::size_t>(b)];
    if (b > 0) m = std::min(m, s.profile[static_cast<std::size_t>(b - 1)]);
    if (b + 1 < nb) m = std::min(m, s.profile[static_cast<std::size_t>(b + 1)]);
    s.filtered[static_cast<std::size_t>(b)] = m;
  }
  const auto& f = s.filtered;
  const int cap = basin_px > 0 ? basin_px : std::numeric_limits<int>::max();
  auto up = [&](int from, int to) {
    return f[static_cast<std::size_t>(to)] >= f[static_cast<std::size_t>(from)] &&
           f[static_cast<std::size_t>(to)] != kEmpty;
  };
  // Candidates one by one: each excludes its basin (bins [lo, hi]) and ±radius around it.
  std::vector<std::pair<int, int>> basins;
  std::vector<int> chosen{best};
  while (static_cast<int>(chosen.size()) <= std::max(candidates, 2)) {
    const int c = chosen.back();
    const int bb = s.bins[static_cast<std::size_t>(c)] - bmin;
    int lo = bb, hi = bb;
    while (lo > 0 && bb - lo < cap && up(lo, lo - 1)) --lo;
    while (hi + 1 < nb && hi - bb < cap && up(hi, hi + 1)) ++hi;
    basins.emplace_back(lo, hi);
    if (static_cast<int>(chosen.size()) == std::max(candidates, 2)) break;
    int next = -1;
    for (std::size_t i = 0; i < npx; ++i) {
      if (cost[i] < 0) continue;
      bool excluded = false;
      for (std::size_t k = 0; k < chosen.size() && !excluded; ++k) {
        const Vec2 dd = (seg.pixels[i] - seg.pixels[static_cast<std::size_t>(chosen[k])]).cwiseAbs();
        const int b = s.bins[i] - bmin;
        excluded = std::max(dd.x(), dd.y()) <= radius_px || (b >= basins[k].first && b <= basins[k].second);
      }
      if (excluded) continue;
      if (next < 0 || cost[i] < cost[static_cast<std::size_t>(next)]) next = static_cast<int>(i);
    }
    if (next < 0) break;
    chosen.push_back(next);
  }
  u.best = best;
  u.best_cost = cost[static_cast<std::size_t>(best)];
  if (chosen.size() > 1) {
    u.second = chosen[1];
    u.second_cost = cost[static_cast<std::size_t>(u.second)];
  }
  u.ranked.assign(chosen.begin(), chosen.begin() + std::min<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(chosen.size()),
                                                                            std::max(candidates, 1)));
  return u;
}

}  // namespace parallax::coop
