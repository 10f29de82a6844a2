#pragma once
/// Fields of view as pyramids and their intersection, the common region (docs/method.md,
/// "The common region and d_max").
///
/// A camera's field of view is the pyramid with apex at the camera centre c and edges along
/// the rays through the four image corners (Camera::unproject, so distortion is honoured at
/// the corners; between corners the faces are planes), cut by the plane of depth d_max
/// (z_c = d_max in the camera frame, as the seed's [X Y Z 1]ᵀ = P⁻¹ [u v d_max]ᵀ). d_max is
/// the depth at which a point on the bisector of the baseline sees the baseline under the
/// minimum parallax φ_min:
///
///     d_max = ‖p_c1 − p_c2‖ / (2 tan(φ_min / 2)).
///
/// Every convex polytope here is kept in half-space form {x : nᵢ·x ≤ bᵢ} (nᵢ outward, unit):
/// a pyramid has 5 half-spaces (4 sides + far plane), the common region of two pyramids
/// their union of 10. Intersecting is concatenation; membership and ray clipping are O(#planes).
///
/// Vertices (for display, tests, and the volume score) come from plane-triple enumeration:
/// every triple of planes with a well-conditioned 3×3 system gives a candidate point, kept if
/// it satisfies all half-spaces (tolerance 1e-9·scale) and not already found. For 10 planes
/// that is C(10,3) = 120 tiny solves (~2 µs), exact up to rounding, with no dependency and
/// no failure mode on degenerate input (coplanar faces, touching pyramids). qhull would need
/// an interior point first (an LP), joggles or fails on degenerate input and costs far more
/// than 120 3×3 solves at this size; it only pays off for hundreds of planes.
/// The region is empty when no vertex survives: then no matching is needed for this pair of
/// keyframes (the seed's objective 1).
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax::coop {

struct HalfSpace {
  Vec3 n = Vec3::UnitZ();  ///< outward unit normal
  double b = 0.0;          ///< n·x ≤ b inside
  double signed_distance(const Vec3& x) const { return n.dot(x) - b; }
};

/// A parameter interval [t0, t1] along a ray x(t) = o + t·d.
struct RayInterval {
  double t0 = 0.0;
  double t1 = 0.0;
  bool empty() const { return !(t1 >= t0); }
  double length() const { return t1 - t0; }
};

class Polytope {
 public:
  Polytope() = default;
  explicit Polytope(std::vector<HalfSpace> planes) : planes_(std::move(planes)) {}

  const std::vector<HalfSpace>& planes() const { return planes_; }
  /// Half-space form of the intersection of two polytopes (the union of their half-spaces).
  static Polytope intersection(const Polytope& a, const Polytope& b);

  /// Is x inside (every half-space satisfied up to tol)?
  bool contains(const Vec3& x, double tol = 1e-9) const;

  /// Vertices by plane-triple enumeration with deduplication (see file comment). Empty
  /// result ⇔ empty (or lower than 0-dimensional) intersection.
  std::vector<Vec3> vertices() const;

  /// Clip the ray x(t) = o + t·d, t ∈ [t_min, t_max], to the polytope (Cyrus–Beck).
  /// std::nullopt when the ray misses it. t_max may be +∞.
  std::optional<RayInterval> clip_ray(const Vec3& o, const Vec3& d, double t_min = 0.0,
                                      double t_max = std::numeric_limits<double>::infinity()) const;

  /// Volume from the vertices: faces are the vertices lying on each plane, ordered around
  /// their centroid; volume = Σ_faces area·(distance of the centroid to the face)/3.
  static double volume(const std::vector<HalfSpace>& planes, const std::vector<Vec3>& vertices);

  /// Edges (pairs of vertex indices sharing two planes), for drawing the outline.
  static std::vector<std::pair<int, int>> edges(const std::vector<HalfSpace>& planes,
                                                const std::vector<Vec3>& vertices);

 private:
  std::vector<HalfSpace> planes_;
};

/// d_max = baseline / (2 tan(φ_min/2)); +∞ for a zero baseline is not returned: a baseline
/// under 1e-12 m gives 0 (no parallax is possible, the pyramids collapse to their apex).
double max_depth_for_parallax(const Vec3& c1, const Vec3& c2, double min_parallax_rad);

/// The field-of-view pyramid of a camera at pose T_w_c cut at depth d_max (> 0), in world
/// coordinates. Corners are the centres of the four corner pixels. Returns std::nullopt if a
/// corner cannot be unprojected (distortion not invertible there). `corners_out` (optional)
/// receives the 4 far-plane corners (world) in the order (0,0), (w-1,0), (w-1,h-1), (0,h-1).
std::optional<Polytope> camera_pyramid(const geometry::Camera& camera, const geometry::SE3& T_w_c, double d_max,
                                       std::vector<Vec3>* corners_out = nullptr);

/// The common region of two cameras for a minimum parallax φ_min: both pyramids cut at the
/// pair's d_max. `vertices` are filled (empty ⇔ no common region).
struct CommonRegion {
  Polytope polytope;
  std::vector<Vec3> vertices;
  double d_max = 0.0;
  double volume = 0.0;
  bool empty() const { return vertices.empty(); }
};
CommonRegion common_region(const geometry::Camera& cam1, const geometry::SE3& T_w_c1, const geometry::Camera& cam2,
                           const geometry::SE3& T_w_c2, double min_parallax_rad);

}  // namespace parallax::coop
