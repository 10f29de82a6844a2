#pragma once
/// Pinhole camera with lens distortion.
///
/// Frames: camera frame c has z forward (optical axis), x right, y down; pixel (u, v) has
/// (0, 0) at the centre of the top-left pixel.
///
/// Distortion models, both acting on normalised coordinates m = (x/z, y/z):
///  * RadTan (OpenCV / Brown–Conrady; coefficients k1, k2, p1, p2, k3), undistorted → distorted:
///      m_d = m (1 + k1 r² + k2 r⁴ + k3 r⁶) + [2 p1 x y + p2 (r² + 2x²); p1 (r² + 2y²) + 2 p2 x y].
///  * CiveraRadial (two-parameter model of Civera's EKF monoSLAM code; coefficients k1, k2),
///    defined distorted → undistorted:  m_u = m_d (1 + k1 r_d² + k2 r_d⁴).
///    Civera's code measures r_d in millimetres on the sensor (pixel size dx, dy); in
///    normalised units k1 = k1_mm·(f·dx)², k2 = k2_mm·(f·dx)⁴.
/// The inverse directions are solved by Gauss–Newton/Newton iterations.
///
/// project() returns false when the point is not in front of the camera (z ≤ 1e-9), or lies
/// where the distortion model is not invertible (outside its monotonic range). Being outside
/// the image is not a projection failure: use in_image().
#include <array>
#include <string>

#include "parallax/geometry/types.hpp"

namespace parallax::geometry {

enum class DistortionModel { kNone, kRadTan, kCiveraRadial };

const char* to_string(DistortionModel m);

struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 500.0;
  double fy = 500.0;
  double cx = 319.5;
  double cy = 239.5;
  DistortionModel model = DistortionModel::kNone;
  /// RadTan: k1, k2, p1, p2, k3. CiveraRadial: k1, k2 (rest ignored, must be 0).
  std::array<double, 5> distortion{0, 0, 0, 0, 0};

  /// Empty when valid; otherwise one sentence naming the offending field.
  std::string validate() const;
};

class Camera {
 public:
  /// Throws std::invalid_argument (with validate()'s message) for invalid intrinsics.
  explicit Camera(const CameraIntrinsics& intrinsics);

  const CameraIntrinsics& intrinsics() const { return k_; }
  int width() const { return k_.width; }
  int height() const { return k_.height; }
  Mat3 K() const;

  /// Pixel of a point in the camera frame. J_p (optional) = ∂uv/∂p_c.
  bool project(const Vec3& p_c, Vec2& uv, Mat23* J_p = nullptr) const;

  /// Ray through a pixel: ray_c = (x, y, 1) with (x, y) the undistorted normalised
  /// coordinates. J_uv (optional) = ∂ray_c/∂uv (third row zero). Returns false if the
  /// undistortion does not converge.
  bool unproject(const Vec2& uv, Vec3& ray_c, Mat32* J_uv = nullptr) const;

  /// Is uv inside the image, at least `border` pixels from its edge?
  bool in_image(const Vec2& uv, double border = 0.0) const;

  /// Normalised (undistorted) → distorted normalised coordinates, J = ∂m_d/∂m_u.
  bool distort(const Vec2& m_u, Vec2& m_d, Mat2* J = nullptr) const;
  /// Distorted → undistorted normalised coordinates, J = ∂m_u/∂m_d.
  bool undistort(const Vec2& m_d, Vec2& m_u, Mat2* J = nullptr) const;

 private:
  CameraIntrinsics k_;
  double max_r2_ = 1e12;   ///< largest undistorted r² for which distortion is monotonic
  double max_rd2_ = 1e12;  ///< largest distorted r² (CiveraRadial) inside the monotonic range
};

}  // namespace parallax::geometry
