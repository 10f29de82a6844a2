#pragma once
/// The EKF state: camera block + features, mean and covariance. The covariance is private; all
/// covariance algebra lives in StateHelper (after OpenVINS State / StateHelper).
///
/// Layout of x (and of the rows/columns of P):
///   [0, 13)              camera: r^W (0..2), q^WR [w x y z] (3..6), v^W (7..9), ω^R (10..12)
///   [offset_i, +size_i)  feature i: inverse depth (x0, y0, z0, θ, φ, ρ) or XYZ (x, y, z)
///   [offset_v, +6)       view block v: the pose error n_v = [δp; δθ] of a second camera (a
///                        human keyframe) whose cooperative measurements are still on probation
/// Features are stored in insertion order, each block contiguous; view blocks sit between them
/// wherever they were added (features added later come after them). Deleting or converting a
/// feature, or removing a view block, shifts the offsets of every block after it. features()
/// lists only features, views() only view blocks.
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "parallax/ekf/models.hpp"
#include "parallax/geometry/types.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::ekf {

struct FeatureBlock {
  FeatureId id = 0;
  FeatureParametrization param = FeatureParametrization::kInverseDepth;
  int offset = 0;  ///< first row/column in x and P
  int size() const { return param == FeatureParametrization::kInverseDepth ? kInverseDepthSize : kXyzSize; }
};

/// The pose error of one second view, a static 6-vector (zero process noise).
struct ViewBlock {
  std::uint64_t key = 0;  ///< the caller's name for the view
  int offset = 0;         ///< first row/column in x and P
  static constexpr int kSize = 6;
};

class State {
 public:
  /// Camera-only state with the given mean and covariance (q is normalised).
  State(const Vec13& x_camera, const Mat13& P_camera);

  int dim() const { return static_cast<int>(x_.size()); }
  Vec13 camera() const { return x_.head<kCameraStateSize>(); }
  Vec3 r() const { return x_.segment<3>(0); }
  Quat q() const { return Quat(x_(3), x_(4), x_(5), x_(6)); }
  Vec3 v() const { return x_.segment<3>(7); }
  Vec3 w() const { return x_.segment<3>(10); }
  /// T_w_c of the camera.
  geometry::SE3 pose() const { return geometry::SE3(q(), r()); }
  Mat13 camera_covariance() const { return P_.topLeftCorner<kCameraStateSize, kCameraStateSize>(); }
  /// 6×6 pose covariance over [δp; δθ] (world-frame rotation error; docs/DEVELOPING.md).
  Mat6 pose_covariance() const;

  const std::vector<FeatureBlock>& features() const { return features_; }
  int feature_count() const { return static_cast<int>(features_.size()); }
  /// Index of a feature by id, or -1.
  int find(FeatureId id) const;

  const std::vector<ViewBlock>& views() const { return views_; }
  int view_count() const { return static_cast<int>(views_.size()); }
  /// Index of a view block by key, or -1.
  int find_view(std::uint64_t key) const;
  Vec6 view_mean(int v) const { return x_.segment<6>(views_[v].offset); }
  Mat6 view_covariance(int v) const { return P_.block<6, 6>(views_[v].offset, views_[v].offset); }

  /// Read-only whole mean and covariance (tests, diagnostics).
  const Eigen::VectorXd& mean() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return P_; }

  Vec6 inverse_depth(int i) const { return x_.segment<6>(features_[i].offset); }
  Mat6 inverse_depth_covariance(int i) const { return P_.block<6, 6>(features_[i].offset, features_[i].offset); }
  /// Point in the world (converted from inverse depth if needed) and its 3×3 covariance.
  Vec3 point(int i) const;
  Mat3 point_covariance(int i) const;
  /// σ of the inverse depth (inverse-depth features), else NaN.
  double sigma_rho(int i) const;
  /// Mean of a feature (first size() entries valid) and its covariance block.
  Eigen::VectorXd feature_mean(int i) const { return x_.segment(features_[i].offset, features_[i].size()); }
  Eigen::MatrixXd feature_covariance(int i) const {
    return P_.block(features_[i].offset, features_[i].offset, features_[i].size(), features_[i].size());
  }

  /// Is every entry of x and the diagonal of P finite, with a positive diagonal?
  bool is_finite() const;

 private:
  friend class StateHelper;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  std::vector<FeatureBlock> features_;
  std::vector<ViewBlock> views_;
  /// StateHelper::update's work space (P Hᵀ, S), kept between updates: a fresh ~1 MB buffer per
  /// update costs its page faults (~0.3 ms at 100 features), as much as forming P Hᵀ itself.
  std::vector<double> scratch_pht_, scratch_s_;
};

/// One 2-D image measurement of one feature, linearised: z − h(x̂) ≈ H_c δ[r; q] + H_f δy.
struct FeatureMeasurement {
  int feature = -1;  ///< index into State::features()
  Vec2 residual = Vec2::Zero();
  bool has_camera = true;  ///< false for measurements that involve only the feature (second camera)
  Mat27 H_c = Mat27::Zero();
  Eigen::Matrix<double, 2, 6> H_f = Eigen::Matrix<double, 2, 6>::Zero();  ///< first size() columns used
  Mat2 R = Mat2::Identity();
};

}  // namespace parallax::ekf
