#include "parallax/coop/search_band.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace parallax::coop {

double perpendicular_sigma(const FeatureRay& ray, const RayInterval& in, const Segment& seg,
                           const geometry::Camera& cam2, const PoseWithCovariance& pose2,
                           const PoseWithCovariance* pose1) {
  const double s_mid = 0.5 * (1.0 / std::max(in.t0, 1e-9) + (std::isfinite(in.t1) ? 1.0 / in.t1 : 0.0));
  const Vec3 P = ray.at(s_mid > 1e-9 ? 1.0 / s_mid : 1e9);
  const Vec3 v = P - pose2.T_w_c.translation();
  Mat23 J_proj;
  Vec2 uv;
  if (!cam2.project(pose2.T_w_c.rotation().transpose() * v, uv, &J_proj)) return 0.0;
  const Mat26 J = J_proj * geometry::point_in_camera_pose_jacobian(pose2.T_w_c, v);
  Mat2 S = J * pose2.cov * J.transpose();
  if (pose1) {
    Eigen::Matrix<double, 3, 6> dP;  // ∂P/∂[δp₁; δθ₁]
    dP.leftCols<3>() = Mat3::Identity();
    dP.rightCols<3>() = -geometry::skew(P - pose1->T_w_c.translation());
    const Mat26 J1 = J_proj * pose2.T_w_c.rotation().transpose() * dP;
    S += J1 * pose1->cov * J1.transpose();
  }
  Vec2 dir = seg.uv_far - seg.uv_near;
  if (!(dir.norm() > 1e-9)) return std::sqrt(std::max(S.eigenvalues().real().maxCoeff(), 0.0));
  dir.normalize();
  const Vec2 n(-dir.y(), dir.x());
  return std::sqrt(std::max(n.dot(S * n), 0.0));
}

MatchStatus make_search_band(const KeyframeFeature& f, const geometry::Camera& cam1, const PoseWithCovariance& pose1,
                             const PreparedView& view, const CoopOptions& o, double border, SearchBand& out) {
  const Vec3 c1 = pose1.T_w_c.translation();
  out = SearchBand{};
  if (!f.uv.allFinite() || !cam1.in_image(f.uv)) return MatchStatus::kInvalidFeature;
  const auto ray = feature_ray(f, c1, o.k_sigma);
  if (!ray) return MatchStatus::kInvalidFeature;
  out.ray = *ray;
  auto interval = search_interval(*ray, view.region.polytope, o.search_mode);
  if (interval && o.clip_to_parallax_region) {
    interval = parallax_interval(*ray, *interval, c1, view.pose.T_w_c.translation(), o.min_parallax_rad);
  }
  if (!interval || interval->empty()) return MatchStatus::kOutsideCommonRegion;
  out.interval = *interval;
  const auto max_pixels = static_cast<std::size_t>(o.max_pixels_per_feature);
  auto seg = project_segment(*ray, *interval, view.camera, view.pose.T_w_c, o.epsilon_px, border, max_pixels);
  out.band_px = o.epsilon_px;
  const bool robot_band = o.robot_pose_band && !pose1.cov.isZero(0);
  if (seg && o.pose_band_k > 0 && (!view.pose.cov.isZero(0) || robot_band)) {
    // Widen the band by the projected uncertainty of the two cameras' poses across the
    // segment: ε' = ε + k·σ⊥ at the hypothesised depth.
    const double eps = o.epsilon_px + o.pose_band_k * perpendicular_sigma(*ray, *interval, *seg, view.camera, view.pose,
                                                                          robot_band ? &pose1 : nullptr);
    out.band_px = eps;
    if (eps > o.epsilon_px)
      seg = project_segment(*ray, *interval, view.camera, view.pose.T_w_c, eps, border, max_pixels);
  }
  if (!seg) return MatchStatus::kOutsideImage2;
  out.segment = std::move(*seg);
  if (out.segment.pixels.empty()) return MatchStatus::kOutsideImage2;
  return MatchStatus::kInitialized;
}

}  // namespace parallax::coop
