#pragma once
/// A feature seen by a second camera with a known pose: the cooperative measurement of the
/// robot's EKF (docs/method.md, "The cooperative EKF update"). A match gives the feature's
/// pixel z in the second image; the measurement model is the feature's projection there,
///     h(y) = π₂(R₂ᵀ (p(y) − c₂)),   R = σ²_px I + J_pose Σ_pose J_poseᵀ,
/// with J_pose = ∂h/∂[δp; δθ] of the second pose at the triangulated point (the pose's
/// uncertainty as measurement noise: the second camera is not in the robot's state). It
/// involves only the feature, so it is exact whenever it arrives and can be removed again
/// exactly (StateHelper::remove_feature_measurement) should the robot's own frames
/// contradict it.
#include "parallax/ekf/state_helper.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::ekf {

struct SecondViewMeasurement {
  Vec2 z = Vec2::Zero();
  geometry::CameraIntrinsics intrinsics;
  geometry::SE3 T_w_c2;
  Mat2 R = Mat2::Identity();
};

/// The measurement of feature `feature` of the state by the match (uv in the view, p_w its
/// triangulated point, used to linearise J_pose; the feature's estimate when p_w is zero or
/// does not project). false for invalid view data (non-finite pose or pixel, invalid
/// covariance or intrinsics) or a point that does not project.
bool make_second_view_measurement(const State& s, int feature, const SecondView& view, const Vec2& uv, const Vec3& p_w,
                                  double pixel_sigma, SecondViewMeasurement& out);

/// The feature model h(y), ∂h/∂y of a measurement, for the feature's parametrisation.
StateHelper::FeatureModel second_view_model(const State& s, int feature, const SecondViewMeasurement& m);

}  // namespace parallax::ekf
