#include "parallax/geometry/camera.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace parallax::geometry {

const char* to_string(DistortionModel m) {
  switch (m) {
    case DistortionModel::kNone: return "none";
    case DistortionModel::kRadTan: return "radtan";
    case DistortionModel::kCiveraRadial: return "civera_radial";
  }
  return "unknown";
}

std::string CameraIntrinsics::validate() const {
  std::ostringstream os;
  if (width <= 0 || height <= 0) {
    os << "image size must be positive (width=" << width << ", height=" << height << ")";
  } else if (!(std::isfinite(fx) && fx > 0)) {
    os << "fx must be a positive finite focal length in pixels (got " << fx << ")";
  } else if (!(std::isfinite(fy) && fy > 0)) {
    os << "fy must be a positive finite focal length in pixels (got " << fy << ")";
  } else if (!std::isfinite(cx) || !std::isfinite(cy)) {
    os << "principal point (cx, cy) must be finite";
  } else {
    for (std::size_t i = 0; i < distortion.size(); ++i) {
      if (!std::isfinite(distortion[i])) {
        os << "distortion[" << i << "] is not finite";
        break;
      }
    }
    if (os.tellp() == 0 && model == DistortionModel::kCiveraRadial &&
        (distortion[2] != 0 || distortion[3] != 0 || distortion[4] != 0)) {
      os << "civera_radial distortion takes only k1, k2 (p1, p2, k3 must be 0)";
    }
    if (os.tellp() == 0 && model == DistortionModel::kNone &&
        (distortion[0] != 0 || distortion[1] != 0 || distortion[2] != 0 || distortion[3] != 0 || distortion[4] != 0)) {
      os << "distortion coefficients given but the distortion model is 'none'";
    }
  }
  return os.str();
}

namespace {
/// Smallest positive r² at which 1 + 3 a r² + 5 b r⁴ + 7 c r⁶ reaches 0 (r·(1 + a r² + b r⁴ + c r⁶)
/// stops increasing), scanned up to r = 20 (a 174° field of view); 1e12 if never.
double monotonic_limit_r2(double a, double b, double c) {
  auto d = [&](double r2) { return 1 + 3 * a * r2 + 5 * b * r2 * r2 + 7 * c * r2 * r2 * r2; };
  double prev = 0.0;
  for (double r2 = 1e-3; r2 <= 400.0; r2 *= 1.02) {
    if (d(r2) <= 0.0) {
      double lo = prev, hi = r2;
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (d(mid) > 0 ? lo : hi) = mid;
      }
      return 0.98 * lo;  // keep a margin away from the fold
    }
    prev = r2;
  }
  return 1e12;
}
}  // namespace

Camera::Camera(const CameraIntrinsics& intrinsics) : k_(intrinsics) {
  if (auto err = k_.validate(); !err.empty()) throw std::invalid_argument(err);
  const auto& d = k_.distortion;
  if (k_.model == DistortionModel::kRadTan) {
    max_r2_ = monotonic_limit_r2(d[0], d[1], d[4]);
  } else if (k_.model == DistortionModel::kCiveraRadial) {
    max_rd2_ = monotonic_limit_r2(d[0], d[1], 0.0);
    if (max_rd2_ < 1e11) {
      const double rd = std::sqrt(max_rd2_);
      const double ru = rd * (1 + d[0] * max_rd2_ + d[1] * max_rd2_ * max_rd2_);
      max_r2_ = ru * ru;
    }
  }
  // Every image corner must be undistortable, or the model is unusable for this image.
  for (const Vec2& corner :
       {Vec2(0, 0), Vec2(k_.width - 1, 0), Vec2(0, k_.height - 1), Vec2(k_.width - 1, k_.height - 1)}) {
    Vec3 ray;
    if (!unproject(corner, ray)) {
      std::ostringstream os;
      os << "distortion coefficients are too strong: image corner (" << corner.x() << ", " << corner.y()
         << ") lies outside the range where the " << to_string(k_.model) << " model is invertible";
      throw std::invalid_argument(os.str());
    }
  }
}

Mat3 Camera::K() const {
  Mat3 K;
  K << k_.fx, 0, k_.cx, 0, k_.fy, k_.cy, 0, 0, 1;
  return K;
}

