// The known target's points in the first image (slam::known_points_in_view), shared by the robot
// agent (agents/common sources.cpp) and `parallax slam`: a point is kept when it projects at
// least patch_size pixels inside the image, where the filter has both its patch and the
// (2·patch_size + 1) source it warps from.
#include <gtest/gtest.h>

#include "parallax/slam/known_points.hpp"

namespace parallax::slam {
namespace {

TEST(KnownPoints, KeptFromPatchSizeInsideTheImage) {
  geometry::CameraIntrinsics k;  // 640 × 480, f = 500, centre (319.5, 239.5), no distortion
  const geometry::Camera cam(k);
  EkfOptions o;
  const double b = o.patch_size;
  // Points at depth 1 m seen at chosen pixels from the identity pose.
  auto at_pixel = [&](double u, double v) { return Vec3((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0); };
  const std::vector<Vec3> points = {
      at_pixel(b + 0.01, 200),                // just patch_size from the left edge: kept
      at_pixel(b - 0.5, 200),                 // closer: dropped
      at_pixel(k.width - 1 - b - 0.01, 100),  // patch_size from the right edge: kept
      at_pixel(300, k.height - b),            // closer than patch_size to the bottom: dropped
      Vec3(0, 0, -1),                         // behind the camera: dropped
      at_pixel(320, 240),                     // centre: kept
  };
  const auto kept = known_points_in_view(cam, geometry::SE3(), points, o);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[0].p_w, points[0]);
  EXPECT_NEAR(kept[0].uv.x(), b + 0.01, 1e-9);
  EXPECT_EQ(kept[1].p_w, points[2]);
  EXPECT_EQ(kept[2].p_w, points[5]);
  EXPECT_NEAR(kept[2].uv.y(), 240.0, 1e-9);

  o.patch_size = 5;  // the border follows the filter's patch
  EXPECT_EQ(known_points_in_view(cam, geometry::SE3(), points, o).size(), 5u);
}

TEST(KnownPoints, UsesThePoseOfTheFirstImage) {
  const geometry::Camera cam(geometry::CameraIntrinsics{});
  const geometry::SE3 T_w_c(Quat::Identity(), Vec3(0, 0, -2));  // the camera 2 m behind the origin
  const auto kept = known_points_in_view(cam, T_w_c, {Vec3(0, 0, 0), Vec3(0, 0, -3)}, EkfOptions{});
  ASSERT_EQ(kept.size(), 1u);  // the second point is behind the camera
  EXPECT_NEAR(kept[0].uv.x(), 319.5, 1e-9);
}

}  // namespace
}  // namespace parallax::slam
