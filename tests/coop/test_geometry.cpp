// Geometry of the cooperative initializer with hand-built cameras: pyramids, common region,
// search intervals, projected segments and their discretisation, the exact parallax region.
#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "parallax/coop/polytope.hpp"
#include "parallax/coop/search_space.hpp"
#include "parallax/geometry/so3.hpp"

using namespace parallax;
using namespace parallax::coop;
using geometry::Camera;
using geometry::CameraIntrinsics;
using geometry::SE3;

namespace {

/// 101×101 px, f = 50: corner rays (±1, ±1, 1), a 90° square field of view.
CameraIntrinsics square90() {
  CameraIntrinsics k;
  k.width = 101;
  k.height = 101;
  k.fx = k.fy = 50.0;
  k.cx = k.cy = 50.0;
  return k;
}

/// φ_min with d_max = 4 for a baseline of 1: tan(φ/2) = 1/8.
const double kPhi4 = 2.0 * std::atan(1.0 / 8.0);

bool contains_point(const std::vector<Vec3>& vs, const Vec3& p, double tol = 1e-9) {
  for (const auto& v : vs) {
    if ((v - p).norm() < tol) return true;
  }
  return false;
}

}  // namespace

TEST(CommonRegion, DmaxFormula) {
  EXPECT_NEAR(max_depth_for_parallax(Vec3::Zero(), Vec3(1, 0, 0), kPhi4), 4.0, 1e-12);
  EXPECT_NEAR(max_depth_for_parallax(Vec3(1, 2, 3), Vec3(1, 2, 3.5), 2 * std::atan(0.25)), 1.0, 1e-12);
  EXPECT_EQ(max_depth_for_parallax(Vec3::Zero(), Vec3::Zero(), 0.1), 0.0);
}

TEST(CommonRegion, PyramidHalfSpaces) {
  const Camera cam(square90());
  const SE3 T(Quat::Identity(), Vec3(0, 0, 0));
  std::vector<Vec3> corners;
  const auto p = camera_pyramid(cam, T, 4.0, &corners);
  ASSERT_TRUE(p);
  ASSERT_EQ(p->planes().size(), 5u);
  ASSERT_EQ(corners.size(), 4u);
  EXPECT_TRUE(corners[0].isApprox(Vec3(-4, -4, 4), 1e-12));
  EXPECT_TRUE(corners[2].isApprox(Vec3(4, 4, 4), 1e-12));
  EXPECT_TRUE(p->contains(Vec3(0, 0, 1)));
  EXPECT_TRUE(p->contains(Vec3(3.9, -3.9, 3.95)));
  EXPECT_FALSE(p->contains(Vec3(0, 0, -0.1)));
  EXPECT_FALSE(p->contains(Vec3(0, 0, 4.01)));
  EXPECT_FALSE(p->contains(Vec3(1.1, 0, 1.0)));
  const auto v = p->vertices();
  EXPECT_EQ(v.size(), 5u);  // apex + 4 far corners (the apex is found by 4 triples, deduplicated)
  EXPECT_TRUE(contains_point(v, Vec3::Zero()));
  EXPECT_NEAR(Polytope::volume(p->planes(), v), 8.0 * 8.0 * 4.0 / 3.0, 1e-9);
  EXPECT_EQ(Polytope::edges(p->planes(), v).size(), 8u);
}

