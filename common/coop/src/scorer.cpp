#include "parallax/coop/scorer.hpp"

#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "scorers/scorers.hpp"

#include "parallax/coop/patch_warp.hpp"
#include "parallax/coop/sift.hpp"

namespace parallax::coop {

const char* to_string(ScorerKind s) {
  switch (s) {
    case ScorerKind::kBrief: return "brief";
    case ScorerKind::kPatchNcc: return "patch_ncc";
    case ScorerKind::kSift: return "sift";
  }
  return "unknown";
}

bool scorer_from_string(const std::string& name, ScorerKind& out) {
  for (ScorerKind k : {ScorerKind::kBrief, ScorerKind::kPatchNcc, ScorerKind::kSift}) {
    if (name == to_string(k)) {
      out = k;
      return true;
    }
  }
  return false;
}

std::unique_ptr<Scorer> make_scorer(const CoopOptions& options, const vision::Brief& brief) {
  switch (options.scorer) {
    case ScorerKind::kBrief: return std::make_unique<BriefScorer>(options, brief);
    case ScorerKind::kPatchNcc: return std::make_unique<PatchNccScorer>(options);
    case ScorerKind::kSift: return std::make_unique<SiftScorer>(options);
  }
  throw std::invalid_argument("make_scorer: unknown scorer");
}

DescribeOptions describe_options(const CoopOptions& o) {
  DescribeOptions d;
  d.brief = o.brief;
  d.patch_side = o.scorer == ScorerKind::kPatchNcc || o.lk.enabled || o.back_match ? o.patch_side : 0;
  d.sift_size = o.scorer == ScorerKind::kSift ? o.sift.keypoint_size : 0.0;
  return d;
}

std::string scorer_input_problem(const RobotKeyframe& kf, const CoopOptions& o) {
  const bool patches = o.scorer == ScorerKind::kPatchNcc || o.lk.enabled;
  if (patches) {
    if (kf.patch_side == 0) return "patches missing: the matcher needs the robot's patches (robot keyframe_patch_side)";
    if (kf.patch_side < 9) return "patches too small: patch_side " + std::to_string(kf.patch_side) + " < 9";
  }
  if (o.scorer == ScorerKind::kSift && !(kf.sift_size > 0))
    return "sift missing: the matcher needs the robot's SIFT descriptors (robot keyframe_sift)";
  return {};
}

ViewImage prepare_view_image(const cv::Mat& gray, const CoopOptions& o) {
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("prepare_view_image: not a CV_8UC1 image");
  ViewImage v;
  v.gray = gray;
  if (o.scorer == ScorerKind::kBrief) v.smoothed = vision::Brief(o.brief).smooth(gray);
  return v;
}

bool view_image_fits(const ViewImage& v, const CoopOptions& o, int width, int height) {
  const cv::Size size(width, height);
  if (v.gray.size() != size || v.gray.type() != CV_8UC1) return false;
  if (o.scorer == ScorerKind::kBrief && v.smoothed.size() != size) return false;
  return true;
}

}  // namespace parallax::coop
