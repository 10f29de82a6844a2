#include "parallax/ekf/second_view.hpp"

#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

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
  out.R_pixel = pixel_sigma * pixel_sigma * Mat2::Identity();
  out.J_pose = J_pose;
  out.R = out.R_pixel + J_pose * view.pose.cov * J_pose.transpose();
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

bool linearize_second_view(const State& s, int feature, const SecondViewMeasurement& m, const Eigen::VectorXd& y_lin,
                           SecondViewLinearization& out) {
  if (feature < 0 || feature >= s.feature_count()) return false;
  out.param = s.features()[static_cast<std::size_t>(feature)].param;
  if (y_lin.size() != s.features()[static_cast<std::size_t>(feature)].size() || !y_lin.allFinite()) return false;
  out.y_lin = y_lin;
  out.p_lin = out.param == FeatureParametrization::kInverseDepth ? inverse_depth_to_xyz(Vec6(y_lin)) : Vec3(y_lin);
  out.H_y.resize(2, y_lin.size());
  Vec2 uv;
  return second_view_model(s, feature, m)(y_lin, out.h_lin, out.H_y) &&
         project_xyz_second(geometry::Camera(m.intrinsics), m.T_w_c2, out.p_lin, uv, &out.J_p);
}

namespace {

/// remove_second_view needs the state to hold at least this share of the measurement's noise
/// in its own uncertainty (the removal's gain is then at most 1 / share).
constexpr double kMinRemovableShare = 0.1;

/// The kept linear measurement at the feature's current estimate: H (H_y, or J_p once the
/// feature is XYZ) and ν = z − h_lin − H (y − y_lin) (with p and p_lin for XYZ).
bool current_linearization(const State& s, int feature, const SecondViewMeasurement& m,
                           const SecondViewLinearization& lin, Eigen::Matrix<double, 2, Eigen::Dynamic>& H, Vec2& nu) {
  const Eigen::VectorXd y = s.feature_mean(feature);
  const FeatureParametrization param = s.features()[static_cast<std::size_t>(feature)].param;
  if (param == lin.param && lin.H_y.cols() == y.size() && lin.y_lin.size() == y.size()) {
    H = lin.H_y;
    nu = m.z - lin.h_lin - lin.H_y * (y - lin.y_lin);
  } else if (param == FeatureParametrization::kXyz) {
    H = lin.J_p;
    nu = m.z - lin.h_lin - lin.J_p * (Vec3(y) - lin.p_lin);
  } else {
    return false;  // not reached: features are converted to XYZ, never back
  }
  return H.allFinite() && nu.allFinite();
}

}  // namespace

namespace {

/// The joint linear model of the kept measurement on a = [y; n] (n only with a view): its
/// covariance P_a, Jacobian H_a, innovation ν at the current estimate, and the noise R.
struct JointModel {
  Eigen::MatrixXd P;
  Eigen::Matrix<double, 2, Eigen::Dynamic> H;
  Vec2 nu = Vec2::Zero();
  Mat2 R = Mat2::Identity();
  int k = 0;  ///< the feature's share of a
};

bool joint_model(const State& s, int feature, const SecondViewMeasurement& m, const SecondViewLinearization& lin,
                 const StateHelper::Nuisance* view, JointModel& out) {
  Eigen::Matrix<double, 2, Eigen::Dynamic> H;
  Vec2 nu;
  if (!current_linearization(s, feature, m, lin, H, nu)) return false;
  const FeatureBlock& f = s.features()[static_cast<std::size_t>(feature)];
  const int k = f.size();
  out.k = k;
  if (!view) {
    out.P = s.feature_covariance(feature);
    out.H = H;
    out.nu = nu;
    out.R = m.R;
    return true;
  }
  const int nv = static_cast<int>(view->J.cols());
  if (view->offset < 0 || view->offset + nv > s.dim() || !view->J.allFinite()) return false;
  const Eigen::MatrixXd& P = s.covariance();
  out.P.resize(k + nv, k + nv);
  out.P.topLeftCorner(k, k) = P.block(f.offset, f.offset, k, k);
  out.P.topRightCorner(k, nv) = P.block(f.offset, view->offset, k, nv);
  out.P.bottomLeftCorner(nv, k) = P.block(view->offset, f.offset, nv, k);
  out.P.bottomRightCorner(nv, nv) = P.block(view->offset, view->offset, nv, nv);
  out.H.resize(2, k + nv);
  out.H.leftCols(k) = H;
  out.H.rightCols(nv) = view->J;
  out.nu = nu - view->J * s.mean().segment(view->offset, nv);
  out.R = m.R_pixel;
  return out.nu.allFinite();
}

}  // namespace

