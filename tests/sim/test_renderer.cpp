#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim_test_util.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/geometry/so3.hpp"
#include "parallax/sim/renderer.hpp"

namespace parallax::sim {
namespace {

using geometry::CameraIntrinsics;
using geometry::DistortionModel;
using geometry::SE3;

CameraIntrinsics pinhole() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 510.0;
  k.fy = 505.0;
  k.cx = 318.7;
  k.cy = 241.2;
  return k;
}

CameraIntrinsics radtan() {
  CameraIntrinsics k = pinhole();
  k.model = DistortionModel::kRadTan;
  k.distortion = {-0.28, 0.08, 1e-3, -5e-4, 0.0};
  return k;
}

CameraIntrinsics civera() {
  CameraIntrinsics k = pinhole();
  k.model = DistortionModel::kCiveraRadial;
  k.distortion = {0.06, 0.01, 0, 0, 0};
  return k;
}

/// Camera at c looking at target (x horizontal, y down).
SE3 look_at(const Vec3& c, const Vec3& target, double roll = 0.0) {
  const Vec3 f = (target - c).normalized();
  const Vec3 x = f.cross(Vec3::UnitZ()).normalized();
  const Vec3 y = f.cross(x);
  Mat3 R;
  R << x, y, f;
  return SE3(R * geometry::so3_exp(Vec3(0, 0, roll)), c);
}

World office_world(std::uint64_t seed) {
  World w;
  w.room = make_room(7.0, 5.0, 2.8, seed, 0.008);
  w.boxes.push_back(make_box("crate", 1.2, 0.6, 0.6, 0.5, 0.7, 0.4, seed + 1, 0.008));
  w.boxes.push_back(make_box("table", -1.0, -0.9, 1.2, 0.7, 0.75, -0.2, seed + 2, 0.008));
  make_marker_wall(w, "panel", 2.5, -1.5, std::numbers::pi, 1.2, 1.6, 7, 0.5, seed + 3, 0.008);
  return w;
}

// A Gaussian dot on a black plane renders where Camera::project puts its 3-D centre.
TEST(Renderer, PointOnPlaneRendersWhereCameraProjects) {
  const int N = 512;
  const double mpt = 0.002;
  const double s_dot = 300.3, t_dot = 170.7;  // texel-centre index coordinates
  cv::Mat tex(N, N, CV_8UC1);
  const double sigma = 4.0;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i)
      tex.at<std::uint8_t>(j, i) = cv::saturate_cast<std::uint8_t>(
          250.0 * std::exp(-((i - s_dot) * (i - s_dot) + (j - t_dot) * (j - t_dot)) / (2 * sigma * sigma)));
  Polygon p;
  p.name = "plate";
  const Vec3 o(0.3, -0.2, 0.4), u = Vec3(1, 0.2, 0).normalized(), v = Vec3(0, 0, -1);
  const double L = N * mpt;
  p.vertices_w = {o, o + u * L, o + u * L + v * L, o + v * L};
  p.tex_origin_w = o;
  p.tex_u_w = u;
  p.tex_v_w = v;
  p.texture.kind = TextureKind::kImage;
  p.texture.image = tex;
  p.texture.metres_per_texel = mpt;
  World w;
  w.polygons.push_back(p);
  const Renderer r(w);
  const Vec3 dot_w = o + u * (s_dot + 0.5) * mpt + v * (t_dot + 0.5) * mpt;  // texel centre convention

  std::mt19937_64 g(42);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (const CameraIntrinsics& K : {pinhole(), radtan(), civera()}) {
    const RayMap rays(K);
    for (int trial = 0; trial < 6; ++trial) {
      // Viewpoints 0.6–1.0 m in front of the plate, oblique up to ~35°.
      const Vec3 n = u.cross(v).normalized();
      const Vec3 c = dot_w - n * (0.8 + 0.2 * U(g)) + u * 0.35 * U(g) + v * 0.25 * U(g);
      const SE3 T = look_at(c, dot_w + u * 0.08 * U(g) + v * 0.06 * U(g), 0.3 * U(g));
      Vec2 uv;
      ASSERT_TRUE(rays.camera.project(T.inverse() * dot_w, uv));
      ASSERT_TRUE(rays.camera.in_image(uv, 30.0));
      const RenderOutput out = r.render(rays, T);
      // Intensity-weighted centroid in a 41×41 window around the projected centre.
      const int u0 = static_cast<int>(std::lround(uv.x())), v0 = static_cast<int>(std::lround(uv.y()));
      double sw = 0, su = 0, sv = 0;
      for (int dv = -20; dv <= 20; ++dv)
        for (int du = -20; du <= 20; ++du) {
          const double val = out.gray.at<std::uint8_t>(v0 + dv, u0 + du);
          sw += val, su += val * (u0 + du), sv += val * (v0 + dv);
        }
      ASSERT_GT(sw, 1000.0);
      const Vec2 centroid(su / sw, sv / sw);
      EXPECT_LT((centroid - uv).norm(), 0.5) << "model " << geometry::to_string(K.model) << " trial " << trial
                                             << " projected " << uv.transpose() << " rendered " << centroid.transpose();
    }
  }
}

