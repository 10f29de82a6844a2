#pragma once
/// Exact renderer of a piecewise-planar textured world.
///
/// For a camera at T_w_c, every polygon is clipped in 3-D against the near plane z_c = near,
/// and a pixel belongs to it iff its undistorted ray r = (x, y, 1) (from Camera::unproject,
/// precomputed per pixel in a RayMap) lies inside the cone of the clipped polygon: e_k·r ≥ 0
/// for every edge normal e_k = v_k × v_{k+1} (oriented inwards). On the plane n·p_c = d the
/// inverse depth is 1/z = (n·r)/d — linear in r, i.e. affine in (x, y) — and the z-buffer keeps
/// the largest inverse depth. The texture coordinates of the winning plane are
/// s = z·(u_c·r) + s0 (the plane-induced homography), sampled bilinearly from a mip level
/// chosen from the pixel's footprint on the plane (box-filtered 2×2 pyramid, texel-centre
/// aligned, so the texture stays put on the surface across levels).
///
/// Exactness: the depth map is z of the ray/plane intersection (float of a double
/// computation), for distorted cameras too since the rays come from Camera::unproject.
/// Pixels hit by nothing have depth 0 and gray 0.
///
/// For undistorted cameras the spans of each row are computed analytically from the edge
/// functions (no per-pixel inside test); distorted cameras test every pixel of the polygon's
/// bounding box against its edges.
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/sim/scenario.hpp"
#include "parallax/sim/trajectory.hpp"
#include "parallax/sim/world.hpp"

namespace parallax::sim {

/// Undistorted normalised ray (x, y) of every pixel centre of a camera.
struct RayMap {
  explicit RayMap(const geometry::CameraIntrinsics& intrinsics);
  geometry::Camera camera;
  bool distorted = false;
  std::vector<double> x, y;  ///< row-major, width·height; NaN where unproject failed
  std::vector<double> norm;  ///< |(x, y, 1)|
  std::vector<float> normf;  ///< |(x, y, 1)| as float (mip level selection)
};

struct RenderOutput {
  cv::Mat gray;   ///< CV_8UC1
  cv::Mat depth;  ///< CV_32FC1, z in the camera frame (m); 0 where nothing is hit
  geometry::SE3 T_w_c;
};

struct RenderOptions {
  double near = 0.01;  ///< near clipping plane (m)
  bool mipmap = true;  ///< false: always sample level 0 (tests of texture placement)
};

class Renderer {
 public:
  /// Builds every texture (procedural textures are drawn here, image files read).
  /// Throws ConfigError naming the file if an image texture cannot be read, and
  /// std::invalid_argument (validate_world's sentence) for an invalid world.
  explicit Renderer(const World& world);
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  std::size_t num_polygons() const;

  /// Noise-free render. `out` buffers are reused when they have the right size/type.
  void render(const RayMap& rays, const geometry::SE3& T_w_c, RenderOutput& out,
              const RenderOptions& options = {}) const;
  RenderOutput render(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& options = {}) const;

  /// Index (into tessellate(world)) of the polygon seen at each pixel: CV_16UC1, 0xFFFF where
  /// nothing is hit.
  cv::Mat polygon_ids(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& options = {}) const;

  /// Level-0 texture image of polygon i (CV_8UC1, power-of-two size) and its texel size (m).
  const cv::Mat& texture(std::size_t polygon) const;
  Vec2 metres_per_texel(std::size_t polygon) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sensor model applied after rendering: Gaussian blur (σ px) then additive Gaussian noise
/// (σ gray levels, rounded and saturated to [0, 255]); deterministic in `seed`.
void apply_image_noise(cv::Mat& gray, const ImageNoise& noise, std::uint64_t seed);

/// Procedural texture of width × height texels (powers of two), tileable (opposite edges
/// match), deterministic in `seed`: random rotated rectangles, ellipses and triangles with
/// random gray levels at octaves of size min(width, height)/4 down to 8 texels, plus layers of
/// random gray cells of 4, 2 and 1 texels; layers summed and normalised (mean 128, σ 45·contrast).
cv::Mat procedural_texture(std::uint64_t seed, int width, int height, double contrast = 1.0);

/// One simulated frame of an agent.
struct Frame {
  int index = 0;
  TimestampNs stamp = 0;
  cv::Mat gray;   ///< with image noise
  cv::Mat depth;  ///< exact
  geometry::SE3 T_w_c;
  PoseWithCovariance reported;  ///< the pose its sensors report (noise per AgentSpec)
};

/// Renders the frames of one agent of a scenario (textures shared with other agents through a
/// shared Renderer).
class AgentSimulator {
 public:
  AgentSimulator(const Scenario& scenario, int agent_index, std::shared_ptr<const Renderer> renderer);
  int num_frames() const;
  Frame frame(int i) const;
  const AgentSpec& agent() const;

 private:
  Scenario scenario_;  // copy (cv::Mat textures are shared, not deep-copied)
  int agent_index_;
  std::shared_ptr<const Renderer> renderer_;
  RayMap rays_;
  Trajectory trajectory_;
};

}  // namespace parallax::sim