double second_view_delayed_chi2(const State& s, int feature, const SecondViewMeasurement& m,
                                const SecondViewLinearization& lin, double* teeth, const StateHelper::Nuisance* view) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (feature < 0 || feature >= s.feature_count()) return nan;
  JointModel jm;
  if (!joint_model(s, feature, m, lin, view, jm)) return nan;
  const Eigen::MatrixXd& Pa = jm.P;
  const auto& H = jm.H;
  const Vec2& nu = jm.nu;
  Mat2 negS = jm.R - H * Pa * H.transpose();
  negS = 0.5 * (negS + negS.transpose()).eval();
  const Eigen::LLT<Mat2> neg(negS);
  if (neg.info() != Eigen::Success) {
    // The estimate has moved so far from the fusion point that the kept linearisation no longer
    // holds the measurement's information: test the measurement against the current
    // estimate (which still holds it: a weaker, but valid test).
    if (teeth) *teeth = std::numeric_limits<double>::infinity();
    const Eigen::LLT<Mat2> llt(H * Pa * H.transpose() + jm.R);
    return llt.info() == Eigen::Success ? nu.dot(llt.solve(nu)) : nan;
  }
  const Eigen::MatrixXd PHt = Pa * H.transpose();   // (k [+ 6]) × 2
  const Eigen::VectorXd da = -PHt * neg.solve(nu);  // a₋ − a (S₋⁻¹ = −(−S₋)⁻¹)
  const Eigen::MatrixXd P_minus = Pa + PHt * neg.solve(PHt.transpose());
  const Vec2 nu_minus = nu - H * da;
  const Mat2 Pzz = H * P_minus * H.transpose();
  if (teeth) {
    const auto Hy = H.leftCols(jm.k);
    const Mat2 Pzz_y = Hy * P_minus.topLeftCorner(jm.k, jm.k) * Hy.transpose();
    *teeth = std::sqrt(std::max(0.0, Pzz_y.trace()) / m.R.trace());
  }
  const Eigen::LLT<Mat2> llt(Pzz + jm.R);
  if (llt.info() != Eigen::Success) return nan;
  return nu_minus.dot(llt.solve(nu_minus));
}

bool remove_second_view(State& s, int feature, const SecondViewMeasurement& m, const SecondViewLinearization& lin,
                        const StateHelper::Nuisance* view) {
  if (feature < 0 || feature >= s.feature_count()) return false;
  JointModel jm;
  if (!joint_model(s, feature, m, lin, view, jm)) return false;
  // Well-conditioned only: where the measurement holds nearly all that is known of the
  // feature (R − H P Hᵀ ≈ 0), the removal's gain is huge and, with the linearisation error of
  // a wrong match, throws the state far off.
  const Mat2 negS = jm.R - jm.H * jm.P * jm.H.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat2> es(0.5 * (negS + negS.transpose()));
  if (!(es.eigenvalues().minCoeff() >= kMinRemovableShare * jm.R.eigenvalues().real().minCoeff())) return false;
  const Eigen::Matrix<double, 2, Eigen::Dynamic> H = jm.H.leftCols(jm.k);
  return StateHelper::remove_feature_measurement(s, feature, H, jm.nu, jm.R, view);
}

}  // namespace parallax::ekf
