#include "parallax/slam/keyframe.hpp"

#include <algorithm>
#include <cmath>

namespace parallax::slam {

RobotKeyframe select_keyframe(const MonoSlam& slam, AgentId robot_id, KeyframeSeq seq, const KeyframeSelection& o) {
  RobotKeyframe kf;
  kf.robot_id = robot_id;
  kf.seq = seq;
  kf.stamp = slam.last_stamp();
  kf.intrinsics = slam.camera().intrinsics();
  kf.pose = slam.pose();
  if (!slam.initialized()) return kf;
  const State& s = slam.state();
  std::vector<std::pair<double, const TrackedFeature*>> converged;  // (σ_d/d, feature)
  for (const auto& tf : slam.tracked()) {
    if (!tf.inlier) continue;
    const int i = s.find(tf.id);
    if (i < 0) continue;
    // A cooperative depth still on probation is not an anchor: were it wrong, it would bias the
    // alignment of the next second view towards itself.
    const bool cooperative = slam.on_probation(tf.id);
    if (s.features()[i].param != FeatureParametrization::kInverseDepth) {
      const double d = (s.point(i) - s.r()).norm();
      if (d > 0 && !cooperative)
        converged.emplace_back(std::sqrt(std::max(0.0, s.point_covariance(i).trace())) / d, &tf);
      continue;
    }
    const Vec6 y = s.inverse_depth(i);
    if (!(y(5) > 0)) continue;
    if (s.sigma_rho(i) / y(5) <= o.sigma_ratio) {
      if (!cooperative) converged.emplace_back(s.sigma_rho(i) / y(5), &tf);
      continue;
    }
    KeyframeFeature f;
    f.id = tf.id;
    f.uv = tf.uv;
    f.parametrization = FeatureParametrization::kInverseDepth;
    f.inverse_depth = y;
    f.inverse_depth_cov = s.inverse_depth_covariance(i);
    f.p_w = s.point(i);
    f.p_w_cov = s.point_covariance(i);
    kf.features.push_back(f);
  }
  std::sort(converged.begin(), converged.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  if (o.anchor_candidates >= 0 && static_cast<int>(converged.size()) > o.anchor_candidates) {
    converged.resize(static_cast<std::size_t>(o.anchor_candidates));
  }
  for (const auto& [ratio, tf] : converged) {
    const int i = s.find(tf->id);
    KeyframeFeature f;
    f.id = tf->id;
    f.uv = tf->uv;
    f.anchor = true;
    f.p_w = s.point(i);
    f.p_w_cov = s.point_covariance(i);
    if (s.features()[i].param == FeatureParametrization::kInverseDepth) {
      f.parametrization = FeatureParametrization::kInverseDepth;
      f.inverse_depth = s.inverse_depth(i);
      f.inverse_depth_cov = s.inverse_depth_covariance(i);
    } else {
      f.parametrization = FeatureParametrization::kXyz;
    }
    kf.features.push_back(f);
  }
  return kf;
}

}  // namespace parallax::slam
