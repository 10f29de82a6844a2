#include <gtest/gtest.h>

#include "jacobian_check.hpp"

#include "parallax/geometry/camera.hpp"

namespace parallax::geometry {
namespace {

CameraIntrinsics make(DistortionModel m, std::array<double, 5> d) {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 520;
  k.fy = 515;
  k.cx = 321.3;
  k.cy = 238.1;
  k.model = m;
  k.distortion = d;
  return k;
}

class CameraModels : public ::testing::TestWithParam<CameraIntrinsics> {};

TEST_P(CameraModels, ProjectUnprojectRoundTrip) {
  const Camera cam(GetParam());
  for (double u = 0; u < 640; u += 37) {
    for (double v = 0; v < 480; v += 29) {
      Vec3 ray;
      ASSERT_TRUE(cam.unproject({u, v}, ray)) << u << "," << v;
      Vec2 uv;
      ASSERT_TRUE(cam.project(2.7 * ray, uv));
      EXPECT_LT((uv - Vec2(u, v)).norm(), 1e-7) << u << "," << v;
    }
  }
}

TEST_P(CameraModels, ProjectionJacobian) {
  const Camera cam(GetParam());
  for (const Vec3& p : {Vec3(0.1, -0.2, 2.0), Vec3(-0.5, 0.3, 1.2), Vec3(0.0, 0.0, 3.0)}) {
    Vec2 uv;
    Mat23 J;
    ASSERT_TRUE(cam.project(p, uv, &J));
    auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
      Vec2 out;
      EXPECT_TRUE(cam.project(Vec3(x), out));
      return out;
    };
    EXPECT_TRUE(test::jacobian_matches(f, p, J, 1e-6, 1e-5, 1e-5));
  }
}

TEST_P(CameraModels, UnprojectionJacobian) {
  const Camera cam(GetParam());
  for (const Vec2& uv : {Vec2(10, 20), Vec2(320, 240), Vec2(600, 450)}) {
    Vec3 ray;
    Mat32 J;
    ASSERT_TRUE(cam.unproject(uv, ray, &J));
    auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
      Vec3 out;
      EXPECT_TRUE(cam.unproject(Vec2(x), out));
      return out;
    };
    EXPECT_TRUE(test::jacobian_matches(f, uv, J, 1e-4, 1e-8, 1e-5));
  }
}

INSTANTIATE_TEST_SUITE_P(Models, CameraModels,
                         ::testing::Values(make(DistortionModel::kNone, {0, 0, 0, 0, 0}),
                                           make(DistortionModel::kRadTan, {-0.28, 0.07, 0.001, -0.0005, 0.0}),
                                           make(DistortionModel::kCiveraRadial, {0.06, 0.01, 0, 0, 0})));

TEST(Camera, BehindCameraIsInvalid) {
  const Camera cam(make(DistortionModel::kNone, {0, 0, 0, 0, 0}));
  Vec2 uv;
  EXPECT_FALSE(cam.project(Vec3(0, 0, -1), uv));
  EXPECT_FALSE(cam.project(Vec3(0, 0, 0), uv));
  EXPECT_TRUE(cam.project(Vec3(0, 0, 1), uv));
  EXPECT_NEAR(uv.x(), 321.3, 1e-12);
  EXPECT_TRUE(cam.in_image(uv));
  EXPECT_FALSE(cam.in_image(Vec2(-1, 5)));
  EXPECT_FALSE(cam.in_image(Vec2(5, 5), 10));
}

TEST(Camera, InvalidIntrinsicsAreRejectedWithTheFieldName) {
  auto k = make(DistortionModel::kNone, {0, 0, 0, 0, 0});
  k.fx = -1;
  EXPECT_NE(k.validate().find("fx"), std::string::npos);
  EXPECT_THROW(Camera{k}, std::invalid_argument);
  k = make(DistortionModel::kNone, {0, 0, 0, 0, 0});
  k.width = 0;
  EXPECT_NE(k.validate().find("width"), std::string::npos);
  k = make(DistortionModel::kCiveraRadial, {0.1, 0.0, 0.2, 0, 0});
  EXPECT_NE(k.validate().find("civera_radial"), std::string::npos);
  // Barrel distortion strong enough to fold inside the image.
  k = make(DistortionModel::kRadTan, {-2.0, 0.0, 0, 0, 0});
  EXPECT_THROW(Camera{k}, std::invalid_argument);
}

}  // namespace
}  // namespace parallax::geometry