bool Camera::distort(const Vec2& m_u, Vec2& m_d, Mat2* J) const {
  const auto& d = k_.distortion;
  const double x = m_u.x(), y = m_u.y();
  const double r2 = x * x + y * y;
  if (!(r2 <= max_r2_)) return false;
  switch (k_.model) {
    case DistortionModel::kNone:
      m_d = m_u;
      if (J) J->setIdentity();
      return true;
    case DistortionModel::kRadTan: {
      const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
      const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
      m_d.x() = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
      m_d.y() = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
      if (J) {
        const double dr = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // ∂radial/∂r²
        (*J)(0, 0) = radial + 2 * x * x * dr + 2 * p1 * y + 6 * p2 * x;
        (*J)(0, 1) = 2 * x * y * dr + 2 * p1 * x + 2 * p2 * y;
        (*J)(1, 0) = 2 * x * y * dr + 2 * p1 * x + 2 * p2 * y;
        (*J)(1, 1) = radial + 2 * y * y * dr + 6 * p1 * y + 2 * p2 * x;
      }
      return true;
    }
    case DistortionModel::kCiveraRadial: {
      const double k1 = d[0], k2 = d[1];
      const double ru = std::sqrt(r2);
      if (ru < 1e-12) {
        m_d = m_u;
        if (J) J->setIdentity();
        return true;
      }
      // Solve ru = rd (1 + k1 rd² + k2 rd⁴) for rd by Newton from rd = ru.
      double rd = ru;
      for (int i = 0; i < 30; ++i) {
        const double rd2 = rd * rd;
        const double f = rd * (1 + k1 * rd2 + k2 * rd2 * rd2) - ru;
        const double df = 1 + 3 * k1 * rd2 + 5 * k2 * rd2 * rd2;
        if (df <= 0) return false;
        const double step = f / df;
        rd -= step;
        if (std::abs(step) < 1e-14 * (1 + ru)) break;
      }
      const double rd2 = rd * rd;
      if (!(rd2 <= max_rd2_) || rd < 0) return false;
      m_d = m_u * (rd / ru);
      if (J) {
        // m_u = s(rd²) m_d  ⇒  ∂m_u/∂m_d = s I + 2 s' m_d m_dᵀ; invert.
        const double s = 1 + k1 * rd2 + k2 * rd2 * rd2;
        const double sp = k1 + 2 * k2 * rd2;
        const Mat2 A = s * Mat2::Identity() + 2 * sp * m_d * m_d.transpose();
        *J = A.inverse();
      }
      return true;
    }
  }
  return false;
}

bool Camera::undistort(const Vec2& m_d, Vec2& m_u, Mat2* J) const {
  const auto& d = k_.distortion;
  switch (k_.model) {
    case DistortionModel::kNone:
      m_u = m_d;
      if (J) J->setIdentity();
      return true;
    case DistortionModel::kCiveraRadial: {
      const double rd2 = m_d.squaredNorm();
      if (!(rd2 <= max_rd2_)) return false;
      const double k1 = d[0], k2 = d[1];
      const double s = 1 + k1 * rd2 + k2 * rd2 * rd2;
      m_u = s * m_d;
      if (J) *J = s * Mat2::Identity() + 2 * (k1 + 2 * k2 * rd2) * m_d * m_d.transpose();
      return true;
    }
    case DistortionModel::kRadTan: {
      Vec2 mu = m_d;
      Mat2 Jd;
      Vec2 md_hat;
      bool converged = false;
      for (int i = 0; i < 40; ++i) {
        if (!distort(mu, md_hat, &Jd)) return false;
        const Vec2 r = md_hat - m_d;
        if (r.norm() < 1e-12) {
          converged = true;
          break;
        }
        mu -= Jd.partialPivLu().solve(r);
        if (!mu.allFinite()) return false;
      }
      if (!converged) {
        if (!distort(mu, md_hat, &Jd) || (md_hat - m_d).norm() > 1e-9) return false;
      }
      m_u = mu;
      if (J) *J = Jd.inverse();
      return true;
    }
  }
  return false;
}

bool Camera::project(const Vec3& p_c, Vec2& uv, Mat23* J_p) const {
  const double z = p_c.z();
  if (!(z > 1e-9) || !p_c.allFinite()) return false;
  const double iz = 1.0 / z;
  const Vec2 m_u(p_c.x() * iz, p_c.y() * iz);
  Vec2 m_d;
  Mat2 J_dist;
  if (!distort(m_u, m_d, J_p ? &J_dist : nullptr)) return false;
  uv << k_.fx * m_d.x() + k_.cx, k_.fy * m_d.y() + k_.cy;
  if (J_p) {
    Mat23 J_m;
    J_m << iz, 0, -p_c.x() * iz * iz, 0, iz, -p_c.y() * iz * iz;
    Mat2 F = Mat2::Zero();
    F(0, 0) = k_.fx;
    F(1, 1) = k_.fy;
    *J_p = F * J_dist * J_m;
  }
  return true;
}

bool Camera::unproject(const Vec2& uv, Vec3& ray_c, Mat32* J_uv) const {
  if (!uv.allFinite()) return false;
  const Vec2 m_d((uv.x() - k_.cx) / k_.fx, (uv.y() - k_.cy) / k_.fy);
  Vec2 m_u;
  Mat2 J_und;
  if (!undistort(m_d, m_u, J_uv ? &J_und : nullptr)) return false;
  ray_c << m_u.x(), m_u.y(), 1.0;
  if (J_uv) {
    J_uv->setZero();
    J_uv->topRows<2>() = J_und * Eigen::DiagonalMatrix<double, 2>(1.0 / k_.fx, 1.0 / k_.fy);
  }
  return true;
}

bool Camera::in_image(const Vec2& uv, double border) const {
  return uv.x() >= border && uv.y() >= border && uv.x() <= k_.width - 1 - border && uv.y() <= k_.height - 1 - border;
}

}  // namespace parallax::geometry
