#pragma once
/// One robot feature against one prepared second view, through the matcher's stages
/// (docs/method.md): search band (search_band.hpp) → stretches and their local maps
/// (local_map.hpp) → costs along the band (candidate_search.hpp, scorer.hpp) → best and
/// second best (uniqueness.hpp) → thresholds → sub-pixel refinement and verification
/// (refine.hpp, patch_warp.hpp; back-match) → triangulation (triangulation.hpp).
/// A matcher holds scratch buffers and timings: one per thread.
#include <memory>

#include "parallax/coop/candidate_search.hpp"
#include "parallax/coop/initializer.hpp"
#include "parallax/coop/scorer.hpp"
#include "parallax/coop/uniqueness.hpp"

namespace parallax::coop {

struct MatchOutcome {
  MatchStatus status = MatchStatus::kInvalidFeature;
  FeatureDiagnostics diag;
  LandmarkMatch match;
};

/// The robot keyframe's own image data for the back-match (CoopOptions::back_match).
struct RobotImage {
  cv::Mat gray;
  bool empty() const { return gray.empty(); }
};
RobotImage prepare_robot_image(const RobotKeyframe& robot, const CoopOptions& options);

class FeatureMatcher {
 public:
  FeatureMatcher(const RobotKeyframe& robot, const geometry::Camera& cam1, const CoopOptions& o,
                 const vision::Brief& brief, const RobotImage& robot_image, CoopTimings& timings);

  MatchOutcome run(const KeyframeFeature& f, const PreparedView& view);

 private:
  /// Thresholds, refinement and verification of the best candidate; sets uv_second.
  MatchStatus accept(const KeyframeFeature& f, const PreparedView& view, const SearchBand& band,
                     const Stretches& stretches, const Uniqueness& u, MatchOutcome& out);
  bool back_match(const KeyframeFeature& f, const PreparedView& view, const Vec2& uv2, const Mat2& A) const;
  MatchStatus triangulate_match(const KeyframeFeature& f, const PreparedView& view, MatchOutcome& out);

  const RobotKeyframe& robot_;
  const geometry::Camera& cam1_;
  const CoopOptions& o_;
  const RobotImage& robot_image_;
  CoopTimings& timings_;
  Vec3 c1_;
  std::unique_ptr<Scorer> scorer_;
  CandidateScratch scratch_;
  UniquenessScratch uscratch_;
  BandCosts costs_;
};

}  // namespace parallax::coop
