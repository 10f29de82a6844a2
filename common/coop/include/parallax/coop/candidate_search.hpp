#pragma once
/// Stage 2 of the matcher (docs/method.md, "Scoring"): the costs of the band's pixels,
/// coarse to fine. With stride s = 1 every pixel is scored. With s > 1 first every s-th
/// pixel — along the segment for a thin band (every s-th row, or column for a shallow
/// segment, |slope| < 1/2, so that each band pixel is within s − 1 of a coarse one and rows
/// stay whole for BRIEF's row batches), on an s×s lattice for a band widened by the pose
/// uncertainty — then every pixel within s − 1 (Chebyshev) of a coarse pixel whose cost is
/// at most Scorer::coarse_keep(): one that could still be the best, or the second best that
/// decides uniqueness.
#include <cstdint>
#include <vector>

#include "parallax/coop/local_map.hpp"
#include "parallax/coop/scorer.hpp"

namespace parallax::coop {

/// Costs of one band's pixels (parallel to SearchBand::segment.pixels).
struct BandCosts {
  std::vector<double> cost;  ///< < 0: not scored
  std::vector<int> stretch;  ///< stretch of each scored pixel
  long long scored = 0;      ///< pixels scored (descriptors computed)
};

/// Scratch buffers of search_band_costs, kept per matcher between features.
struct CandidateScratch {
  std::vector<std::uint8_t> ok, queued, gok;
  std::array<std::vector<Vec2>, 8> group;
  std::array<std::vector<std::size_t>, 8> group_idx;
  std::vector<double> gcost;
  std::vector<std::size_t> which, refine;
  std::vector<int> index, row_lo, row_hi;
  std::vector<std::size_t> row_start;
};

void search_band_costs(const SearchBand& band, const Stretches& stretches, Scorer& scorer, int stride, BandCosts& out,
                       CandidateScratch& scratch);

}  // namespace parallax::coop
