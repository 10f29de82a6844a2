#include "parallax/ekf/second_view.hpp"

#include "parallax/ekf/models.hpp"

namespace parallax::ekf {

bool make_second_view_measurement(const State& s, int feature, const SecondView& view, const Vec2& uv, const Vec3& p_w,
                                  double pixel_sigma, SecondViewMeasurement& out) {
  if (!uv.allFinite() || !view.pose.T_w_c.is_finite() || !view.pose.cov.allFinite() ||
      !geometry::is_valid_covariance(view.pose.cov) || !view.intrinsics.validate().empty()) {
    return false;
  }
  const geometry::Camera cam2(view.intrinsics);
  Vec3 p_lin = p_w.allFinite() && p_w.norm() > 0 ? p_w : s.point(feature);
  Vec2 uv_lin;
  Mat26 J_pose;
  if (!project_xyz_second(cam2, view.pose.T_w_c, p_lin, uv_lin, nullptr, &J_pose)) {
    p_lin = s.point(feature);
    if (!project_xyz_second(cam2, view.pose.T_w_c, p_lin, uv_lin, nullptr, &J_pose)) return false;
  }
  out.z = uv;
  out.intrinsics = view.intrinsics;
  out.T_w_c2 = view.pose.T_w_c;
  out.R = pixel_sigma * pixel_sigma * Mat2::Identity() + J_pose * view.pose.cov * J_pose.transpose();
  return true;
}

StateHelper::FeatureModel second_view_model(const State& s, int feature, const SecondViewMeasurement& m) {
  const FeatureParametrization param = s.features()[feature].param;
  const geometry::Camera cam2(m.intrinsics);
  const geometry::SE3 T = m.T_w_c2;
  return [param, cam2, T](const Eigen::VectorXd& y, Vec2& h, Eigen::Matrix<double, 2, Eigen::Dynamic>& H) {
    if (param == FeatureParametrization::kInverseDepth) {
      Mat26 J;
      if (!(y(5) > 0) || !project_inverse_depth_second(cam2, T, Vec6(y), h, &J)) return false;
      H = J;
    } else {
      Mat23 J;
      if (!project_xyz_second(cam2, T, Vec3(y), h, &J)) return false;
      H = J;
    }
    return true;
  };
}

}  // namespace parallax::ekf
