#include "parallax/coop/local_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace parallax::coop {

std::optional<Mat2> predict_local_map(const Vec2& uv1, double z, const geometry::Camera& cam1,
                                      const geometry::Camera& cam2, const geometry::SE3& T_c2_c1,
                                      SurfaceFacing facing) {
  constexpr double kStep = 2.0;  // px
  Vec3 r0, rx, ry;
  if (!(z > 0) || !cam1.unproject(uv1, r0) || !cam1.unproject(uv1 + Vec2(kStep, 0), rx) ||
      !cam1.unproject(uv1 + Vec2(0, kStep), ry)) {
    return std::nullopt;
  }
  // The plane through P = z·r0 with normal n: the optical axis (z = const, r = (x, y, 1) meets
  // it at λ = z), or the ray, n = r0/‖r0‖ (λ = (n·P)/(n·r) = z·(r0·r0)/(r0·r)).
  const Vec3 P = z * r0;
  auto on_plane = [&](const Vec3& r, Vec3& X) {
    if (facing == SurfaceFacing::kAxis) {
      X = z * r;
      return true;
    }
    const double den = r0.dot(r);
    if (!(den > 0)) return false;
    X = (z * r0.squaredNorm() / den) * r;
    return true;
  };
  Vec3 Px, Py;
  if (!on_plane(rx, Px) || !on_plane(ry, Py)) return std::nullopt;
  Vec2 a, bx, by;
  if (!cam2.project(T_c2_c1 * P, a) || !cam2.project(T_c2_c1 * Px, bx) || !cam2.project(T_c2_c1 * Py, by)) {
    return std::nullopt;
  }
  Mat2 A;
  A.col(0) = (bx - a) / kStep;
  A.col(1) = (by - a) / kStep;
  return A;
}

void Stretches::index() {
  for (int k = 0; k < 8; ++k) {
    const bool on = k < size();
    cx_[static_cast<std::size_t>(k)] =
        on ? stretches[static_cast<std::size_t>(k)].centre.x() : std::numeric_limits<double>::infinity();
    cy_[static_cast<std::size_t>(k)] =
        on ? stretches[static_cast<std::size_t>(k)].centre.y() : std::numeric_limits<double>::infinity();
  }
}

Stretches make_stretches(const SearchBand& band, const Vec2& uv1, const geometry::Camera& cam1,
                         const geometry::SE3& T_w_c1, const geometry::Camera& cam2, const geometry::SE3& T_w_c2) {
  Stretches out;
  const std::size_t npx = band.segment.pixels.size();
  const int n = static_cast<int>(std::clamp<std::size_t>(npx / 64, 1, 8));
  const double s_near = 1.0 / std::max(band.interval.t0, 1e-9);
  const double s_far = std::isfinite(band.interval.t1) ? 1.0 / band.interval.t1 : 0.0;
  const geometry::SE3 T_c1_w = T_w_c1.inverse();
  const geometry::SE3 T_c2_w = T_w_c2.inverse();
  const geometry::SE3 T_c2_c1 = T_c2_w * T_w_c1;
  out.stretches.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    Stretch& st = out.stretches[static_cast<std::size_t>(k)];
    const double s = s_near + (s_far - s_near) * (k + 0.5) / n;
    st.depth = s > 1e-9 ? 1.0 / s : 1e9;
    const Vec3 P_w = band.ray.at(st.depth);
    const double z_c1 = (T_c1_w * P_w).z();
    st.map = predict_local_map(uv1, z_c1, cam1, cam2, T_c2_c1, SurfaceFacing::kAxis);
    st.map_ray = predict_local_map(uv1, z_c1, cam1, cam2, T_c2_c1, SurfaceFacing::kRay);
    if (!cam2.project(T_c2_w * P_w, st.centre)) st.centre = Vec2::Constant(1e18);
  }
  out.index();
  return out;
}

}  // namespace parallax::coop
