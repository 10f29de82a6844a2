#pragma once
/// Stage 4 of the matcher (docs/method.md, "Uniqueness"): the best candidate of a band and
/// the second best it must beat. Scored pixels are binned by their position along the
/// segment; the cost profile (per-bin minimum, min-filtered over ±1 bin against integer
/// noise) is walked outwards from the best bin while it does not decrease — at most
/// `basin_px` bins each way when basin_px > 0 — and the second best is the lowest cost outside
/// that basin and outside ±radius_px (Chebyshev) of the best pixel, over the whole band.
#include <vector>

#include "parallax/coop/search_space.hpp"

namespace parallax::coop {

struct Uniqueness {
  int best = -1;    ///< index into the band's pixels; -1: nothing scored
  int second = -1;  ///< -1: no competitor outside the basin
  double best_cost = -1.0, second_cost = -1.0;
  /// best, second, then the lowest cost outside the basins (and radii) of all before it:
  /// up to `candidates` pixel indices, cost ascending.
  std::vector<int> ranked;
};

struct UniquenessScratch {
  std::vector<int> bins;
  std::vector<double> profile, filtered;
};

Uniqueness best_and_second(const Segment& segment, const std::vector<double>& cost, int radius_px, int basin_px,
                           UniquenessScratch& scratch, int candidates = 2);

}  // namespace parallax::coop
