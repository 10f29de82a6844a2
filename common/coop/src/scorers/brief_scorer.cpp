// Steered BRIEF (ScorerKind::kBrief): the seed's descriptor, pairs mapped by the local map.
#include <Eigen/SVD>

#include "scorers.hpp"

namespace parallax::coop {

BriefScorer::BriefScorer(const CoopOptions& o, const vision::Brief& brief) : o_(o), brief_(brief) {}

bool BriefScorer::prepare(const KeyframeFeature& f, const Stretches& stretches, const PreparedView& view) {
  smoothed_ = &view.image->smoothed;
  const int n = stretches.size();
  maps_.resize(static_cast<std::size_t>(n));
  refs_.assign(static_cast<std::size_t>(n), &f.descriptor);
  for (int k = 0; k < n; ++k) {
    const auto& pred = stretches.stretches[static_cast<std::size_t>(k)].map;
    Mat2 A = Mat2::Identity();
    if (pred) {
      A = *pred;
      // Scale selection: image 2 sees the neighbourhood at less than half_scale_below of the
      // robot's scale: compare the half-resolution descriptor, with the map from that image.
      if (f.has_descriptor_half && map_scale(A) < o_.half_scale_below) {
        refs_[static_cast<std::size_t>(k)] = &f.descriptor_half;
        A *= 2.0;
      }
      // Keep the patch reasonable: singular values within [1/4, 4] (else rotation only).
      const Eigen::JacobiSVD<Mat2> svd(A);
      const double smax = svd.singularValues()(0), smin = svd.singularValues()(1);
      if (!(smin > 0.25) || !(smax < 4.0) || !(A.determinant() > 0)) A = rotation_part(A);
    }
    if (o_.steering == Steering::kRotation) A = rotation_part(A);
    maps_[static_cast<std::size_t>(k)] = A;
  }
  return true;
}

void BriefScorer::score(int k, const std::vector<Vec2>& px, std::vector<double>& cost, std::vector<std::uint8_t>& ok) {
  brief_.describe_many_affine(*smoothed_, px, maps_[static_cast<std::size_t>(k)], descs_, ok);
  cost.resize(px.size());
  const Descriptor& ref = *refs_[static_cast<std::size_t>(k)];
  for (std::size_t i = 0; i < px.size(); ++i) cost[i] = ok[i] ? vision::Brief::distance(ref, descs_[i]) : -1.0;
}

double BriefScorer::coarse_keep() const {
  return o_.max_cost / o_.uniqueness_ratio + o_.coarse_margin_bits;
}

}  // namespace parallax::coop
