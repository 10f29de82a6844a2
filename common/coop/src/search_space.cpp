#include "parallax/coop/search_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

namespace parallax::coop {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

const char* to_string(SearchMode m) {
  switch (m) {
    case SearchMode::kPolytope: return "polytope";
    case SearchMode::kCovariance: return "covariance";
    case SearchMode::kFinal: return "final";
  }
  return "unknown";
}

std::optional<FeatureRay> feature_ray(const KeyframeFeature& f, const Vec3& robot_centre, double k_sigma) {
  FeatureRay r;
  if (!(k_sigma >= 0.0) || !robot_centre.allFinite()) return std::nullopt;
  if (f.parametrization == FeatureParametrization::kInverseDepth) {
    const Vec6& y = f.inverse_depth;
    const double var = f.inverse_depth_cov(5, 5);
    if (!y.allFinite() || !std::isfinite(var) || var < 0.0) return std::nullopt;
    const double theta = y[3], phi = y[4], rho = y[5];
    r.origin = y.head<3>();
    r.dir = Vec3(std::cos(phi) * std::sin(theta), -std::sin(phi), std::cos(phi) * std::cos(theta));
    const double s = k_sigma * std::sqrt(var);
    if (!(rho + s > 0.0)) return std::nullopt;  // the whole interval is behind the anchor
    r.t_lo = 1.0 / (rho + s);
    r.t_hi = rho - s > 0.0 ? 1.0 / (rho - s) : kInf;
    r.t_hat = rho > 0.0 ? 1.0 / rho : kInf;
  } else {
    const Mat3& P = f.p_w_cov;
    if (!f.p_w.allFinite() || !P.allFinite()) return std::nullopt;
    const Vec3 v = f.p_w - robot_centre;
    const double t = v.norm();
    if (!(t > 1e-12)) return std::nullopt;
    r.origin = robot_centre;
    r.dir = v / t;
    const double var = r.dir.dot(P * r.dir);
    if (!(var >= 0.0)) return std::nullopt;
    const double s = k_sigma * std::sqrt(var);
    r.t_hat = t;
    r.t_lo = std::max(0.0, t - s);
    r.t_hi = t + s;
  }
  return r;
}

std::optional<RayInterval> search_interval(const FeatureRay& ray, const Polytope& region, SearchMode mode) {
  switch (mode) {
    case SearchMode::kPolytope: return region.clip_ray(ray.origin, ray.dir, 0.0, kInf);
    case SearchMode::kCovariance: {
      if (std::isfinite(ray.t_hi)) return RayInterval{ray.t_lo, ray.t_hi};
      const auto in = region.clip_ray(ray.origin, ray.dir, ray.t_lo, kInf);
      if (!in) return std::nullopt;
      return RayInterval{ray.t_lo, std::max(ray.t_lo, in->t1)};
    }
    case SearchMode::kFinal:
      // Extremes inside the polytope are kept, those outside are replaced by the ray–polytope
      // intersection: the intersection of the two intervals.
      return region.clip_ray(ray.origin, ray.dir, ray.t_lo, ray.t_hi);
  }
  return std::nullopt;
}

double parallax_angle(const Vec3& P, const Vec3& c1, const Vec3& c2) {
  const Vec3 a = c1 - P, b = c2 - P;
  const double na = a.norm(), nb = b.norm();
  if (!(na > 0.0) || !(nb > 0.0)) return 0.0;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

std::optional<RayInterval> parallax_interval(const FeatureRay& ray, const RayInterval& in, const Vec3& c1,
                                             const Vec3& c2, double min_parallax_rad, int samples) {
  if (in.empty() || samples < 2) return std::nullopt;
  const double t_far_cap = 1e12;
  const double t0 = std::max(in.t0, 1e-12), t1 = std::min(in.t1, t_far_cap);
  if (!(t1 >= t0)) return std::nullopt;
  auto f = [&](double t) { return parallax_angle(ray.at(t), c1, c2) - min_parallax_rad; };
  // Samples uniform in inverse depth between 1/t0 and 1/t1 (ordered by increasing t).
  const double s0 = 1.0 / t0, s1 = 1.0 / t1;
  std::vector<double> ts(samples);
  for (int i = 0; i < samples; ++i) {
    const double s = s0 + (s1 - s0) * i / (samples - 1);
    ts[i] = std::clamp(1.0 / s, t0, t1);
  }
  ts.front() = t0;
  ts.back() = t1;
  auto refine = [&](double a, double b) {  // f(a), f(b) of opposite signs: the crossing
    const bool fa_pos = f(a) >= 0;
    for (int it = 0; it < 200 && std::abs(b - a) > 1e-9 * std::max(1.0, std::abs(a)); ++it) {
      const double m = 0.5 * (a + b);
      if ((f(m) >= 0) == fa_pos)
        a = m;
      else
        b = m;
    }
    return 0.5 * (a + b);
  };
  std::vector<RayInterval> pieces;
  bool inside = f(ts[0]) >= 0;
  double start = ts[0];
  for (int i = 1; i < samples; ++i) {
    const bool now = f(ts[i]) >= 0;
    if (now != inside) {
      const double tc = refine(ts[i - 1], ts[i]);
      if (inside)
        pieces.push_back({start, tc});
      else
        start = tc;
      inside = now;
    }
  }
  if (inside) pieces.push_back({start, ts.back() >= t_far_cap ? in.t1 : ts.back()});
  if (pieces.empty()) return std::nullopt;
  for (const auto& p : pieces) {
    if (ray.t_hat >= p.t0 && ray.t_hat <= p.t1) return p;
  }
  return *std::max_element(pieces.begin(), pieces.end(),
                           [](const auto& a, const auto& b) { return a.length() < b.length(); });
}

void discretise_line(const Vec2& a, const Vec2& b, double eps, int width, int height, double border,
                     std::vector<Vec2>& out) {
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  const bool steep = std::abs(dy) > std::abs(dx);
  // Major axis u, minor axis v: v = M·u + N.
  const double ua = steep ? a.y() : a.x(), ub = steep ? b.y() : b.x();
  const double va = steep ? a.x() : a.y(), vb = steep ? b.x() : b.y();
  const double du = ub - ua;
  const double M = std::abs(du) > 1e-12 ? (vb - va) / du : 0.0;
  const double N = va - M * ua;
  const double u_size = steep ? height : width, v_size = steep ? width : height;
  const double u_min = std::max(std::round(std::min(ua, ub)), std::ceil(border));
  const double u_max = std::min(std::round(std::max(ua, ub)), std::floor(u_size - 1 - border));
  const double v_lo_lim = std::ceil(border), v_hi_lim = std::floor(v_size - 1 - border);
  if (!(u_max >= u_min)) return;
  const bool forward = ub >= ua;  // keep the near → far order
  const long n = static_cast<long>(u_max - u_min);
  for (long i = 0; i <= n; ++i) {
    const double u = forward ? u_min + i : u_max - i;
    const double vc = M * u + N;
    // Integers v with |vc − v| < eps.
    const double v0 = std::max(std::floor(vc - eps) + 1.0, v_lo_lim);
    const double v1 = std::min(std::ceil(vc + eps) - 1.0, v_hi_lim);
    for (double v = v0; v <= v1; v += 1.0) out.push_back(steep ? Vec2(v, u) : Vec2(u, v));
  }
}

std::optional<Segment> project_segment(const FeatureRay& ray, const RayInterval& interval, const geometry::Camera& cam2,
                                       const geometry::SE3& T_w_c2, double epsilon_px, double border,
                                       std::size_t max_pixels) {
  if (interval.empty()) return std::nullopt;
  const Mat3 R_c2_w = T_w_c2.rotation().transpose();
  // p_c2(t) = A + t·B.
  const Vec3 A = R_c2_w * (ray.origin - T_w_c2.translation());
  const Vec3 B = R_c2_w * ray.dir;
  constexpr double z_min = 1e-6;
  double t0 = interval.t0, t1 = interval.t1;
  if (B.z() > 0) {
    t0 = std::max(t0, (z_min - A.z()) / B.z());
  } else if (B.z() < 0) {
    t1 = std::min(t1, (z_min - A.z()) / B.z());
  } else if (A.z() < z_min) {
    return std::nullopt;
  }
  if (!(t1 >= t0)) return std::nullopt;
  // Parametrise by inverse depth s = 1/t: p_c2 ∝ s·A + B (projection is scale invariant), so
  // t = +∞ is s = 0, the vanishing point of the ray.
  auto proj = [&](double s, Vec2& uv) { return cam2.project(s * A + B, uv); };
  const double s_near = t0 > 0 ? 1.0 / t0 : 1e12;
  const double s_far = std::isfinite(t1) ? 1.0 / t1 : 0.0;
  // t0 = 0 with A.z ≥ z_min (origin in front): s = 1e12 is the origin itself to rounding.

  Segment seg;
  struct Node {
    double s;
    Vec2 uv;
    bool ok;
  };
  Node n_near{s_near, {}, false}, n_far{s_far, {}, false};
  n_near.ok = proj(s_near, n_near.uv);
  n_far.ok = proj(s_far, n_far.uv);
  // Adaptive subdivision in s until each chord is within ε/4 of the projected curve.
  std::vector<Node> poly{n_near};
  const double tol = 0.25 * epsilon_px;
  std::vector<std::pair<Node, int>> stack{{n_far, 0}};
  Node cur = n_near;
  while (!stack.empty()) {
    auto [next, depth] = stack.back();
    Node mid{0.5 * (cur.s + next.s), {}, false};
    mid.ok = proj(mid.s, mid.uv);
    bool split = depth < 12 && (!cur.ok || !next.ok || !mid.ok);
    if (!split && cur.ok && next.ok && mid.ok && depth < 12) {
      const Vec2 ab = next.uv - cur.uv;
      const double len = ab.norm();
      const Vec2 am = mid.uv - cur.uv;
      const double dev = len > 1e-12 ? std::abs(ab.x() * am.y() - ab.y() * am.x()) / len : am.norm();
      split = dev > tol;
    }
    if (split) {
      stack.push_back({mid, depth + 1});
      continue;
    }
    stack.pop_back();
    poly.push_back(next);
    cur = next;
  }
  // Polyline of projectable nodes; pieces whose end points both project are discretised.
  for (const auto& n : poly) {
    if (n.ok) seg.polyline.push_back(n.uv);
  }
  if (seg.polyline.empty()) return std::nullopt;
  seg.uv_near = seg.polyline.front();
  seg.uv_far = seg.polyline.back();
  if (seg.polyline.size() == 1) seg.polyline.push_back(seg.polyline.front());
  std::unordered_set<long long> seen;
  const bool multi = poly.size() > 2;
  std::vector<Vec2> piece;
  for (std::size_t i = 0; i + 1 < poly.size() && seg.pixels.size() < max_pixels; ++i) {
    if (!poly[i].ok || !poly[i + 1].ok) continue;
    piece.clear();
    discretise_line(poly[i].uv, poly[i + 1].uv, epsilon_px, cam2.width(), cam2.height(), border, piece);
    for (const auto& px : piece) {
      if (multi) {
        const long long key = static_cast<long long>(px.y()) * cam2.width() + static_cast<long long>(px.x());
        if (!seen.insert(key).second) continue;
      }
      seg.pixels.push_back(px);
      if (seg.pixels.size() >= max_pixels) break;
    }
  }
  return seg;
}

}  // namespace parallax::coop
