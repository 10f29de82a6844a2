#pragma once
// The scorers behind coop::make_scorer (scorer.hpp); internal to parallax::coop.
#include <opencv2/features2d.hpp>

#include "parallax/coop/patch_warp.hpp"
#include "parallax/coop/scorer.hpp"

namespace parallax::coop {

/// Rotation part of a 2×2 map: R(atan2(A₁₀, A₀₀)).
inline Mat2 rotation_part(const Mat2& A) {
  const double a = std::atan2(A(1, 0), A(0, 0));
  Mat2 R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return R;
}

class BriefScorer final : public Scorer {
 public:
  BriefScorer(const CoopOptions& o, const vision::Brief& brief);
  bool prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) override;
  void score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) override;
  double max_cost() const override { return o_.max_cost; }
  double uniqueness_ratio() const override { return o_.uniqueness_ratio; }
  double coarse_keep() const override;
  double border() const override { return brief_.radius(); }
  Mat2 map(int k) const override { return maps_[static_cast<std::size_t>(k)]; }

 private:
  const CoopOptions& o_;
  const vision::Brief& brief_;
  const cv::Mat* smoothed_ = nullptr;
  std::vector<Mat2> maps_;
  std::vector<const Descriptor*> refs_;
  std::vector<Descriptor> descs_;
};

class PatchNccScorer final : public Scorer {
 public:
  explicit PatchNccScorer(const CoopOptions& o);
  bool prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) override;
  void score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) override;
  double max_cost() const override { return 1.0 - o_.ncc.min_ncc; }
  double uniqueness_ratio() const override { return o_.ncc.uniqueness_ratio; }
  double coarse_keep() const override { return max_cost() / uniqueness_ratio() + o_.ncc.coarse_margin; }
  double border() const override { return ncc_border(o_.ncc.window); }
  Mat2 map(int k) const override { return templates_[static_cast<std::size_t>(k)].map; }
  cv::Mat template_of(int k) const override;
  std::optional<Mat2> map_at(int k, const Vec2& px) const override;

 private:
  const CoopOptions& o_;
  const ViewImage* image_ = nullptr;
  std::vector<WarpedTemplate> templates_, templates_ray_;  ///< per stretch: axis- and ray-facing surface
};

class SiftScorer final : public Scorer {
 public:
  explicit SiftScorer(const CoopOptions& o);
  bool prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) override;
  void score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) override;
  double max_cost() const override { return o_.sift.max_distance; }
  double uniqueness_ratio() const override { return o_.sift.uniqueness_ratio; }
  double coarse_keep() const override { return max_cost() / uniqueness_ratio() + o_.sift.coarse_margin; }
  double border() const override { return 1.0; }
  Mat2 map(int k) const override { return maps_[static_cast<std::size_t>(k)]; }

 private:
  const CoopOptions& o_;
  cv::Ptr<cv::SIFT> sift_;
  const ViewImage* image_ = nullptr;
  const KeyframeFeature* feature_ = nullptr;
  std::vector<Mat2> maps_;
  std::vector<std::uint8_t> usable_;  ///< stretch maps OpenCV's SIFT can describe with (scale in (1/8, 8))
  std::vector<cv::KeyPoint> kps_;
  cv::Mat desc_;
};

}  // namespace parallax::coop