// Camera 2 one metre to the right, same orientation, d_max = 4. By hand:
// P1 = {|x| ≤ z, |y| ≤ z, z ≤ 4}, P2 = {|x − 1| ≤ z, |y| ≤ z, z ≤ 4}; the intersection is
// {1 − z ≤ x ≤ z, |y| ≤ z, z ≤ 4}, a wedge with vertices (½, ±½, ½), (−3, ±4, 4), (4, ±4, 4)
// and volume ∫_{1/2}^{4} (2z − 1)(2z) dz = 69 + 5/12.
TEST(CommonRegion, HandComputedVertices) {
  const Camera cam(square90());
  const SE3 T1(Quat::Identity(), Vec3::Zero()), T2(Quat::Identity(), Vec3(1, 0, 0));
  const CommonRegion r = common_region(cam, T1, cam, T2, kPhi4);
  EXPECT_NEAR(r.d_max, 4.0, 1e-12);
  ASSERT_FALSE(r.empty());
  ASSERT_EQ(r.polytope.planes().size(), 10u);
  const std::vector<Vec3> expected{{0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {-3, 4, 4}, {-3, -4, 4}, {4, 4, 4}, {4, -4, 4}};
  ASSERT_EQ(r.vertices.size(), expected.size());
  for (const auto& e : expected) EXPECT_TRUE(contains_point(r.vertices, e)) << e.transpose();
  EXPECT_NEAR(r.volume, 69.0 + 5.0 / 12.0, 1e-9);
  EXPECT_EQ(Polytope::edges(r.polytope.planes(), r.vertices).size(), 9u);  // triangular prism-like wedge
}

TEST(CommonRegion, RotatedSecondCameraVerticesAreOnThreePlanesAndInside) {
  const Camera cam(square90());
  const SE3 T1(Quat::Identity(), Vec3::Zero());
  // Toed-in second camera: 2 m to the right, turned 30° towards the first one's axis.
  const SE3 T2(geometry::quat_exp(Vec3(0, -30.0 * std::numbers::pi / 180.0, 0)), Vec3(2, 0, 0));
  const CommonRegion r = common_region(cam, T1, cam, T2, 10.0 * std::numbers::pi / 180.0);
  ASSERT_FALSE(r.empty());
  for (const auto& v : r.vertices) {
    EXPECT_TRUE(r.polytope.contains(v, 1e-9));
    int on = 0;
    for (const auto& p : r.polytope.planes()) on += std::abs(p.signed_distance(v)) < 1e-9;
    EXPECT_GE(on, 3);
  }
  // Monte-Carlo volume of the intersection inside the bounding box of the vertices.
  Vec3 lo = r.vertices[0], hi = r.vertices[0];
  for (const auto& v : r.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  int inside = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    inside += r.polytope.contains(p);
  }
  const double mc = (hi - lo).prod() * inside / n;
  EXPECT_NEAR(r.volume, mc, 0.02 * mc);
}

TEST(CommonRegion, CamerasLookingAwayHaveNoCommonRegion) {
  const Camera cam(square90());
  const SE3 T1(Quat::Identity(), Vec3::Zero());
  const SE3 T2(geometry::quat_exp(Vec3(0, std::numbers::pi, 0)), Vec3(1, 0, 0));  // looking along −z
  const CommonRegion r = common_region(cam, T1, cam, T2, kPhi4);
  EXPECT_TRUE(r.empty());
  EXPECT_EQ(r.volume, 0.0);
  // Also: side by side, turned outwards by 60° each (90° FOV: no overlap within d_max).
  const SE3 A(geometry::quat_exp(Vec3(0, -60.0 * std::numbers::pi / 180, 0)), Vec3(0, 0, 0));
  const SE3 B(geometry::quat_exp(Vec3(0, 60.0 * std::numbers::pi / 180, 0)), Vec3(1, 0, 0));
  EXPECT_TRUE(common_region(cam, A, cam, B, kPhi4).empty());
}

TEST(CommonRegion, RayClipping) {
  const Camera cam(square90());
  const CommonRegion r =
      common_region(cam, SE3(Quat::Identity(), Vec3::Zero()), cam, SE3(Quat::Identity(), Vec3(1, 0, 0)), kPhi4);
  // The optical axis of camera 1: x = 0 needs 1 − z ≤ 0, i.e. z ≥ 1; leaves at z = 4.
  const auto in = r.polytope.clip_ray(Vec3::Zero(), Vec3::UnitZ());
  ASSERT_TRUE(in);
  EXPECT_NEAR(in->t0, 1.0, 1e-12);
  EXPECT_NEAR(in->t1, 4.0, 1e-12);
  // A ray to the left (x = −z): 1 − z ≤ −z never holds: misses.
  EXPECT_FALSE(r.polytope.clip_ray(Vec3::Zero(), Vec3(-1, 0, 1).normalized()));
}

TEST(SearchSpace, FeatureRayFromInverseDepthAndXyz) {
  KeyframeFeature f;
  f.inverse_depth << 0.1, 0.2, 0.3, 0.4, -0.2, 0.5;  // depth 2
  f.inverse_depth_cov(5, 5) = 0.01;                  // σ_ρ = 0.1
  const auto r = feature_ray(f, Vec3::Zero(), 2.0);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->dir.norm(), 1.0, 1e-15);
  EXPECT_TRUE(r->at(2.0).isApprox(
      Vec3(0.1, 0.2, 0.3) + 2.0 * Vec3(std::cos(-0.2) * std::sin(0.4), std::sin(0.2), std::cos(-0.2) * std::cos(0.4)),
      1e-12));
  EXPECT_NEAR(r->t_lo, 1.0 / 0.7, 1e-12);
  EXPECT_NEAR(r->t_hi, 1.0 / 0.3, 1e-12);
  // ρ − kσ ≤ 0: to infinity.
  EXPECT_TRUE(std::isinf(feature_ray(f, Vec3::Zero(), 5.0)->t_hi));
  // Invalid: NaN, negative variance.
  KeyframeFeature bad = f;
  bad.inverse_depth_cov(5, 5) = -1;
  EXPECT_FALSE(feature_ray(bad, Vec3::Zero(), 3.0));
  bad = f;
  bad.inverse_depth[3] = std::nan("");
  EXPECT_FALSE(feature_ray(bad, Vec3::Zero(), 3.0));
  // XYZ: ray from the robot camera centre through the point.
  KeyframeFeature x;
  x.parametrization = FeatureParametrization::kXyz;
  x.p_w = Vec3(1, 2, 5);
  x.p_w_cov = 0.04 * Mat3::Identity();  // σ 0.2 along any direction
  const auto rx = feature_ray(x, Vec3(1, 2, 1), 3.0);
  ASSERT_TRUE(rx);
  EXPECT_TRUE(rx->dir.isApprox(Vec3::UnitZ(), 1e-15));
  EXPECT_NEAR(rx->t_hat, 4.0, 1e-12);
  EXPECT_NEAR(rx->t_lo, 3.4, 1e-12);
  EXPECT_NEAR(rx->t_hi, 4.6, 1e-12);
}

