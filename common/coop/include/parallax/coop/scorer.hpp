#pragma once
/// Stage 3 of the matcher (docs/method.md, "Scoring"): the cost of a candidate pixel of the
/// band in image 2 for one robot feature. A scorer is prepared once per (feature, view) with
/// the band's stretches (the local map of each), then asked for the costs of pixels of one
/// stretch at a time. Lower is better; each scorer has its own acceptance threshold and
/// uniqueness ratio (best ≤ ratio · second best). Scorers keep scratch buffers: one per
/// matching thread.
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "parallax/coop/initializer.hpp"
#include "parallax/coop/local_map.hpp"
#include "parallax/coop/options.hpp"
#include "parallax/coop/view.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::coop {

class Scorer {
 public:
  virtual ~Scorer() = default;

  /// Prepares feature f against `view` for the given stretches. false: f cannot be scored
  /// there (e.g. it carries no patch, or its patch does not cover the warped window at the
  /// scale image 2 sees it); the feature is then kInvalidFeature for this view.
  virtual bool prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) = 0;
  /// cost[i] for px[i] (integer pixels, all of stretch k); ok[i] = 0 where not computable.
  virtual void score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) = 0;

  virtual double max_cost() const = 0;          ///< a match needs best ≤ this
  virtual double uniqueness_ratio() const = 0;  ///< and best ≤ ratio · second best
  /// The coarse pass refines around coarse pixels with cost ≤ this (a candidate that could
  /// still become the best or the second best that decides uniqueness).
  virtual double coarse_keep() const = 0;
  /// Pixels kept free at the image edge for a candidate to be scorable.
  virtual double border() const = 0;
  /// The map the pairs or the template are warped with on stretch k (after the scorer's own
  /// scale selection); for diagnostics and the sub-pixel alignment.
  virtual Mat2 map(int k) const = 0;
  /// The prepared warped template of stretch k (CV_8UC1, side lk.window), for the Lucas–Kanade
  /// alignment; empty when the scorer has no image template (BRIEF, SIFT).
  virtual cv::Mat template_of(int k) const {
    (void)k;
    return {};
  }
  /// The full-resolution local map the verification should warp the robot's patch with at
  /// integer pixel px of stretch k: the surface hypothesis that scores px best (a scorer with
  /// several); std::nullopt: the stretch's map (Stretch::map).
  virtual std::optional<Mat2> map_at(int k, const Vec2& px) const {
    (void)k, (void)px;
    return std::nullopt;
  }
};

/// The scorer of options.scorer (BRIEF uses `brief`, which must outlive it).
std::unique_ptr<Scorer> make_scorer(const CoopOptions& options, const vision::Brief& brief);

/// What a robot must attach to its keyframes' features for these options: BRIEF always,
/// patches for the warped-patch scorer or the alignment, SIFT for the SIFT scorer.
DescribeOptions describe_options(const CoopOptions& options);
/// Whether the robot's keyframes must carry the robot image (the back-match).
inline bool needs_robot_image(const CoopOptions& options) {
  return options.back_match;
}

/// What a scorer needs from a robot feature, for a keyframe check before matching: BRIEF
/// always has its descriptor; kPatchNcc needs patch (or patch_half) of patch_side ≥ the
/// window; kSift needs the sift descriptor. Empty when usable; else the reason.
std::string scorer_input_problem(const RobotKeyframe& kf, const CoopOptions& options);

}  // namespace parallax::coop
