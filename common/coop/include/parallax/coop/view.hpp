#pragma once
/// A second view ready for matching (docs/method.md, "The common region"): its camera, its
/// pose (as reported, then as aligned), the common region with the robot keyframe, and the
/// per-image data the scorers read, computed once per image.
#include <memory>

#include <opencv2/core/mat.hpp>

#include "parallax/coop/options.hpp"
#include "parallax/coop/polytope.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

/// What the scorers need of a second-view image. A service that answers many robot
/// keyframes against one human keyframe prepares it once, when the keyframe arrives.
struct ViewImage {
  cv::Mat gray;      ///< CV_8UC1, the image as received
  cv::Mat smoothed;  ///< BRIEF's smoothed image (CV_32F; ScorerKind::kBrief)
};

/// Fills what `options.scorer` and the verifications need (the others stay empty). Throws
/// std::invalid_argument for an empty or non-CV_8UC1 image.
ViewImage prepare_view_image(const cv::Mat& gray, const CoopOptions& options);
/// Does `image` hold what `options` needs for a gray image of the given size?
bool view_image_fits(const ViewImage& image, const CoopOptions& options, int width, int height);

struct PreparedView {
  geometry::Camera camera;
  PoseWithCovariance pose;
  CommonRegion region;
  std::shared_ptr<const ViewImage> image;
};

}  // namespace parallax::coop
