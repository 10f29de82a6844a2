// Warped-patch ZNCC (ScorerKind::kPatchNcc): the robot's patch warped by each stretch's local
// map into a template of image 2, correlated at every candidate (patch_warp.hpp).
#include "scorers.hpp"

#include "parallax/coop/patch_warp.hpp"

namespace parallax::coop {

PatchNccScorer::PatchNccScorer(const CoopOptions& o) : o_(o) {}

bool PatchNccScorer::prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) {
  image_ = view.image.get();
  templates_.assign(static_cast<std::size_t>(stretches.size()), WarpedTemplate{});
  templates_ray_.assign(o_.ncc.ray_surface ? templates_.size() : 0, WarpedTemplate{});
  bool any = false;
  for (int k = 0; k < stretches.size(); ++k) {
    const Stretch& st = stretches.stretches[static_cast<std::size_t>(k)];
    WarpedTemplate& t = templates_[static_cast<std::size_t>(k)];
    if (st.map) any = warp_template(f, *st.map, o_.ncc.window, o_.ncc.min_pixels, o_.ncc.half_scale_below, t) || any;
    if (o_.ncc.ray_surface && st.map_ray) {
      WarpedTemplate& r = templates_ray_[static_cast<std::size_t>(k)];
      any = warp_template(f, *st.map_ray, o_.ncc.window, o_.ncc.min_pixels, o_.ncc.half_scale_below, r) || any;
    }
  }
  return any;
}

void PatchNccScorer::score(int k, const std::vector<Vec2>& px, std::vector<double>& cost,
                           std::vector<std::uint8_t>& ok) {
  const WarpedTemplate& t = templates_[static_cast<std::size_t>(k)];
  const WarpedTemplate* r = templates_ray_.empty() ? nullptr : &templates_ray_[static_cast<std::size_t>(k)];
  if (r && !r->valid) r = nullptr;
  cost.assign(px.size(), -1.0);
  ok.assign(px.size(), 0);
  if (!t.valid && !r) return;
  const int b = ncc_border(o_.ncc.window);
  const cv::Mat& g = image_->gray;
  for (std::size_t i = 0; i < px.size(); ++i) {
    const int x = static_cast<int>(px[i].x()), y = static_cast<int>(px[i].y());
    if (x < b || y < b || x > g.cols - 1 - b || y > g.rows - 1 - b) continue;
    double z = t.valid ? zncc_at(t, g, x, y) : -1.0;
    if (r) z = std::max(z, zncc_at(*r, g, x, y));
    cost[i] = 1.0 - z;
    ok[i] = 1;
  }
}

std::optional<Mat2> PatchNccScorer::map_at(int k, const Vec2& px) const {
  const WarpedTemplate& t = templates_[static_cast<std::size_t>(k)];
  const WarpedTemplate* r = templates_ray_.empty() ? nullptr : &templates_ray_[static_cast<std::size_t>(k)];
  if (!r || !r->valid) return t.valid ? std::optional<Mat2>(t.map) : std::nullopt;
  if (!t.valid) return r->map;
  const int b = ncc_border(o_.ncc.window);
  const cv::Mat& g = image_->gray;
  const int x = static_cast<int>(px.x()), y = static_cast<int>(px.y());
  if (x < b || y < b || x > g.cols - 1 - b || y > g.rows - 1 - b) return t.map;
  return zncc_at(*r, g, x, y) > zncc_at(t, g, x, y) ? r->map : t.map;
}

cv::Mat PatchNccScorer::template_of(int k) const {
  const WarpedTemplate& t = templates_[static_cast<std::size_t>(k)];
  if (!t.valid) return {};
  cv::Mat m(t.side(), t.side(), CV_8UC1);
  for (int i = 0; i < t.side(); ++i)
    for (int j = 0; j < t.side(); ++j)
      m.at<std::uint8_t>(i, j) = static_cast<std::uint8_t>(t.values[static_cast<std::size_t>(i * t.stride + j)]);
  return m;
}

}  // namespace parallax::coop
