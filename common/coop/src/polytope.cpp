#include "parallax/coop/polytope.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace parallax::coop {

namespace {

/// Length scale of a set of planes (for relative tolerances): the largest |b|, at least 1.
double plane_scale(const std::vector<HalfSpace>& planes) {
  double s = 1.0;
  for (const auto& p : planes) s = std::max(s, std::abs(p.b));
  return s;
}

bool on_plane(const HalfSpace& p, const Vec3& x, double tol) {
  return std::abs(p.signed_distance(x)) <= tol;
}

}  // namespace

Polytope Polytope::intersection(const Polytope& a, const Polytope& b) {
  std::vector<HalfSpace> planes = a.planes_;
  planes.insert(planes.end(), b.planes_.begin(), b.planes_.end());
  return Polytope(std::move(planes));
}

bool Polytope::contains(const Vec3& x, double tol) const {
  for (const auto& p : planes_) {
    if (p.signed_distance(x) > tol) return false;
  }
  return true;
}

std::vector<Vec3> Polytope::vertices() const {
  std::vector<Vec3> out;
  const std::size_t n = planes_.size();
  const double scale = plane_scale(planes_);
  const double tol = 1e-9 * scale;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      for (std::size_t k = j + 1; k < n; ++k) {
        Mat3 A;
        A.row(0) = planes_[i].n.transpose();
        A.row(1) = planes_[j].n.transpose();
        A.row(2) = planes_[k].n.transpose();
        // Unit normals: |det| is the volume of the normals' parallelepiped; under 1e-10 the
        // planes are (nearly) parallel or share a line and give no vertex.
        const double det = A.determinant();
        if (!(std::abs(det) > 1e-10)) continue;
        const Vec3 x = A.inverse() * Vec3(planes_[i].b, planes_[j].b, planes_[k].b);
        if (!x.allFinite() || !contains(x, tol)) continue;
        const bool dup =
            std::any_of(out.begin(), out.end(), [&](const Vec3& v) { return (v - x).norm() <= 1e-7 * scale; });
        if (!dup) out.push_back(x);
      }
    }
  }
  return out;
}

std::optional<RayInterval> Polytope::clip_ray(const Vec3& o, const Vec3& d, double t_min, double t_max) const {
  double t0 = t_min, t1 = t_max;
  for (const auto& p : planes_) {
    const double nd = p.n.dot(d);
    const double dist = p.signed_distance(o);  // ≤ 0 inside
    if (std::abs(nd) < 1e-15) {
      if (dist > 0) return std::nullopt;  // parallel and outside
      continue;
    }
    const double t = -dist / nd;
    if (nd > 0) {
      t1 = std::min(t1, t);  // leaving through this plane
    } else {
      t0 = std::max(t0, t);  // entering
    }
    if (t0 > t1) return std::nullopt;
  }
  return RayInterval{t0, t1};
}

double Polytope::volume(const std::vector<HalfSpace>& planes, const std::vector<Vec3>& vertices) {
  if (vertices.size() < 4) return 0.0;
  Vec3 centre = Vec3::Zero();
  for (const auto& v : vertices) centre += v;
  centre /= static_cast<double>(vertices.size());
  const double tol = 1e-7 * plane_scale(planes);
  // Two pyramids can share a face plane (e.g. cameras displaced along x share the y-faces):
  // count each distinct plane once.
  std::vector<HalfSpace> distinct;
  for (const auto& p : planes) {
    const bool dup = std::any_of(distinct.begin(), distinct.end(), [&](const HalfSpace& q) {
      return (q.n - p.n).norm() < 1e-9 && std::abs(q.b - p.b) <= tol;
    });
    if (!dup) distinct.push_back(p);
  }
  double vol = 0.0;
  for (const auto& p : distinct) {
    std::vector<Vec3> face;
    for (const auto& v : vertices) {
      if (on_plane(p, v, tol)) face.push_back(v);
    }
    if (face.size() < 3) continue;
    Vec3 fc = Vec3::Zero();
    for (const auto& v : face) fc += v;
    fc /= static_cast<double>(face.size());
    // Order the face's vertices by angle around its centroid in the plane's frame.
    const Vec3 e1 = (face[0] - fc).normalized();
    const Vec3 e2 = p.n.cross(e1);
    std::sort(face.begin(), face.end(), [&](const Vec3& a, const Vec3& b) {
      return std::atan2((a - fc).dot(e2), (a - fc).dot(e1)) < std::atan2((b - fc).dot(e2), (b - fc).dot(e1));
    });
    Vec3 area2 = Vec3::Zero();
    for (std::size_t i = 0; i < face.size(); ++i) area2 += (face[i] - fc).cross(face[(i + 1) % face.size()] - fc);
    const double area = 0.5 * area2.norm();
    vol += area * std::abs(p.signed_distance(centre)) / 3.0;
  }
  return vol;
}

