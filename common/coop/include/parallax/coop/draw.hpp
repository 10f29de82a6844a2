#pragma once
/// The picture of one cooperative match, as `parallax match --draw` writes it and as the
/// initializer agent keeps it for the run report (match.png): the robot keyframe image on the
/// left, one second-view image on the right, the common region's outline projected into both
/// (orange), each feature's search segment in image 2 (yellow), matched features joined by a
/// green line, every other feature circled in red in image 1 with its best candidate in
/// image 2 marked by the reason it was rejected (no match: magenta, ambiguous: orange,
/// unverified: cyan; a legend at the top of image 2), and a caption line.
#include <string>

#include <opencv2/core.hpp>

#include "parallax/coop/initializer.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

/// `update` and `diagnostics` are what initialize() returned for `robot` and the views given
/// to it; `view` is the index (into those views) of `second`, the view to draw. Segments are
/// drawn for the features whose deciding view is `view`, matches for those matched in it.
/// Both images must be CV_8UC1 (the robot keyframe must carry its image); throws
/// std::invalid_argument otherwise. Returns a CV_8UC3 image (w1 + w2) × max(h1, h2) plus a
/// 20-px caption band when `caption` is not empty.
cv::Mat draw_match(const RobotKeyframe& robot, const HumanKeyframe& second, int view, const LandmarkUpdate& update,
                   const CoopDiagnostics& diagnostics, const std::string& caption = {});

/// Index of the view (into update.views) that initialized the most features; -1 if none did.
int best_view(const LandmarkUpdate& update);

}  // namespace parallax::coop
