#include "parallax/coop/triangulation.hpp"

#include <cmath>

#include <Eigen/LU>

#include "parallax/coop/search_space.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::coop {

bool ray_midpoint(const Vec3& c1, const Vec3& d1, const Vec3& c2, const Vec3& d2, Vec3& X,
                  Eigen::Matrix<double, 3, 12>* J, double* lambda1, double* lambda2) {
  const Vec3 w = c1 - c2;
  const double a = d1.dot(d1), b = d1.dot(d2), c = d2.dot(d2), e1 = d1.dot(w), e2 = d2.dot(w);
  const double det = -a * c + b * b;  // det [a −b; b −c]
  // Parallel rays: det = −(a c − b²) = −‖d1 × d2‖²; relative test.
  if (!(std::abs(det) > 1e-14 * a * c)) return false;
  Mat2 M;
  M << a, -b, b, -c;
  const Mat2 Minv = M.inverse();
  const Vec2 lam = Minv * Vec2(-e1, -e2);
  X = 0.5 * (c1 + lam[0] * d1 + c2 + lam[1] * d2);
  if (lambda1) *lambda1 = lam[0];
  if (lambda2) *lambda2 = lam[1];
  if (J) {
    // Inputs ordered (c1, d1, c2, d2), each 3.
    using Row12 = Eigen::Matrix<double, 1, 12>;
    Row12 Ja = Row12::Zero(), Jb = Row12::Zero(), Jc = Row12::Zero(), Je1 = Row12::Zero(), Je2 = Row12::Zero();
    Ja.segment<3>(3) = 2 * d1.transpose();
    Jb.segment<3>(3) = d2.transpose();
    Jb.segment<3>(9) = d1.transpose();
    Jc.segment<3>(9) = 2 * d2.transpose();
    Je1.segment<3>(0) = d1.transpose();
    Je1.segment<3>(3) = w.transpose();
    Je1.segment<3>(6) = -d1.transpose();
    Je2.segment<3>(0) = d2.transpose();
    Je2.segment<3>(9) = w.transpose();
    Je2.segment<3>(6) = -d2.transpose();
    Eigen::Matrix<double, 2, 12> rhs;
    rhs.row(0) = -Je1 - (Ja * lam[0] - Jb * lam[1]);
    rhs.row(1) = -Je2 - (Jb * lam[0] - Jc * lam[1]);
    const Eigen::Matrix<double, 2, 12> Jlam = Minv * rhs;
    Eigen::Matrix<double, 3, 12> JX = Eigen::Matrix<double, 3, 12>::Zero();
    JX.block<3, 3>(0, 0) = Mat3::Identity();
    JX.block<3, 3>(0, 3) = lam[0] * Mat3::Identity();
    JX.block<3, 3>(0, 6) = Mat3::Identity();
    JX.block<3, 3>(0, 9) = lam[1] * Mat3::Identity();
    JX += d1 * Jlam.row(0) + d2 * Jlam.row(1);
    *J = 0.5 * JX;
  }
  return true;
}

Triangulation triangulate(const geometry::Camera& cam1, const geometry::Camera& cam2, const TriangulationInput& in) {
  Triangulation t;
  Vec3 r1, r2;
  Mat32 Ju1, Ju2;
  if (!cam1.unproject(in.uv1, r1, &Ju1) || !cam2.unproject(in.uv2, r2, &Ju2)) return t;
  const Mat3 R1 = in.pose1.T_w_c.rotation(), R2 = in.pose2.T_w_c.rotation();
  const Vec3 c1 = in.pose1.T_w_c.translation(), c2 = in.pose2.T_w_c.translation();
  const Vec3 d1 = R1 * r1, d2 = R2 * r2;
  Eigen::Matrix<double, 3, 12> Jm;
  if (!ray_midpoint(c1, d1, c2, d2, t.p_w, &Jm, &t.lambda1, &t.lambda2)) return t;
  t.ok = true;
  t.gap = ((c1 + t.lambda1 * d1) - (c2 + t.lambda2 * d2)).norm();
  // Chain rule to (uv1, uv2, δp1, δθ1, δp2, δθ2).
  t.J.block<3, 2>(0, 0) = Jm.block<3, 3>(0, 3) * R1 * Ju1;
  t.J.block<3, 2>(0, 2) = Jm.block<3, 3>(0, 9) * R2 * Ju2;
  t.J.block<3, 3>(0, 4) = Jm.block<3, 3>(0, 0);
  t.J.block<3, 3>(0, 7) = -Jm.block<3, 3>(0, 3) * geometry::skew(d1);
  t.J.block<3, 3>(0, 10) = Jm.block<3, 3>(0, 6);
  t.J.block<3, 3>(0, 13) = -Jm.block<3, 3>(0, 9) * geometry::skew(d2);
  const double s2 = in.pixel_sigma * in.pixel_sigma;
  const auto Juv1 = t.J.block<3, 2>(0, 0);
  const auto Juv2 = t.J.block<3, 2>(0, 2);
  const Eigen::Matrix<double, 3, 6> JT1 = t.J.block<3, 6>(0, 4);
  const Eigen::Matrix<double, 3, 6> JT2 = t.J.block<3, 6>(0, 10);
  t.cov = s2 * (Juv1 * Juv1.transpose() + Juv2 * Juv2.transpose()) + JT2 * in.pose2.cov * JT2.transpose();
  if (in.include_pose1_covariance) t.cov += JT1 * in.pose1.cov * JT1.transpose();
  t.cov = 0.5 * (t.cov + t.cov.transpose());
  t.parallax_rad = parallax_angle(t.p_w, c1, c2);
  const Vec3 z1 = in.pose1.T_w_c.inverse() * t.p_w, z2 = in.pose2.T_w_c.inverse() * t.p_w;
  t.behind = !(t.lambda1 > 0) || !(t.lambda2 > 0) || !(z1.z() > 0) || !(z2.z() > 0);
  return t;
}

}  // namespace parallax::coop
