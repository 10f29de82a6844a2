#pragma once
/// Fault injection for the robots' defence against wrong matches (docs/method.md,
/// "Cooperation that never hurts"): a fraction of an update's initialized matches is replaced
/// by wrong pixels drawn along each feature's own search segment, at least min_px from the
/// match, and re-triangulated — a wrong match as confident as a right one (its cost and view
/// are kept). The choice and the pixels come from a fixed seed mixed with (robot, keyframe,
/// feature), so a deterministic run corrupts the same matches every time. Off by default; it
/// exists to prove the fusion, and evaluation tells the corrupted matches apart
/// (matches.csv `corrupted`).
#include <cstdint>
#include <string>
#include <vector>

#include "parallax/coop/initializer.hpp"

namespace parallax::coop {

struct CorruptionOptions {
  double fraction = 0.0;  ///< of the initialized matches, in [0, 1]
  std::uint64_t seed = 1;
  double min_px = 2.0;  ///< a wrong pixel is at least this far from the match
  /// Empty when valid; else one sentence naming the field.
  std::string validate() const;
};

/// Corrupts matches of `update` (the answer to `robot`, with the diagnostics initialize() gave
/// for it) in place; returns the feature ids corrupted. A match whose segment is too short for
/// a pixel min_px away, or whose redrawn triangulation fails (behind a camera, parallel rays)
/// 16 times, is left as it was.
std::vector<FeatureId> corrupt_matches(LandmarkUpdate& update, const RobotKeyframe& robot,
                                       const CoopDiagnostics& diagnostics, const CorruptionOptions& options);

}  // namespace parallax::coop
