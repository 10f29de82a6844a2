#include "parallax/eval/alignment.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "parallax/base/errors.hpp"

namespace parallax::eval {

const char* to_string(Alignment a) {
  switch (a) {
    case Alignment::kNone: return "none";
    case Alignment::kSE3: return "se3";
    case Alignment::kSim3: return "sim3";
    case Alignment::kOrigin: return "origin";
  }
  return "unknown";
}

Alignment alignment_from_string(const std::string& s) {
  if (s == "none") return Alignment::kNone;
  if (s == "se3") return Alignment::kSE3;
  if (s == "sim3") return Alignment::kSim3;
  if (s == "origin") return Alignment::kOrigin;
  throw ConfigError("alignment '" + s + "': expected none, se3, sim3 or origin");
}

Mat4 Sim3::matrix() const {
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = s * R;
  M.topRightCorner<3, 1>() = t;
  return M;
}

bool umeyama(const std::vector<Vec3>& src, const std::vector<Vec3>& dst, bool with_scale, Sim3* out) {
  if (src.size() != dst.size() || src.size() < 3) return false;
  const auto n = static_cast<Eigen::Index>(src.size());
  Eigen::Matrix3Xd A(3, n), B(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    A.col(i) = src[static_cast<std::size_t>(i)];
    B.col(i) = dst[static_cast<std::size_t>(i)];
  }
  if (!A.allFinite() || !B.allFinite()) return false;
  // The rotation is determined only if both point sets span at least a line … and a plane
  // around it: require the second singular value of each centred set to be non-negligible.
  for (const Eigen::Matrix3Xd* M : {&A, &B}) {
    const Eigen::Matrix3Xd C = M->colwise() - M->rowwise().mean();
    const Vec3 sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(C).singularValues();
    if (!(sv(0) > 1e-12) || sv(1) < 1e-9 * sv(0)) return false;
  }
  const Mat4 T = Eigen::umeyama(A, B, with_scale);
  if (!T.allFinite()) return false;
  Sim3 S;
  const Mat3 sR = T.topLeftCorner<3, 3>();
  S.s = with_scale ? std::cbrt(sR.determinant()) : 1.0;
  if (!(S.s > 0.0)) return false;
  S.R = sR / S.s;
  S.t = T.topRightCorner<3, 1>();
  *out = S;
  return true;
}

}  // namespace parallax::eval
