#include "parallax/ekf/models.hpp"

#include <cmath>

#include "parallax/geometry/so3.hpp"

namespace parallax::ekf {

namespace {
inline Vec4 wxyz(const Quat& q) {
  return Vec4(q.w(), q.x(), q.y(), q.z());
}
inline Quat conj(const Quat& q) {
  return Quat(q.w(), -q.x(), -q.y(), -q.z());
}
const Eigen::Matrix4d kConjugate = Eigen::Vector4d(1, -1, -1, -1).asDiagonal();

/// ∂(R(q)ᵀ d)/∂q for the bilinear R.
Mat34 d_rotate_transpose_by_dq(const Quat& q, const Vec3& d) {
  return geometry::d_rotate_by_dq(conj(q), d) * kConjugate;
}
}  // namespace

Mat3 rotation_bilinear(const Quat& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  Mat3 R;
  R << w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z;
  return R;
}

Quat quat_from_rotvec(const Vec3& v, Eigen::Matrix<double, 4, 3>* J) {
  const double phi = v.norm();
  if (phi < 1e-10) {
    if (J) {
      J->row(0) = -0.25 * v.transpose();
      J->bottomRows<3>() = 0.5 * Mat3::Identity();
    }
    return Quat(1.0 - phi * phi / 8.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
  }
  const double s = std::sin(0.5 * phi), c = std::cos(0.5 * phi);
  const Vec3 u = v / phi;
  if (J) {
    J->row(0) = -0.5 * s * u.transpose();
    // ∂(s/φ · v)/∂v = (s/φ) I + v ∂(s/φ)/∂v, ∂(s/φ)/∂v = (c φ/2 − s)/φ² · uᵀ
    J->bottomRows<3>() = (s / phi) * Mat3::Identity() + ((0.5 * c * phi - s) / (phi * phi)) * v * u.transpose();
  }
  return Quat(c, s * u.x(), s * u.y(), s * u.z());
}

Vec3 ray_direction(double theta, double phi, Vec3* dm_dtheta, Vec3* dm_dphi) {
  const double ct = std::cos(theta), st = std::sin(theta), cp = std::cos(phi), sp = std::sin(phi);
  if (dm_dtheta) *dm_dtheta << cp * ct, 0.0, -cp * st;
  if (dm_dphi) *dm_dphi << -sp * st, -cp, -sp * ct;
  return Vec3(cp * st, -sp, cp * ct);
}

Vec13 predict_camera(const Vec13& x, double dt, Mat13* F, Mat13x6* G) {
  const Vec3 r = x.segment<3>(0);
  const Quat q(x(3), x(4), x(5), x(6));
  const Vec3 v = x.segment<3>(7);
  const Vec3 w = x.segment<3>(10);
  Eigen::Matrix<double, 4, 3> Jqw;
  const Quat qw = quat_from_rotvec(w * dt, &Jqw);
  const Quat qn = q * qw;
  Vec13 xn;
  xn.segment<3>(0) = r + v * dt;
  xn.segment<4>(3) = wxyz(qn);
  xn.segment<3>(7) = v;
  xn.segment<3>(10) = w;
  if (F || G) {
    const Eigen::Matrix<double, 4, 3> dq_dw = geometry::quat_left_matrix(q) * Jqw * dt;
    if (F) {
      F->setIdentity();
      F->block<3, 3>(0, 7) = Mat3::Identity() * dt;
      F->block<4, 4>(3, 3) = geometry::quat_right_matrix(qw);
      F->block<4, 3>(3, 10) = dq_dw;
    }
    if (G) {
      G->setZero();
      G->block<3, 3>(0, 0) = Mat3::Identity() * dt;
      G->block<4, 3>(3, 3) = dq_dw;
      G->block<3, 3>(7, 0) = Mat3::Identity();
      G->block<3, 3>(10, 3) = Mat3::Identity();
    }
  }
  return xn;
}

Mat13 process_noise(const Mat13x6& G, double dt, double sigma_a, double sigma_alpha) {
  Eigen::Matrix<double, 6, 1> pn;
  const double va = sigma_a * dt, vw = sigma_alpha * dt;
  pn << va * va, va * va, va * va, vw * vw, vw * vw, vw * vw;
  return G * pn.asDiagonal() * G.transpose();
}

bool project_inverse_depth(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec6& y, Vec2& uv,
                           Mat27* J_x, Mat26* J_y) {
  const double rho = y(5);
  Vec3 dm_dt, dm_dp;
  const Vec3 m = ray_direction(y(3), y(4), &dm_dt, &dm_dp);
  const Vec3 x0 = y.head<3>();
  const Vec3 d = rho * (x0 - r) + m;
  const Mat3 Rt = rotation_bilinear(q).transpose();
  const Vec3 h = Rt * d;
  Mat23 J_p;
  if (!cam.project(h, uv, (J_x || J_y) ? &J_p : nullptr)) return false;
  if (J_x) {
    J_x->leftCols<3>() = -rho * J_p * Rt;
    J_x->rightCols<4>() = J_p * d_rotate_transpose_by_dq(q, d);
  }
  if (J_y) {
    J_y->leftCols<3>() = rho * J_p * Rt;
    J_y->col(3) = J_p * (Rt * dm_dt);
    J_y->col(4) = J_p * (Rt * dm_dp);
    J_y->col(5) = J_p * (Rt * (x0 - r));
  }
  return true;
}

bool project_xyz(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec3& p, Vec2& uv, Mat27* J_x,
                 Mat23* J_y) {
  const Vec3 d = p - r;
  const Mat3 Rt = rotation_bilinear(q).transpose();
  Mat23 J_p;
  if (!cam.project(Rt * d, uv, (J_x || J_y) ? &J_p : nullptr)) return false;
  if (J_x) {
    J_x->leftCols<3>() = -J_p * Rt;
    J_x->rightCols<4>() = J_p * d_rotate_transpose_by_dq(q, d);
  }
  if (J_y) *J_y = J_p * Rt;
  return true;
}

Vec3 inverse_depth_to_xyz(const Vec6& y, Mat36* J) {
  Vec3 dm_dt, dm_dp;
  const Vec3 m = ray_direction(y(3), y(4), &dm_dt, &dm_dp);
  const double rho = y(5);
  if (J) {
    J->leftCols<3>().setIdentity();
    J->col(3) = dm_dt / rho;
    J->col(4) = dm_dp / rho;
    J->col(5) = -m / (rho * rho);
  }
  return y.head<3>() + m / rho;
}

double linearity_index(const Vec6& y, double sigma_rho, const Vec3& r) {
  const double rho = y(5);
  const Vec3 m = ray_direction(y(3), y(4));
  const Vec3 h = y.head<3>() + m / rho - r;
  const double d = h.norm();
  if (!(d > 0) || !(std::abs(rho) > 0)) return std::numeric_limits<double>::infinity();
  const double sigma_d = sigma_rho / (rho * rho);
  const double cos_alpha = m.dot(h) / d;
  return 4.0 * sigma_d * std::abs(cos_alpha) / d;
}

bool init_inverse_depth(const geometry::Camera& cam, const Vec3& r, const Quat& q, const Vec2& uv, double rho0, Vec6& y,
                        Mat6x7* J_x, Eigen::Matrix<double, 6, 2>* J_uv) {
  Vec3 ray_c;
  Mat32 J_ray;
  if (!cam.unproject(uv, ray_c, J_uv ? &J_ray : nullptr)) return false;
  const Mat3 R = rotation_bilinear(q);
  const Vec3 h = R * ray_c;
  const double hxz2 = h.x() * h.x() + h.z() * h.z();
  const double hxz = std::sqrt(hxz2);
  const double n2 = hxz2 + h.y() * h.y();
  if (!(hxz > 1e-12)) return false;
  y.head<3>() = r;
  y(3) = std::atan2(h.x(), h.z());
  y(4) = std::atan2(-h.y(), hxz);
  y(5) = rho0;
  if (J_x || J_uv) {
    Mat23 dang_dh;
    dang_dh << h.z() / hxz2, 0.0, -h.x() / hxz2,  //
        h.y() * h.x() / (hxz * n2), -hxz / n2, h.y() * h.z() / (hxz * n2);
    if (J_x) {
      J_x->setZero();
      J_x->block<3, 3>(0, 0).setIdentity();
      J_x->block<2, 4>(3, 3) = dang_dh * geometry::d_rotate_by_dq(q, ray_c);
    }
    if (J_uv) {
      J_uv->setZero();
      J_uv->block<2, 2>(3, 0) = dang_dh * R * J_ray;
    }
  }
  return true;
}

bool project_inverse_depth_second(const geometry::Camera& cam2, const geometry::SE3& T_w_c2, const Vec6& y, Vec2& uv,
                                  Mat26* J_y, Mat26* J_pose) {
  const double rho = y(5);
  Vec3 dm_dt, dm_dp;
  const Vec3 m = ray_direction(y(3), y(4), &dm_dt, &dm_dp);
  const Vec3 x0 = y.head<3>();
  const Vec3& t = T_w_c2.translation();
  const Vec3 d = rho * (x0 - t) + m;
  const Mat3 Rt = T_w_c2.rotation().transpose();
  Mat23 J_p;
  if (!cam2.project(Rt * d, uv, (J_y || J_pose) ? &J_p : nullptr)) return false;
  if (J_y) {
    J_y->leftCols<3>() = rho * J_p * Rt;
    J_y->col(3) = J_p * (Rt * dm_dt);
    J_y->col(4) = J_p * (Rt * dm_dp);
    J_y->col(5) = J_p * (Rt * (x0 - t));
  }
  if (J_pose) *J_pose = J_p * geometry::point_in_camera_pose_jacobian(T_w_c2, d, rho);
  return true;
}

bool project_xyz_second(const geometry::Camera& cam2, const geometry::SE3& T_w_c2, const Vec3& p, Vec2& uv, Mat23* J_y,
                        Mat26* J_pose) {
  const Vec3 d = p - T_w_c2.translation();
  const Mat3 Rt = T_w_c2.rotation().transpose();
  Mat23 J_p;
  if (!cam2.project(Rt * d, uv, (J_y || J_pose) ? &J_p : nullptr)) return false;
  if (J_y) *J_y = J_p * Rt;
  if (J_pose) *J_pose = J_p * geometry::point_in_camera_pose_jacobian(T_w_c2, d);
  return true;
}

Mat34 rotation_error_jacobian(const Quat& q_hat) {
  const Quat qn = q_hat.normalized();
  return 2.0 * geometry::quat_right_matrix(conj(qn)).bottomRows<3>();
}

Eigen::Matrix4d normalization_jacobian(const Quat& q) {
  const Vec4 v = wxyz(q);
  const double n = v.norm();
  const Vec4 u = v / n;
  return (Eigen::Matrix4d::Identity() - u * u.transpose()) / n;
}

}  // namespace parallax::ekf
