#pragma once
// Independent ground truth for the renderer tests: brute-force ray casting in double.
#include <limits>
#include <optional>
#include <vector>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/sim/world.hpp"

namespace parallax::sim::test {

struct Hit {
  double z = 0.0;  ///< depth along the camera z axis
  int polygon = -1;
};

/// Signed distance-like margin of p inside a convex planar polygon (> 0 inside, in metres).
inline double inside_margin(const Polygon& poly, const Vec3& n, const Vec3& p) {
  double m = std::numeric_limits<double>::infinity();
  const std::size_t k = poly.vertices_w.size();
  // Orientation: sign of n·((v1 − v0) × (v2 − v1)).
  const Vec3& a0 = poly.vertices_w[0];
  const Vec3& a1 = poly.vertices_w[1];
  const Vec3& a2 = poly.vertices_w[2];
  const double orient = n.dot((a1 - a0).cross(a2 - a1)) > 0 ? 1.0 : -1.0;
  for (std::size_t i = 0; i < k; ++i) {
    const Vec3& v0 = poly.vertices_w[i];
    const Vec3& v1 = poly.vertices_w[(i + 1) % k];
    const Vec3 e = (v1 - v0).normalized();
    m = std::min(m, orient * n.dot(e.cross(p - v0)));
  }
  return m;
}

/// Nearest polygon along the ray through pixel uv; `shrink` > 0 requires the hit to be at
/// least that far (m) inside the polygon, < 0 accepts hits that far outside.
inline std::optional<Hit> ray_cast(const std::vector<Polygon>& polys, const geometry::Camera& cam,
                                   const geometry::SE3& T_w_c, const Vec2& uv, double shrink, double near = 0.01) {
  Vec3 r;
  if (!cam.unproject(uv, r)) return std::nullopt;
  const Vec3 c = T_w_c.translation();
  const Vec3 d = T_w_c.rotation() * r;  // p_w = c + z·d, z = camera-frame depth
  std::optional<Hit> best;
  for (std::size_t i = 0; i < polys.size(); ++i) {
    const auto& P = polys[i];
    Vec3 n = Vec3::Zero();
    for (std::size_t k = 0; k < P.vertices_w.size(); ++k)
      n += P.vertices_w[k].cross(P.vertices_w[(k + 1) % P.vertices_w.size()]);
    n.normalize();
    const double denom = n.dot(d);
    if (std::abs(denom) < 1e-12) continue;
    const double z = n.dot(P.vertices_w[0] - c) / denom;
    if (z < near) continue;
    if (inside_margin(P, n, c + z * d) < shrink) continue;
    if (!best || z < best->z) best = Hit{z, static_cast<int>(i)};
  }
  return best;
}

}  // namespace parallax::sim::test
