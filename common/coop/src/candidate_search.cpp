#include "parallax/coop/candidate_search.hpp"

#include <algorithm>
#include <limits>

#include "parallax/geometry/rounding.hpp"

namespace parallax::coop {

namespace {

using geometry::round_to_int;

/// Scores the listed pixels (grouped by stretch) and sets their costs.
void evaluate(const std::vector<Vec2>& pixels, const std::vector<std::size_t>& which, const Stretches& stretches,
              Scorer& scorer, BandCosts& out, CandidateScratch& s) {
  const int n = stretches.size();
  for (int k = 0; k < n; ++k)
    s.group[static_cast<std::size_t>(k)].clear(), s.group_idx[static_cast<std::size_t>(k)].clear();
  for (std::size_t i : which) {
    const int k = stretches.of(pixels[i]);
    out.stretch[i] = k;
    s.group[static_cast<std::size_t>(k)].push_back(pixels[i]);
    s.group_idx[static_cast<std::size_t>(k)].push_back(i);
  }
  for (int k = 0; k < n; ++k) {
    const auto& g = s.group[static_cast<std::size_t>(k)];
    if (g.empty()) continue;
    scorer.score(k, g, s.gcost, s.gok);
    for (std::size_t j = 0; j < g.size(); ++j) {
      const std::size_t i = s.group_idx[static_cast<std::size_t>(k)][j];
      s.ok[i] = s.gok[j];
      if (s.gok[j]) {
        out.cost[i] = s.gcost[j];
        ++out.scored;
      }
    }
  }
}

/// c mod s == 0, remembered for the last coordinate of each axis (consecutive pixels share a
/// row or a column, and the division is the loop's cost otherwise).
struct Lattice {
  int stride, last = std::numeric_limits<int>::min();
  bool on = false;
  bool operator()(double c) {
    const int v = round_to_int(c);
    if (v != last) last = v, on = v % stride == 0;
    return on;
  }
};

}  // namespace

void search_band_costs(const SearchBand& band, const Stretches& stretches, Scorer& scorer, int stride, BandCosts& out,
                       CandidateScratch& s) {
  const std::vector<Vec2>& pixels = band.segment.pixels;
  const std::size_t npx = pixels.size();
  out.cost.assign(npx, -1.0);
  out.stretch.resize(npx);
  out.scored = 0;
  s.ok.assign(npx, 0);
  if (stride <= 1) {
    s.which.resize(npx);
    for (std::size_t i = 0; i < npx; ++i) s.which[i] = i;
    evaluate(pixels, s.which, stretches, scorer, out, s);
    return;
  }
  const Vec2 dir = band.segment.uv_far - band.segment.uv_near;
  const bool thin = !(band.band_px >= stride);
  const bool by_rows = std::abs(dir.y()) >= 0.5 * std::abs(dir.x());
  Lattice lattice_x{stride}, lattice_y{stride};
  s.which.clear();
  for (std::size_t i = 0; i < npx; ++i) {
    const Vec2& q = pixels[i];
    const bool coarse = thin ? (by_rows ? lattice_y(q.y()) : lattice_x(q.x())) : (lattice_x(q.x()) && lattice_y(q.y()));
    if (coarse) s.which.push_back(i);
  }
  evaluate(pixels, s.which, stretches, scorer, out, s);
  // Index of every band pixel, for the neighbourhoods: per row, the x-range of the band's
  // pixels (a long diagonal band's bounding box is ~20× its pixel count).
  int y0 = std::numeric_limits<int>::max(), y1 = std::numeric_limits<int>::min();
  for (const Vec2& q : pixels) y0 = std::min(y0, static_cast<int>(q.y())), y1 = std::max(y1, static_cast<int>(q.y()));
  const int bh = y1 - y0 + 1;
  s.row_lo.assign(static_cast<std::size_t>(bh), std::numeric_limits<int>::max());
  s.row_hi.assign(static_cast<std::size_t>(bh), std::numeric_limits<int>::min());
  for (const Vec2& q : pixels) {
    const auto r = static_cast<std::size_t>(static_cast<int>(q.y()) - y0);
    const int x = static_cast<int>(q.x());
    s.row_lo[r] = std::min(s.row_lo[r], x), s.row_hi[r] = std::max(s.row_hi[r], x);
  }
  s.row_start.resize(static_cast<std::size_t>(bh));
  std::size_t cells = 0;
  for (std::size_t r = 0; r < static_cast<std::size_t>(bh); ++r) {
    s.row_start[r] = cells;
    if (s.row_lo[r] <= s.row_hi[r]) cells += static_cast<std::size_t>(s.row_hi[r] - s.row_lo[r] + 1);
  }
  s.index.assign(cells, -1);
  for (std::size_t i = 0; i < npx; ++i) {
    const auto r = static_cast<std::size_t>(static_cast<int>(pixels[i].y()) - y0);
    s.index[s.row_start[r] + static_cast<std::size_t>(static_cast<int>(pixels[i].x()) - s.row_lo[r])] =
        static_cast<int>(i);
  }
  const double limit = scorer.coarse_keep();
  s.queued.assign(npx, 0);
  s.refine.clear();
  for (std::size_t i : s.which) {
    if (out.cost[i] < 0 || out.cost[i] > limit) continue;
    const int cx = static_cast<int>(pixels[i].x()), cy = static_cast<int>(pixels[i].y());
    for (int y = std::max(cy - stride + 1, y0); y <= std::min(cy + stride - 1, y1); ++y) {
      const auto r = static_cast<std::size_t>(y - y0);
      for (int x = std::max(cx - stride + 1, s.row_lo[r]); x <= std::min(cx + stride - 1, s.row_hi[r]); ++x) {
        const int j = s.index[s.row_start[r] + static_cast<std::size_t>(x - s.row_lo[r])];
        if (j >= 0 && out.cost[static_cast<std::size_t>(j)] < 0 && !s.ok[static_cast<std::size_t>(j)] &&
            !s.queued[static_cast<std::size_t>(j)]) {
          s.queued[static_cast<std::size_t>(j)] = 1;
          s.refine.push_back(static_cast<std::size_t>(j));
        }
      }
    }
  }
  evaluate(pixels, s.refine, stretches, scorer, out, s);
}

}  // namespace parallax::coop
