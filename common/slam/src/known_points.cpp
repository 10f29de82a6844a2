#include "parallax/slam/known_points.hpp"

namespace parallax::slam {

std::vector<KnownPoint> known_points_in_view(const geometry::Camera& camera, const geometry::SE3& T_w_c,
                                             const std::vector<Vec3>& points_w, const EkfOptions& options) {
  const geometry::SE3 T_c_w = T_w_c.inverse();
  std::vector<KnownPoint> out;
  for (const Vec3& p_w : points_w) {
    Vec2 uv;
    if (camera.project(T_c_w * p_w, uv) && camera.in_image(uv, options.patch_size)) out.push_back({p_w, uv});
  }
  return out;
}

}  // namespace parallax::slam