TEST(SearchSpace, ThreeModes) {
  const Camera cam(square90());
  const CommonRegion r =
      common_region(cam, SE3(Quat::Identity(), Vec3::Zero()), cam, SE3(Quat::Identity(), Vec3(1, 0, 0)), kPhi4);
  FeatureRay ray;  // the optical axis, region [1, 4]
  ray.t_hat = 2.0;
  ray.t_lo = 1.5;
  ray.t_hi = 6.0;
  auto p = search_interval(ray, r.polytope, SearchMode::kPolytope);
  auto c = search_interval(ray, r.polytope, SearchMode::kCovariance);
  auto f = search_interval(ray, r.polytope, SearchMode::kFinal);
  ASSERT_TRUE(p && c && f);
  EXPECT_NEAR(p->t0, 1.0, 1e-12);
  EXPECT_NEAR(p->t1, 4.0, 1e-12);
  EXPECT_NEAR(c->t0, 1.5, 1e-12);
  EXPECT_NEAR(c->t1, 6.0, 1e-12);
  EXPECT_NEAR(f->t0, 1.5, 1e-12);  // inside: the covariance extreme
  EXPECT_NEAR(f->t1, 4.0, 1e-12);  // outside: the ray–polytope intersection
  // Infinite far end: covariance mode is cut by the polytope.
  ray.t_hi = std::numeric_limits<double>::infinity();
  c = search_interval(ray, r.polytope, SearchMode::kCovariance);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->t1, 4.0, 1e-12);
  // The whole k·σ interval beyond the region: outside the common region in final mode.
  ray.t_lo = 5.0;
  ray.t_hi = 7.0;
  EXPECT_FALSE(search_interval(ray, r.polytope, SearchMode::kFinal));
  EXPECT_TRUE(search_interval(ray, r.polytope, SearchMode::kPolytope));
}

