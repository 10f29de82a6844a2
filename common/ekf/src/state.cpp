#include "parallax/ekf/state.hpp"

#include <cmath>
#include <limits>

namespace parallax::ekf {

State::State(const Vec13& x_camera, const Mat13& P_camera) : x_(x_camera), P_(P_camera) {
  x_.segment<4>(3).normalize();
}

Mat6 State::pose_covariance() const {
  // [δp; δθ] = J [δr; δq], J = blockdiag(I₃, ∂δθ/∂q)
  Eigen::Matrix<double, 6, 7> J = Eigen::Matrix<double, 6, 7>::Zero();
  J.topLeftCorner<3, 3>().setIdentity();
  J.bottomRightCorner<3, 4>() = rotation_error_jacobian(q());
  return J * P_.topLeftCorner<7, 7>() * J.transpose();
}

int State::find(FeatureId id) const {
  for (int i = 0; i < feature_count(); ++i) {
    if (features_[i].id == id) return i;
  }
  return -1;
}

int State::find_view(std::uint64_t key) const {
  for (int v = 0; v < view_count(); ++v) {
    if (views_[v].key == key) return v;
  }
  return -1;
}

Vec3 State::point(int i) const {
  const auto& f = features_[i];
  if (f.param == FeatureParametrization::kXyz) return x_.segment<3>(f.offset);
  return inverse_depth_to_xyz(x_.segment<6>(f.offset));
}

Mat3 State::point_covariance(int i) const {
  const auto& f = features_[i];
  if (f.param == FeatureParametrization::kXyz) return P_.block<3, 3>(f.offset, f.offset);
  Mat36 J;
  inverse_depth_to_xyz(x_.segment<6>(f.offset), &J);
  return J * P_.block<6, 6>(f.offset, f.offset) * J.transpose();
}

double State::sigma_rho(int i) const {
  const auto& f = features_[i];
  if (f.param != FeatureParametrization::kInverseDepth) return std::numeric_limits<double>::quiet_NaN();
  return std::sqrt(std::max(0.0, P_(f.offset + 5, f.offset + 5)));
}

bool State::is_finite() const {
  if (!x_.allFinite()) return false;
  const auto d = P_.diagonal();
  return d.allFinite() && (d.array() >= 0.0).all();
}

}  // namespace parallax::ekf
