#pragma once
/// The local map from image 1 to image 2 predicted from the two poses (docs/method.md,
/// "Steering and scale"), and the stretches of a search band it is predicted for.
///
/// At a depth hypothesis z_c1 (camera-1 depth), the points behind uv1, uv1 + (2 px, 0) and
/// uv1 + (0, 2 px) on a plane through the point behind uv1 (by default at that same depth: a
/// surface fronto-parallel to camera 1; SurfaceFacing) are projected into image 2; the two
/// differences / 2 px are the columns of A (2×2): an image-1 offset d1 near uv1 appears as
/// A·d1 near the projection. Depth varies along a band, so the band is
/// split into up to 8 stretches (one per 64 pixels, uniform in inverse depth), each with the
/// map at the depth of its centre; every band pixel belongs to the stretch whose centre (in
/// image 2) is nearest.
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "parallax/coop/search_band.hpp"

namespace parallax::coop {

/// The surface the local map assumes through the point: facing camera 1's optical axis (the
/// plane z_c1 = const, fronto-parallel), or facing camera 1's centre (the plane perpendicular
/// to the feature's ray: the initial normal of a locally planar patch feature, Molton,
/// Davison & Reid, BMVC 2004). They differ by the ray's angle off the axis.
enum class SurfaceFacing : std::uint8_t { kAxis = 0, kRay = 1 };

/// A at camera-1 depth z_c1 (see the file comment) for a surface facing `facing`; std::nullopt
/// if z_c1 ≤ 0 or a point does not (un)project.
std::optional<Mat2> predict_local_map(const Vec2& uv1, double z_c1, const geometry::Camera& cam1,
                                      const geometry::Camera& cam2, const geometry::SE3& T_c2_c1,
                                      SurfaceFacing facing = SurfaceFacing::kAxis);

struct Stretch {
  Vec2 centre = Vec2::Constant(1e18);  ///< projection of the stretch's centre point (1e18: none)
  double depth = 0.0;                  ///< depth along the ray of the centre point
  std::optional<Mat2> map;             ///< predicted A there (SurfaceFacing::kAxis)
  std::optional<Mat2> map_ray;         ///< the same for a surface facing camera 1 along the ray (kRay)
};

struct Stretches {
  std::vector<Stretch> stretches;
  /// Index of the stretch a pixel belongs to: the nearest centre, the first of equals (the
  /// 8 padded squared distances are computed side by side).
  int of(const Vec2& q) const {
    const double px = q.x(), py = q.y();
    alignas(32) double d[8];
    for (int k = 0; k < 8; ++k) d[k] = (px - cx_[k]) * (px - cx_[k]) + (py - cy_[k]) * (py - cy_[k]);
    double m = d[0];
    for (int k = 1; k < 8; ++k) m = std::min(m, d[k]);
    int kb = 0;
    while (kb < 7 && d[kb] != m) ++kb;
    return kb;
  }
  int size() const { return static_cast<int>(stretches.size()); }
  void index();  ///< fills the padded centre arrays from `stretches` (≤ 8)

 private:
  alignas(32) std::array<double, 8> cx_{}, cy_{};
};

/// The stretches of a band for feature pixel uv1 (robot camera T_w_c1) against camera 2.
Stretches make_stretches(const SearchBand& band, const Vec2& uv1, const geometry::Camera& cam1,
                         const geometry::SE3& T_w_c1, const geometry::Camera& cam2, const geometry::SE3& T_w_c2);

/// √|det A|: the factor by which image 2 sees the feature's neighbourhood.
inline double map_scale(const Mat2& A) {
  return std::sqrt(std::abs(A.determinant()));
}

}  // namespace parallax::coop