namespace {

CameraIntrinsics vga(geometry::DistortionModel model = geometry::DistortionModel::kNone) {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 520;
  k.fy = 515;
  k.cx = 321.3;
  k.cy = 242.7;
  k.model = model;
  if (model == geometry::DistortionModel::kRadTan) k.distortion = {-0.25, 0.08, 0.001, -0.0005, 0.0};
  return k;
}

double dist_to_segment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

TEST(SearchSpace, SegmentEndPointsAreTheExactProjections) {
  for (auto model : {geometry::DistortionModel::kNone, geometry::DistortionModel::kRadTan}) {
    const Camera cam2(vga(model));
    const SE3 T2(geometry::quat_exp(Vec3(0.05, -0.3, 0.02)), Vec3(1.2, 0.1, -0.2));
    FeatureRay ray;
    ray.origin = Vec3(0.1, -0.05, 0.0);
    ray.dir = Vec3(0.45, 0.3, 1).normalized();
    const RayInterval in{1.5, 6.0};
    const auto seg = project_segment(ray, in, cam2, T2, 1.0, 0.0);
    ASSERT_TRUE(seg);
    Vec2 a, b;
    ASSERT_TRUE(cam2.project(T2.inverse() * ray.at(1.5), a));
    ASSERT_TRUE(cam2.project(T2.inverse() * ray.at(6.0), b));
    EXPECT_LT((seg->uv_near - a).norm(), 1e-9) << to_string(model);
    EXPECT_LT((seg->uv_far - b).norm(), 1e-9) << to_string(model);
    EXPECT_GT(seg->pixels.size(), 20u);
    // Every pixel within ε of the projected curve (chords within ε/4 of it) for distortion.
    for (const auto& px : seg->pixels) {
      double d = 1e9;
      for (std::size_t i = 0; i + 1 < seg->polyline.size(); ++i) {
        d = std::min(d, dist_to_segment(px, seg->polyline[i], seg->polyline[i + 1]));
      }
      EXPECT_LT(d, 1.0 + 1e-9);
    }
    // Points of the exact curve are within ε/4 + 1e-3 of the polyline.
    for (int i = 0; i <= 100; ++i) {
      const double t = 1.0 / (1.0 / 1.5 + (1.0 / 6.0 - 1.0 / 1.5) * i / 100.0);
      Vec2 uv;
      ASSERT_TRUE(cam2.project(T2.inverse() * ray.at(t), uv));
      double d = 1e9;
      for (std::size_t k = 0; k + 1 < seg->polyline.size(); ++k)
        d = std::min(d, dist_to_segment(uv, seg->polyline[k], seg->polyline[k + 1]));
      EXPECT_LT(d, 0.25 + 1e-3);
    }
    // The chord between the end points deviates from the distorted curve by more than ε/4
    // only with distortion; then the curve is split into pieces.
    double chord_dev = 0;
    for (int i = 0; i <= 100; ++i) {
      const double t = 1.0 / (1.0 / 1.5 + (1.0 / 6.0 - 1.0 / 1.5) * i / 100.0);
      Vec2 uv;
      ASSERT_TRUE(cam2.project(T2.inverse() * ray.at(t), uv));
      chord_dev = std::max(chord_dev, dist_to_segment(uv, a, b));
    }
    if (model == geometry::DistortionModel::kNone) {
      EXPECT_LT(chord_dev, 1e-6);
      EXPECT_EQ(seg->polyline.size(), 2u);
    } else {
      EXPECT_GT(chord_dev, 0.25);
      EXPECT_GT(seg->polyline.size(), 2u);
    }
  }
}

TEST(SearchSpace, InfiniteFarEndProjectsToTheVanishingPoint) {
  const Camera cam2(vga());
  const SE3 T2(Quat::Identity(), Vec3(1, 0, 0));
  FeatureRay ray;
  ray.dir = Vec3(0.1, 0.0, 1).normalized();
  const auto seg = project_segment(ray, RayInterval{2.0, std::numeric_limits<double>::infinity()}, cam2, T2);
  ASSERT_TRUE(seg);
  Vec2 vp;
  ASSERT_TRUE(cam2.project(ray.dir, vp));
  EXPECT_LT((seg->uv_far - vp).norm(), 1e-9);
  // Entirely behind camera 2: nothing.
  const SE3 back(geometry::quat_exp(Vec3(0, std::numbers::pi, 0)), Vec3(0, 0, 0));
  EXPECT_FALSE(project_segment(ray, RayInterval{1.0, 3.0}, cam2, back));
}

// The seed's discretisation: every pixel has |M·x + N − y| < ε (so it is within ε of the
// line), lies within half a pixel of the segment's span, and the segment is covered: the
// nearest pixel of every point of the segment is in the set. Random shallow and steep lines.
TEST(SearchSpace, DiscretisationCoversTheSegmentWithinEpsilon) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(-50, 690), uy(-50, 530);
  for (double eps : {1.0, 1.5}) {
    for (int trial = 0; trial < 300; ++trial) {
      const Vec2 a(ux(rng), uy(rng)), b(ux(rng), uy(rng));
      std::vector<Vec2> px;
      discretise_line(a, b, eps, 640, 480, 0.0, px);
      std::set<std::pair<int, int>> set;
      const bool steep = std::abs(b.y() - a.y()) > std::abs(b.x() - a.x());
      const Vec2 d = b - a;
      for (const auto& p : px) {
        EXPECT_EQ(p.x(), std::round(p.x()));
        EXPECT_TRUE(p.x() >= 0 && p.y() >= 0 && p.x() <= 639 && p.y() <= 479);
        // |M u + N − v| along the minor axis.
        const double minor_err = steep ? std::abs(a.x() + d.x() * (p.y() - a.y()) / d.y() - p.x())
                                       : std::abs(a.y() + d.y() * (p.x() - a.x()) / d.x() - p.y());
        EXPECT_LT(minor_err, eps);
        const double perp = std::abs(d.x() * (p.y() - a.y()) - d.y() * (p.x() - a.x())) / d.norm();
        EXPECT_LT(perp, eps);
        // At most half a pixel beyond an end along the major axis (rounding of the end).
        EXPECT_LE(dist_to_segment(p, a, b), std::hypot(0.5, eps + 0.5));
        EXPECT_TRUE(set.insert({static_cast<int>(p.x()), static_cast<int>(p.y())}).second) << "duplicate pixel";
      }
      for (int i = 0; i <= 2000; ++i) {
        const Vec2 q = a + (b - a) * (i / 2000.0);
        const Vec2 r(std::round(q.x()), std::round(q.y()));
        if (r.x() < 0 || r.y() < 0 || r.x() > 639 || r.y() > 479) continue;
        // The nearest pixel along the minor axis at the rounded major coordinate.
        const double minor = steep ? std::round(a.x() + d.x() * (r.y() - a.y()) / d.y())
                                   : std::round(a.y() + d.y() * (r.x() - a.x()) / d.x());
        const std::pair<int, int> key = steep ? std::pair<int, int>(static_cast<int>(minor), static_cast<int>(r.y()))
                                              : std::pair<int, int>(static_cast<int>(r.x()), static_cast<int>(minor));
        if (key.first < 0 || key.second < 0 || key.first > 639 || key.second > 479) continue;
        EXPECT_TRUE(set.count(key)) << "segment point " << q.transpose() << " not covered";
      }
    }
  }
}

