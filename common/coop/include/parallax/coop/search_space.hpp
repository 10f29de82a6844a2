#pragma once
/// The search space of one robot feature in the second image (docs/method.md, "The
/// search interval and the search modes", "The search segment, its discretisation and the pose band").
///
/// The feature's ray (uncertainty only in depth, as the seed assumes):
///  * inverse depth y = (x0, y0, z0, θ, φ, ρ): origin o = (x0, y0, z0) (the anchor), unit
///    direction d = m(θ, φ) = (cos φ sin θ, −sin φ, cos φ cos θ), the point at t = 1/ρ;
///    σ_ρ = √P(5,5). The k·σ confidence interval ρ ± k σ_ρ maps to depths
///    t ∈ [1/(ρ + kσ_ρ), 1/(ρ − kσ_ρ)], the far end +∞ when ρ − kσ_ρ ≤ 0.
///  * XYZ p_w with covariance Σ: o = robot camera centre, d = (p_w − o)/‖·‖, t̂ = ‖p_w − o‖,
///    σ_t = √(dᵀΣd), t ∈ [max(0, t̂ − kσ_t), t̂ + kσ_t].
/// Search modes:
///  * kPolytope:   the ray clipped by the common region.
///  * kCovariance: the k·σ interval alone (a far end at +∞ is cut by the common region; if the
///                 ray does not meet it, there is no bounded interval: outside common region).
///  * kFinal:      each covariance extreme where it lies inside the polytope, otherwise the
///                 ray–polytope intersection point, i.e. [max(t_lo, t_in), min(t_hi, t_out)];
///                 empty (the feature's k·σ interval misses the region) → outside the common region.
/// Beyond the seed, `parallax_interval` clips the interval to the exact set where the
/// parallax angle ∠(c1 − P, c2 − P) ≥ φ_min (a spindle-torus-like region around the baseline).
///
/// Projection and discretisation: the 3D interval is projected into image 2 with its camera
/// model. With distortion the image of a ray is a curve, so it is split into pieces until each
/// piece's chord stays within ε/4 of the projected curve (one piece for a pinhole camera).
/// Each piece joining (x₀, y₀)–(x₁, y₁) is discretised as the seed does: y = M·x + N and the
/// pixels (x, y), x integer in [round(min x), round(max x)], y integer with |M·x + N − y| < ε;
/// for a steep piece (|Δy| > |Δx|) the axes are swapped. Pixels outside image 2 minus a
/// border are dropped; pieces are joined without duplicates, ordered from near to far.
#include <cstdint>
#include <optional>
#include <vector>

#include "parallax/coop/polytope.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::coop {

enum class SearchMode : std::uint8_t { kPolytope = 0, kCovariance = 1, kFinal = 2 };
const char* to_string(SearchMode m);

/// A feature's ray and its depth estimate: p(t) = origin + t·dir, ‖dir‖ = 1.
struct FeatureRay {
  Vec3 origin = Vec3::Zero();
  Vec3 dir = Vec3::UnitZ();
  double t_hat = 1.0;  ///< estimated depth along the ray (> 0)
  double t_lo = 0.0;   ///< k·σ interval in depth
  double t_hi = 0.0;   ///< may be +∞
  Vec3 at(double t) const { return origin + t * dir; }
};

/// The ray and k·σ depth interval of a robot feature; std::nullopt for invalid data
/// (non-finite values, ρ ≤ 0, negative variance, zero direction). `robot_centre` is the
/// robot camera centre of the keyframe (origin of XYZ features' rays).
std::optional<FeatureRay> feature_ray(const KeyframeFeature& f, const Vec3& robot_centre, double k_sigma);

/// The search interval for a mode; std::nullopt ⇔ outside the common region (see above).
std::optional<RayInterval> search_interval(const FeatureRay& ray, const Polytope& region, SearchMode mode);

/// ∠(c1 − P, c2 − P), radians in [0, π]; 0 if P coincides with a centre.
double parallax_angle(const Vec3& P, const Vec3& c1, const Vec3& c2);

/// Sub-interval of [in.t0, in.t1] where parallax_angle(ray.at(t), c1, c2) ≥ φ_min. The angle
/// along a line is not monotonic, so it is sampled at `samples` points (uniform in inverse
/// depth, which is where it varies) and each sign change of angle − φ_min is refined by
/// bisection to 1e-9 relative. If several disjoint pieces qualify, the one containing t_hat
/// (else the longest) is returned. std::nullopt if no point qualifies.
std::optional<RayInterval> parallax_interval(const FeatureRay& ray, const RayInterval& in, const Vec3& c1,
                                             const Vec3& c2, double min_parallax_rad, int samples = 64);

/// A projected search segment in image 2.
struct Segment {
  Vec2 uv_near = Vec2::Zero();  ///< projection of the near extreme
  Vec2 uv_far = Vec2::Zero();   ///< projection of the far extreme
  std::vector<Vec2> polyline;   ///< projected curve (≥ 2 points, near → far)
  std::vector<Vec2> pixels;     ///< discretised pixels inside image 2 (integer coordinates)
};

/// Project the 3D interval into camera 2 and discretise it. The interval is first clipped to
/// z_c2 ≥ 1e-6 (in front of camera 2); a far end at +∞ projects to the vanishing point of the
/// ray direction. Returns std::nullopt if nothing of it is in front of camera 2.
/// `border` keeps pixels at least that far from the image edge (the BRIEF radius).
std::optional<Segment> project_segment(const FeatureRay& ray, const RayInterval& interval, const geometry::Camera& cam2,
                                       const geometry::SE3& T_w_c2, double epsilon_px = 1.0, double border = 0.0,
                                       std::size_t max_pixels = 100000);

/// The seed's discretisation of one straight piece (x₀, y₀)–(x₁, y₁), appended to `out`
/// (pixels inside [border, w−1−border] × [border, h−1−border]).
void discretise_line(const Vec2& a, const Vec2& b, double epsilon_px, int width, int height, double border,
                     std::vector<Vec2>& out);

}  // namespace parallax::coop