// Depth and visibility against brute-force double-precision ray casting of every polygon.
void check_depth_against_ray_cast(const CameraIntrinsics& K) {
  const World w = office_world(11);
  const auto polys = tessellate(w);
  const Renderer r(w);
  const RayMap rays(K);
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int checked = 0;
  for (int pose = 0; pose < 6; ++pose) {
    // Poses all over the room (some close to walls and boxes, so polygons cross the near
    // plane), looking in random directions with some pitch.
    Vec3 c;
    do {
      c = Vec3(-3.3 + 6.6 * U(g), -2.3 + 4.6 * U(g), 0.15 + 2.4 * U(g));
    } while (inside_box(w.boxes[0], c, 0.05) || inside_box(w.boxes[1], c, 0.05));
    const double yaw = 2 * std::numbers::pi * U(g), pitch = 0.8 * (U(g) - 0.5);
    const SE3 T = look_at(c, c + Vec3(std::cos(yaw), std::sin(yaw), std::tan(pitch)), 0.4 * (U(g) - 0.5));
    const RenderOutput out = r.render(rays, T);
    for (int k = 0; k < 400; ++k) {
      const int u = static_cast<int>(U(g) * K.width), v = static_cast<int>(U(g) * K.height);
      const auto strict = test::ray_cast(polys, rays.camera, T, Vec2(u, v), 1e-6);
      const auto loose = test::ray_cast(polys, rays.camera, T, Vec2(u, v), -1e-6);
      if (!strict || !loose || std::abs(strict->z - loose->z) > 1e-9) continue;  // on an edge
      const double z_render = out.depth.at<float>(v, u);
      // Float precision: the stored depth is the float nearest the exact depth.
      EXPECT_LE(std::abs(z_render - strict->z), 1.0 * std::ldexp(strict->z, -23))
          << "pose " << pose << " pixel " << u << "," << v << " polygon " << polys[strict->polygon].name;
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000);
}

TEST(Renderer, DepthIsExactPinhole) {
  check_depth_against_ray_cast(pinhole());
}
TEST(Renderer, DepthIsExactRadTan) {
  check_depth_against_ray_cast(radtan());
}
TEST(Renderer, DepthIsExactCivera) {
  check_depth_against_ray_cast(civera());
}

// A white box in front of a black wall: every pixel is white iff its ray hits the box first.
TEST(Renderer, BoxOccludesWall) {
  auto constant = [](int value) {
    TextureSpec t;
    t.kind = TextureKind::kImage;
    t.image = cv::Mat(16, 16, CV_8UC1, cv::Scalar(value));
    t.metres_per_texel = 0.05;
    return t;
  };
  World w;
  Wall wall;
  wall.name = "wall";
  wall.centre_w = Vec3(3.0, 0.0, 1.0);
  wall.yaw = std::numbers::pi;  // facing −x, toward the camera
  wall.width = 6.0;
  wall.height = 2.0;
  wall.texture = constant(20);
  w.walls.push_back(wall);
  Box box = make_box("box", 1.5, 0.2, 0.6, 0.8, 0.9, 0.5, 1);
  box.texture = constant(230);
  w.boxes.push_back(box);
  const auto polys = tessellate(w);
  const Renderer r(w);
  // 15 cm outside the box's −y face at mid-height, looking 17° left of the face direction.
  const Mat3 R_box = Eigen::AngleAxisd(box.yaw, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 c_beside = box.centre_w + R_box * Vec3(0.0, -0.55, 0.0);
  const SE3 beside_box = look_at(c_beside, c_beside + R_box * Vec3(1.0, 0.3, 0.0));
  for (const CameraIntrinsics& K : {pinhole(), radtan()}) {
    const RayMap rays(K);
    for (const SE3& T :
         {look_at(Vec3(0.0, -0.3, 0.5), Vec3(3.0, 0.2, 0.6)), look_at(Vec3(0.4, 0.9, 1.4), Vec3(1.5, 0.2, 0.3)),
          beside_box}) {  // the box's −y face extends behind the camera
      const RenderOutput out = r.render(rays, T);
      int box_px = 0, wall_px = 0, mismatches = 0;
      for (int v = 0; v < K.height; v += 2) {
        for (int u = 0; u < K.width; u += 2) {
          const auto strict = test::ray_cast(polys, rays.camera, T, Vec2(u, v), 1e-6);
          const auto loose = test::ray_cast(polys, rays.camera, T, Vec2(u, v), -1e-6);
          if (!strict || !loose || strict->polygon != loose->polygon) continue;
          const bool is_box = polys[strict->polygon].name.rfind("box/", 0) == 0;
          const int gray = out.gray.at<std::uint8_t>(v, u);
          const float z = out.depth.at<float>(v, u);
          if (gray != (is_box ? 230 : 20) || std::abs(z - strict->z) > 1e-6 * strict->z) ++mismatches;
          (is_box ? box_px : wall_px)++;
        }
      }
      EXPECT_EQ(mismatches, 0);
      EXPECT_GT(box_px, 500);
      EXPECT_GT(wall_px, 500);
    }
  }
}

TEST(Renderer, NothingHitGivesZeroDepth) {
  World w;
  Wall wall;
  wall.centre_w = Vec3(2, 0, 1);
  wall.yaw = std::numbers::pi;
  w.walls.push_back(wall);
  const Renderer r(w);
  const RayMap rays(pinhole());
  const RenderOutput out = r.render(rays, look_at(Vec3(0, 0, 1), Vec3(-1, 0, 1)));  // looking away
  EXPECT_EQ(cv::countNonZero(out.depth), 0);
  EXPECT_EQ(cv::countNonZero(out.gray), 0);
}

TEST(Renderer, DeterministicAndSeedDependent) {
  const RayMap rays(pinhole());
  const SE3 T = look_at(Vec3(-1.0, 0.5, 0.3), Vec3(1.0, 0.0, 0.5));
  const RenderOutput a = Renderer(office_world(5)).render(rays, T);
  const RenderOutput b = Renderer(office_world(5)).render(rays, T);
  const RenderOutput c = Renderer(office_world(6)).render(rays, T);
  EXPECT_EQ(cv::norm(a.gray, b.gray, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, c.depth, cv::NORM_INF), 0.0);  // same geometry
  cv::Mat diff;
  cv::absdiff(a.gray, c.gray, diff);
  EXPECT_GT(cv::mean(diff)[0], 15.0);  // different textures
}

// Every 20×20 cell of a rendered view has a Shi–Tomasi corner (11×11 structure tensor)
// at least a tenth as strong as the median cell's best corner: no flat regions, from a wall
// at 0.6 m to the far wall at 6.5 m and the floor ahead of a robot camera 0.3 m high.
TEST(Renderer, NoFlatRegionsAtPatchScale) {
  World w;
  w.room = make_room(7.0, 5.0, 2.8, 21);  // default texel size
  w.boxes.push_back(make_box("crate", 1.2, 0.6, 0.6, 0.5, 0.7, 0.4, 22));
  const Renderer r(w);
  const RayMap rays(pinhole());
  for (const SE3& T : {look_at(Vec3(-3.0, 0.0, 0.3), Vec3(3.5, 0.0, 0.3)),      // far wall ~6.5 m
                       look_at(Vec3(2.9, 1.5, 0.3), Vec3(3.5, 1.5, 0.3)),       // wall at 0.6 m
                       look_at(Vec3(0.0, 1.0, 0.3), Vec3(0.0, 2.5, 0.0)),       // floor ahead, pitched down
                       look_at(Vec3(0.4, -0.3, 0.3), Vec3(1.2, 0.6, 0.35))}) {  // box at ~0.9 m
    const RenderOutput out = r.render(rays, T);
    cv::Mat eig;
    cv::cornerMinEigenVal(out.gray, eig, 11, 3);
    std::vector<float> cell_max;
    for (int v = 20; v + 20 <= out.gray.rows - 20; v += 20)
      for (int u = 20; u + 20 <= out.gray.cols - 20; u += 20) {
        double mx;
        cv::minMaxLoc(eig(cv::Rect(u, v, 20, 20)), nullptr, &mx);
        cell_max.push_back(static_cast<float>(mx));
      }
    std::vector<float> sorted = cell_max;
    std::sort(sorted.begin(), sorted.end());
    const float median = sorted[sorted.size() / 2];
    EXPECT_GT(median, 0.0f);
    EXPECT_GE(sorted.front(), 0.1f * median) << "weakest cell " << sorted.front() << " median " << median;
  }
}

TEST(Renderer, MarkerIsDetectedWhereItsCornersProject) {
  World w;
  w.room = make_room(6, 6, 3, 3);
  make_marker_wall(w, "mw", 2.0, 0.0, std::numbers::pi, 1.5, 1.5, 17, 0.6, 9);
  const Renderer r(w);
  const RayMap rays(pinhole());
  const SE3 T = look_at(Vec3(0.2, 0.3, 0.9), Vec3(2.0, 0.0, 0.75));
  const RenderOutput out = r.render(rays, T);
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  cv::aruco::detectMarkers(out.gray, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), corners, ids, params);
  ASSERT_EQ(ids.size(), 1u);
  EXPECT_EQ(ids[0], 17);
  const auto truth = marker_corners_w(w.markers[0]);
  for (int k = 0; k < 4; ++k) {
    Vec2 uv;
    ASSERT_TRUE(rays.camera.project(T.inverse() * truth[static_cast<std::size_t>(k)], uv));
    EXPECT_LT((uv - Vec2(corners[0][static_cast<std::size_t>(k)].x, corners[0][static_cast<std::size_t>(k)].y)).norm(),
              0.5)
        << "corner " << k;
  }
}

TEST(Renderer, ImageFileTextureMatchesInMemoryTexture) {
  cv::Mat img = procedural_texture(77, 128, 64);
  const std::string path = std::string(PARALLAX_TEST_OUTPUT_DIR) + "/sim_texture_77.png";
  ASSERT_TRUE(cv::imwrite(path, img));
  auto world_with = [&](TextureSpec t) {
    World w;
    Wall wall;
    wall.centre_w = Vec3(2, 0, 1);
    wall.yaw = std::numbers::pi;
    wall.texture = t;
    w.walls.push_back(wall);
    return w;
  };
  TextureSpec file;
  file.kind = TextureKind::kImageFile;
  file.image_path = path;
  file.metres_per_texel = 0.01;
  TextureSpec mem = file;
  mem.kind = TextureKind::kImage;
  mem.image = img;
  const RayMap rays(pinhole());
  const SE3 T = look_at(Vec3(0, 0.1, 0.9), Vec3(2, 0, 1));
  const auto a = Renderer(world_with(file)).render(rays, T);
  const auto b = Renderer(world_with(mem)).render(rays, T);
  EXPECT_EQ(cv::norm(a.gray, b.gray, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(a.gray), 1000);
}

TEST(Renderer, MissingTextureFileNamesTheFile) {
  World w;
  Wall wall;
  wall.name = "poster";
  wall.texture.kind = TextureKind::kImageFile;
  wall.texture.image_path = "/nonexistent/dir/poster.png";
  w.walls.push_back(wall);
  try {
    Renderer r(w);
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/poster.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("poster"), std::string::npos) << e.what();
  }
  const std::string check = check_texture_files(w);
  EXPECT_EQ(check,
            "world.walls[0] ('poster').texture.image_path: cannot read image file "
            "'/nonexistent/dir/poster.png' (missing, unreadable or not an image)");
  w.walls[0].texture.image_path = std::string(PARALLAX_SOURCE_DIR) + "/CMakeLists.txt";  // exists, not an image
  EXPECT_NE(check_texture_files(w).find("CMakeLists.txt"), std::string::npos);
}

TEST(Renderer, ImageNoiseHasTheRequestedSigmaAndIsSeeded) {
  cv::Mat clean(240, 320, CV_8UC1, cv::Scalar(128));
  cv::Mat a = clean.clone(), b = clean.clone(), c = clean.clone();
  ImageNoise n;
  n.gaussian_sigma = 4.0;
  apply_image_noise(a, n, 1);
  apply_image_noise(b, n, 1);
  apply_image_noise(c, n, 2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  cv::Mat d;
  cv::Mat(a).convertTo(d, CV_64F, 1.0, -128.0);
  cv::Scalar mean, sd;
  cv::meanStdDev(d, mean, sd);
  // Rounding to integers adds variance 1/12.
  const double expected = std::sqrt(16.0 + 1.0 / 12.0);
  EXPECT_NEAR(sd[0], expected, 0.05 * expected);
  EXPECT_NEAR(mean[0], 0.0, 0.1);
  // Blur: a checkerboard loses most of its contrast under σ = 2 px.
  cv::Mat checker(64, 64, CV_8UC1);
  for (int v = 0; v < 64; ++v)
    for (int u = 0; u < 64; ++u) checker.at<std::uint8_t>(v, u) = ((u / 2 + v / 2) % 2) ? 255 : 0;
  ImageNoise blur;
  blur.blur_sigma = 2.0;
  apply_image_noise(checker, blur, 0);
  cv::meanStdDev(checker, mean, sd);
  EXPECT_LT(sd[0], 20.0);
}

}  // namespace
}  // namespace parallax::sim