// Exact parallax region vs the d_max cut. Cameras 1 m apart along x, both looking along +z
// (baseline ⊥ optical axis), φ_min = 2·atan(1/8) so d_max = 4. The exact set
// {P : ∠(c1 − P, c2 − P) ≥ φ_min} reaches depth d_max only on the bisector; elsewhere the
// d_max cut admits points with less parallax than φ_min, the exact clip does not.
TEST(ParallaxRegion, ExactClipVsDmaxCut) {
  const Camera cam(square90());
  const Vec3 c1 = Vec3::Zero(), c2(1, 0, 0);
  const CommonRegion r = common_region(cam, SE3(Quat::Identity(), c1), cam, SE3(Quat::Identity(), c2), kPhi4);
  // Rays from the bisector's foot (0.5, 0, 0) are symmetric; rays from c1 are not.
  int rays_with_low_parallax_in_dmax = 0, tested = 0;
  double admitted_low = 0, admitted_total = 0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ud(-0.6, 0.9);
  for (int i = 0; i < 200; ++i) {
    FeatureRay ray;
    ray.origin = Vec3(0.2, 0.1, 0.0);
    ray.dir = Vec3(ud(rng), ud(rng) * 0.5, 1.0).normalized();
    ray.t_hat = 2.0;
    const auto cut = r.polytope.clip_ray(ray.origin, ray.dir);
    if (!cut) continue;
    ++tested;
    const auto exact = parallax_interval(ray, RayInterval{1e-6, 1e3}, c1, c2, kPhi4, 256);
    // Every point of the exact interval has parallax ≥ φ_min; just outside it, less.
    if (exact) {
      for (int k = 0; k <= 50; ++k) {
        const double t = exact->t0 + exact->length() * k / 50.0;
        EXPECT_GE(parallax_angle(ray.at(t), c1, c2), kPhi4 - 1e-9);
      }
      EXPECT_LT(parallax_angle(ray.at(exact->t1 * (1 + 1e-6)), c1, c2), kPhi4);
      // The exact region never reaches beyond d_max in depth (baseline ⊥ axis).
      EXPECT_LE(ray.at(exact->t1).z(), 4.0 + 1e-9);
    }
    // Points the d_max cut admits with parallax under φ_min.
    bool low = false;
    for (int k = 0; k <= 100; ++k) {
      const double t = cut->t0 + cut->length() * k / 100.0;
      const bool is_low = parallax_angle(ray.at(t), c1, c2) < kPhi4;
      low |= is_low;
      admitted_low += is_low;
      admitted_total += 1;
    }
    rays_with_low_parallax_in_dmax += low;
  }
  ASSERT_GT(tested, 50);
  EXPECT_GT(rays_with_low_parallax_in_dmax, tested / 2);
  const double fraction = admitted_low / admitted_total;
  std::cout << "[ parallax ] d_max cut: " << rays_with_low_parallax_in_dmax << "/" << tested
            << " rays admit points under phi_min; " << 100.0 * fraction << "% of admitted ray length\n";
  EXPECT_GT(fraction, 0.05);
  // On the bisector (x = 0.5, y = 0) the exact region and the d_max cut end at the same depth.
  FeatureRay bis;
  bis.origin = Vec3(0.5, 0, 0);
  bis.dir = Vec3::UnitZ();
  bis.t_hat = 1.0;
  const auto e = parallax_interval(bis, RayInterval{1e-3, 100}, c1, c2, kPhi4, 128);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->t1, 4.0, 1e-6);
  const auto cut = r.polytope.clip_ray(bis.origin, bis.dir);
  ASSERT_TRUE(cut);
  EXPECT_NEAR(cut->t1, 4.0, 1e-9);
}
