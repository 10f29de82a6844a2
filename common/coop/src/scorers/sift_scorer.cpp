// SIFT (ScorerKind::kSift): OpenCV's descriptor at each candidate, with the scale and rotation
// of the stretch's local map, against the robot's upright descriptor (keyframe sift_size).
// OpenCV builds a Gaussian pyramid per compute() call, so each call works on a crop of image 2
// around the pixels asked for.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "scorers.hpp"

#include "parallax/coop/sift.hpp"

namespace parallax::coop {

SiftScorer::SiftScorer(const CoopOptions& o) : o_(o), sift_(make_sift()) {}

bool SiftScorer::prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) {
  image_ = view.image.get();
  feature_ = &f;
  if (f.sift.size() != kSiftBytes) return false;
  maps_.resize(static_cast<std::size_t>(stretches.size()));
  usable_.assign(static_cast<std::size_t>(stretches.size()), 0);
  bool any = false;
  for (int k = 0; k < stretches.size(); ++k) {
    const auto& A = stretches.stretches[static_cast<std::size_t>(k)].map;
    const bool ok = A && A->allFinite() && A->determinant() > 0 && map_scale(*A) > 1.0 / 8 && map_scale(*A) < 8.0;
    maps_[static_cast<std::size_t>(k)] = ok ? *A : Mat2::Identity();
    usable_[static_cast<std::size_t>(k)] = ok;
    any = any || ok;
  }
  return any;
}

void SiftScorer::score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) {
  cost.assign(px.size(), -1.0);
  ok.assign(px.size(), 0);
  if (px.empty() || !usable_[static_cast<std::size_t>(k)]) return;
  const Mat2& A = maps_[static_cast<std::size_t>(k)];
  const SiftKeypointShape shape = sift_shape(o_.sift.keypoint_size, A);
  const cv::Mat& g = image_->gray;
  // Crop around the pixels, with the descriptor's support and the pyramid's blur margin.
  double x0 = px[0].x(), x1 = x0, y0 = px[0].y(), y1 = y0;
  for (const auto& q : px)
    x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
  const int m = sift_support_radius(shape) + 8;
  const cv::Rect roi = cv::Rect(static_cast<int>(x0) - m, static_cast<int>(y0) - m,
                                static_cast<int>(x1 - x0) + 2 * m + 1, static_cast<int>(y1 - y0) + 2 * m + 1) &
                       cv::Rect(0, 0, g.cols, g.rows);
  kps_.clear();
  for (std::size_t i = 0; i < px.size(); ++i) {
    cv::KeyPoint kp = sift_keypoint(Vec2(px[i].x() - roi.x, px[i].y() - roi.y), shape);
    kp.class_id = static_cast<int>(i);
    kps_.push_back(kp);
  }
  sift_->compute(g(roi), kps_, desc_);
  for (int r = 0; r < desc_.rows && r < static_cast<int>(kps_.size()); ++r) {
    const auto i = static_cast<std::size_t>(kps_[static_cast<std::size_t>(r)].class_id);
    cost[i] = sift_distance(feature_->sift, desc_.ptr<std::uint8_t>(r));
    ok[i] = 1;
  }
}

}  // namespace parallax::coop