std::vector<std::pair<int, int>> Polytope::edges(const std::vector<HalfSpace>& planes,
                                                 const std::vector<Vec3>& vertices) {
  const double tol = 1e-7 * plane_scale(planes);
  std::vector<std::vector<int>> on(vertices.size());
  for (std::size_t v = 0; v < vertices.size(); ++v) {
    for (std::size_t p = 0; p < planes.size(); ++p) {
      if (on_plane(planes[p], vertices[v], tol)) on[v].push_back(static_cast<int>(p));
    }
  }
  std::vector<std::pair<int, int>> out;
  for (std::size_t a = 0; a < vertices.size(); ++a) {
    for (std::size_t b = a + 1; b < vertices.size(); ++b) {
      // Two vertices share an edge when they lie on two common planes that are not parallel.
      std::vector<int> common;
      std::set_intersection(on[a].begin(), on[a].end(), on[b].begin(), on[b].end(), std::back_inserter(common));
      bool edge = false;
      for (std::size_t i = 0; i < common.size() && !edge; ++i) {
        for (std::size_t j = i + 1; j < common.size() && !edge; ++j) {
          edge = planes[common[i]].n.cross(planes[common[j]].n).norm() > 1e-9;
        }
      }
      if (edge) out.emplace_back(static_cast<int>(a), static_cast<int>(b));
    }
  }
  return out;
}

double max_depth_for_parallax(const Vec3& c1, const Vec3& c2, double min_parallax_rad) {
  const double baseline = (c1 - c2).norm();
  if (!(baseline > 1e-12) || !(min_parallax_rad > 0.0)) return 0.0;
  return baseline / (2.0 * std::tan(0.5 * min_parallax_rad));
}

std::optional<Polytope> camera_pyramid(const geometry::Camera& camera, const geometry::SE3& T_w_c, double d_max,
                                       std::vector<Vec3>* corners_out) {
  if (!(d_max > 0.0) || !std::isfinite(d_max)) return std::nullopt;
  const double w = camera.width() - 1.0, h = camera.height() - 1.0;
  const Vec2 corners_px[4] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  Vec3 rays_c[4];
  for (int i = 0; i < 4; ++i) {
    if (!camera.unproject(corners_px[i], rays_c[i])) return std::nullopt;
  }
  const Mat3 R = T_w_c.rotation();
  const Vec3 c = T_w_c.translation();
  std::vector<HalfSpace> planes;
  planes.reserve(5);
  // Side planes through the apex and two consecutive corner rays; the corner order turns
  // clockwise on screen (x right, y down), so r_i × r_{i+1} points inward (towards +z side
  // of the face) — orient explicitly with the centre ray to be safe.
  const Vec3 centre_c = (rays_c[0] + rays_c[1] + rays_c[2] + rays_c[3]).normalized();
  for (int i = 0; i < 4; ++i) {
    Vec3 n_c = rays_c[i].cross(rays_c[(i + 1) % 4]).normalized();
    if (n_c.dot(centre_c) > 0) n_c = -n_c;  // outward
    const Vec3 n_w = R * n_c;
    planes.push_back({n_w, n_w.dot(c)});
  }
  // Far plane z_c = d_max: outward normal is the optical axis.
  const Vec3 z_w = R.col(2);
  planes.push_back({z_w, z_w.dot(c) + d_max});
  if (corners_out) {
    corners_out->clear();
    for (const auto& r : rays_c) corners_out->push_back(T_w_c * Vec3(r * d_max));  // r has z = 1
  }
  return Polytope(std::move(planes));
}

CommonRegion common_region(const geometry::Camera& cam1, const geometry::SE3& T_w_c1, const geometry::Camera& cam2,
                           const geometry::SE3& T_w_c2, double min_parallax_rad) {
  CommonRegion region;
  region.d_max = max_depth_for_parallax(T_w_c1.translation(), T_w_c2.translation(), min_parallax_rad);
  const auto p1 = camera_pyramid(cam1, T_w_c1, region.d_max);
  const auto p2 = camera_pyramid(cam2, T_w_c2, region.d_max);
  if (!p1 || !p2) return region;
  region.polytope = Polytope::intersection(*p1, *p2);
  region.vertices = region.polytope.vertices();
  region.volume = Polytope::volume(region.polytope.planes(), region.vertices);
  return region;
}

}  // namespace parallax::coop
