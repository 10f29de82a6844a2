#pragma once
/// Trajectory alignment: the similarity S = (s, R, t) with p_gt ≈ s·R·p_est + t.
///
/// Umeyama, "Least-squares estimation of transformation parameters between two point
/// patterns", IEEE TPAMI 13(4), 1991 — computed with Eigen::umeyama on the positions of the
/// associated pose pairs (all of them, or the first n), exactly as evo does for `-a` (SE(3),
/// s = 1) and `-as` (Sim(3)). `kOrigin` is evo's `--align_origin`: S = T_gt,0 · T_est,0⁻¹
/// (s = 1), which makes the first estimated pose coincide with the first true one.
///
/// Applying S to a pose T_w_c = (R_i, p_i) gives (R·R_i, s·R·p_i + t) (evo's `scale` then
/// `transform`): orientations are rotated, not scaled.
#include <string>
#include <vector>

#include "parallax/geometry/se3.hpp"

namespace parallax::eval {

enum class Alignment { kNone, kSE3, kSim3, kOrigin };
const char* to_string(Alignment a);
/// "none", "se3", "sim3", "origin"; throws ConfigError otherwise.
Alignment alignment_from_string(const std::string& s);

struct Sim3 {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double s = 1.0;
  Vec3 apply(const Vec3& p) const { return s * (R * p) + t; }
  geometry::SE3 apply(const geometry::SE3& T) const { return {Mat3(R * T.rotation()), apply(T.translation())}; }
  Mat4 matrix() const;
};

/// Least-squares S minimising Σ‖dst_i − S(src_i)‖² (s fixed to 1 unless with_scale).
/// Returns false (out untouched) with fewer than 3 pairs, non-finite input, or points that
/// do not span a plane (the rotation is then not determined).
bool umeyama(const std::vector<Vec3>& src, const std::vector<Vec3>& dst, bool with_scale, Sim3* out);

}  // namespace parallax::eval
