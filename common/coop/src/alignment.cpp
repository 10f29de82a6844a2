#include "parallax/coop/alignment.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "parallax/geometry/so3.hpp"

namespace parallax::coop {

std::optional<AlignmentRow> alignment_row(const FeatureRay& ray, const Vec2& uv2, const geometry::Camera& cam2,
                                          const geometry::SE3& T_w_c2) {
  Vec3 b;
  if (!cam2.unproject(uv2, b)) return std::nullopt;
  const Mat3 Rt = T_w_c2.rotation().transpose();
  const Vec3 c2 = T_w_c2.translation();
  const Vec3 d2 = T_w_c2.rotation() * b.normalized();
  // Closest point of the robot ray to the second camera's ray through the match.
  const Vec3 w = ray.origin - c2;
  const double a = ray.dir.dot(ray.dir), bb = ray.dir.dot(d2), c = d2.dot(d2);
  const double den = a * c - bb * bb;
  if (!(std::abs(den) > 1e-12)) return std::nullopt;
  const double t = (bb * d2.dot(w) - c * ray.dir.dot(w)) / den;
  if (!(t > 0)) return std::nullopt;
  auto project = [&](double tt, Vec2& uv, Mat23* J) { return cam2.project(Rt * (ray.at(tt) - c2), uv, J); };
  Vec2 uv, ua, ub;
  Mat23 Jp;
  if (!project(t, uv, &Jp) || !project(0.99 * t, ua, nullptr) || !project(1.01 * t, ub, nullptr)) return std::nullopt;
  Vec2 dir = ub - ua;
  if (!(dir.norm() > 1e-9)) return std::nullopt;
  dir.normalize();
  const Vec2 n(-dir.y(), dir.x());
  AlignmentRow row;
  row.J = n.transpose() * Jp * geometry::point_in_camera_pose_jacobian(T_w_c2, ray.at(t) - c2);
  row.r = n.dot(uv2 - uv);
  return row;
}

AlignmentFit fit_alignment(const std::vector<AlignmentRow>& rows, const Mat6& S, double pixel_sigma, int min_inliers) {
  AlignmentFit fit;
  if (static_cast<int>(rows.size()) < min_inliers || rows.empty()) return fit;
  // Prior information; a pose component with (near) zero variance is held fixed.
  const Eigen::SelfAdjointEigenSolver<Mat6> es(0.5 * (S + S.transpose()));
  const double floor = 1e-12 * std::max(es.eigenvalues().maxCoeff(), 1e-300);
  const Mat6 info_prior =
      es.eigenvectors() * es.eigenvalues().cwiseMax(floor).cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  std::vector<char> inlier(rows.size(), 1);
  Vec6 xi = Vec6::Zero();
  Mat6 A = info_prior;
  double sigma = pixel_sigma;
  for (int pass = 0; pass < 3; ++pass) {
    A = info_prior;
    Vec6 g = Vec6::Zero();
    for (std::size_t k = 0; k < rows.size(); ++k) {
      if (!inlier[k]) continue;
      A += rows[k].J.transpose() * rows[k].J / (sigma * sigma);
      g += rows[k].J.transpose() * rows[k].r / (sigma * sigma);
    }
    xi = A.ldlt().solve(g);
    // Residual scale of the fit (robust), never below the pixel noise; 3σ outliers out.
    std::vector<double> e;
    e.reserve(rows.size());
    for (const auto& row : rows) e.push_back(std::abs(row.r - row.J.dot(xi)));
    std::vector<double> sorted = e;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    sigma = std::max(pixel_sigma, 1.4826 * sorted[sorted.size() / 2]);
    int kept = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) kept += (inlier[k] = e[k] <= 3.0 * sigma) ? 1 : 0;
    fit.inliers = kept;
    if (kept < min_inliers) return fit;  // no consistent correction
  }
  const Mat6 cov = A.inverse();
  fit.ok = true;
  fit.xi = xi;
  fit.cov = 0.5 * (cov + cov.transpose());
  fit.sigma_px = sigma;
  return fit;
}

PoseWithCovariance apply_alignment(const PoseWithCovariance& pose, const AlignmentFit& fit) {
  PoseWithCovariance p;
  p.T_w_c = geometry::SE3(geometry::so3_exp(fit.xi.tail<3>()) * pose.T_w_c.rotation(),
                          pose.T_w_c.translation() + fit.xi.head<3>());
  p.cov = fit.cov;
  return p;
}

}  // namespace parallax::coop
