// The local map of the matcher (local_map.hpp) against the homography a plane induces between
// the two cameras, written out independently: x₂ ~ K₂ (R + t nᵀ/d) K₁⁻¹ x₁ for the plane
// nᵀX = d in camera-1 coordinates and X₂ = R X₁ + t (Hartley & Zisserman, 13.1).
#include <cmath>

#include <gtest/gtest.h>

#include "parallax/coop/local_map.hpp"
#include "parallax/geometry/so3.hpp"

using namespace parallax;
using namespace parallax::coop;
using geometry::Camera;
using geometry::CameraIntrinsics;
using geometry::SE3;

namespace {

CameraIntrinsics vga(double f) {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = f;
  k.cx = 319.5;
  k.cy = 239.5;
  return k;
}

Mat3 K_of(const CameraIntrinsics& k) {
  Mat3 K = Mat3::Identity();
  K(0, 0) = k.fx;
  K(1, 1) = k.fy;
  K(0, 2) = k.cx;
  K(1, 2) = k.cy;
  return K;
}

/// The columns of A as predict_local_map defines them (2 px forward differences), from the
/// plane-induced homography of the plane through P (camera 1) with normal n.
Mat2 homography_map(const Vec2& uv1, const Vec3& P, const Vec3& n, const CameraIntrinsics& k1,
                    const CameraIntrinsics& k2, const SE3& T_c2_c1) {
  const Mat3 H =
      K_of(k2) * (T_c2_c1.rotation() + T_c2_c1.translation() * n.transpose() / n.dot(P)) * K_of(k1).inverse();
  auto map = [&](const Vec2& u) {
    const Vec3 x = H * Vec3(u.x(), u.y(), 1.0);
    return Vec2(x.x() / x.z(), x.y() / x.z());
  };
  Mat2 A;
  A.col(0) = (map(uv1 + Vec2(2, 0)) - map(uv1)) / 2.0;
  A.col(1) = (map(uv1 + Vec2(0, 2)) - map(uv1)) / 2.0;
  return A;
}

}  // namespace

// Both surface hypotheses of a feature off the optical axis, seen by a second camera 2 m to
// the side, 1.3 m higher and turned towards it: the axis-facing map is the homography of the
// plane z = const, the ray-facing one that of the plane perpendicular to the feature's ray;
// they differ (the ray is ~27° off the axis) and each equals its homography to rounding.
TEST(LocalMap, EachSurfaceHypothesisIsItsPlanesHomography) {
  const CameraIntrinsics k1 = vga(500), k2 = vga(520);
  const Camera cam1(k1), cam2(k2);
  const SE3 T_c2_c1(geometry::so3_exp(Vec3(0.35, -0.6, 0.05)), Vec3(-2.0, 1.3, 0.4));
  const Vec2 uv1(560, 120);
  const double z = 3.0;
  Vec3 r0;
  ASSERT_TRUE(cam1.unproject(uv1, r0));
  const Vec3 P = z * r0;
  const auto axis = predict_local_map(uv1, z, cam1, cam2, T_c2_c1, SurfaceFacing::kAxis);
  const auto ray = predict_local_map(uv1, z, cam1, cam2, T_c2_c1, SurfaceFacing::kRay);
  ASSERT_TRUE(axis && ray);
  const Mat2 H_axis = homography_map(uv1, P, Vec3::UnitZ(), k1, k2, T_c2_c1);
  const Mat2 H_ray = homography_map(uv1, P, r0.normalized(), k1, k2, T_c2_c1);
  EXPECT_LT((*axis - H_axis).norm(), 1e-9 * H_axis.norm());
  EXPECT_LT((*ray - H_ray).norm(), 1e-9 * H_ray.norm());
  EXPECT_GT((*axis - *ray).norm(), 0.05 * axis->norm());
  // The default is the axis-facing (fronto-parallel) map.
  const auto dflt = predict_local_map(uv1, z, cam1, cam2, T_c2_c1);
  ASSERT_TRUE(dflt);
  EXPECT_EQ(*dflt, *axis);
}

// On the optical axis the two planes are the same plane.
TEST(LocalMap, OnTheAxisBothHypothesesAgree) {
  const CameraIntrinsics k = vga(500);
  const Camera cam(k);
  const SE3 T_c2_c1(geometry::so3_exp(Vec3(0.1, 0.4, 0.0)), Vec3(-1.0, 0.2, 0.3));
  const Vec2 centre(k.cx, k.cy);
  const auto axis = predict_local_map(centre, 2.0, cam, cam, T_c2_c1, SurfaceFacing::kAxis);
  const auto ray = predict_local_map(centre, 2.0, cam, cam, T_c2_c1, SurfaceFacing::kRay);
  ASSERT_TRUE(axis && ray);
  EXPECT_LT((*axis - *ray).norm(), 1e-12);
}

// Every stretch of a band carries both maps, at the camera-1 depth of its centre.
TEST(LocalMap, StretchesCarryBothHypotheses) {
  const CameraIntrinsics k = vga(500);
  const Camera cam(k);
  const SE3 T_w_c1, T_w_c2(geometry::so3_exp(Vec3(0.0, -0.3, 0.0)), Vec3(1.0, 0.0, 0.0));
  SearchBand band;
  band.ray.origin = Vec3::Zero();
  const Vec2 uv1(400, 200);
  Vec3 r0;
  ASSERT_TRUE(cam.unproject(uv1, r0));
  band.ray.dir = r0.normalized();
  band.interval.t0 = 2.0;
  band.interval.t1 = 6.0;
  for (int i = 0; i < 200; ++i) band.segment.pixels.push_back(Vec2(100 + i, 240));
  const Stretches s = make_stretches(band, uv1, cam, T_w_c1, cam, T_w_c2);
  ASSERT_EQ(s.size(), 3);
  for (const Stretch& st : s.stretches) {
    ASSERT_TRUE(st.map && st.map_ray);
    const double z = st.depth * band.ray.dir.z();
    const auto ray = predict_local_map(uv1, z, cam, cam, T_w_c2.inverse() * T_w_c1, SurfaceFacing::kRay);
    ASSERT_TRUE(ray);
    EXPECT_LT((*st.map_ray - *ray).norm(), 1e-9);
  }
}
