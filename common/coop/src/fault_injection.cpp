#include "parallax/coop/fault_injection.hpp"

#include <cmath>
#include <random>

namespace parallax::coop {

std::string CorruptionOptions::validate() const {
  if (!(fraction >= 0.0 && fraction <= 1.0)) return "corrupt_fraction must be in [0, 1]";
  if (!(min_px >= 0.0) || !std::isfinite(min_px)) return "corrupt_min_px must be >= 0";
  return {};
}

std::vector<FeatureId> corrupt_matches(LandmarkUpdate& update, const RobotKeyframe& robot, const CoopDiagnostics& diag,
                                       const CorruptionOptions& o) {
  std::vector<FeatureId> corrupted;
  if (!(o.fraction > 0.0)) return corrupted;
  const geometry::Camera cam1(robot.intrinsics);
  for (std::size_t i = 0; i < update.matches.size() && i < diag.features.size() && i < robot.features.size(); ++i) {
    LandmarkMatch& m = update.matches[i];
    const FeatureDiagnostics& fd = diag.features[i];
    if (m.status != MatchStatus::kInitialized || !fd.has_segment || m.view_index < 0 ||
        m.view_index >= static_cast<int>(update.views.size())) {
      continue;
    }
    // One generator per (seed, robot, keyframe, feature): the same choice whatever the order.
    std::seed_seq seq{static_cast<std::uint32_t>(o.seed),
                      static_cast<std::uint32_t>(o.seed >> 32),
                      static_cast<std::uint32_t>(update.robot_id),
                      static_cast<std::uint32_t>(update.keyframe_seq),
                      static_cast<std::uint32_t>(update.keyframe_seq >> 32),
                      static_cast<std::uint32_t>(m.feature_id),
                      static_cast<std::uint32_t>(m.feature_id >> 32)};
    std::mt19937_64 rng(seq);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    if (u01(rng) >= o.fraction) continue;
    const Vec2 a = fd.uv_near, b = fd.uv_far;
    if (!a.allFinite() || !b.allFinite() || (b - a).norm() < 2.0 * o.min_px) continue;
    const SecondView& view = update.views[static_cast<std::size_t>(m.view_index)];
    const geometry::Camera cam2(view.intrinsics);
    for (int attempt = 0; attempt < 16; ++attempt) {
      const Vec2 uv = a + u01(rng) * (b - a);
      if ((uv - m.uv_second).norm() < o.min_px || !cam2.in_image(uv)) continue;
      TriangulationInput in;
      in.uv1 = robot.features[i].uv;
      in.uv2 = uv;
      in.pose1 = robot.pose;
      in.pose2 = view.pose;
      const Triangulation tri = triangulate(cam1, cam2, in);
      if (!tri.ok || tri.behind) continue;
      m.uv_second = uv;
      m.p_w = tri.p_w;
      m.p_w_cov = tri.cov;
      m.parallax_rad = tri.parallax_rad;
      corrupted.push_back(m.feature_id);
      break;
    }
  }
  return corrupted;
}

}  // namespace parallax::coop
