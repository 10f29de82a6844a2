#pragma once
/// The keyframe a robot sends to the cooperative initializer (docs/method.md, "Keyframes: what
/// a robot sends"), selected from the filter's last accepted frame: its inlier inverse-depth
/// features whose depth is still uncertain (σ_ρ/ρ above sigma_ratio), then its converged
/// features (σ_d/d at most sigma_ratio, or XYZ), the most certain first, flagged `anchor` for
/// the initializer's view alignment only — never a feature whose cooperative update is still on
/// probation (were it wrong, the alignment of the next second view would follow it). The pose with its
/// [δp; δθ] covariance. Descriptors and patches are not filled here: coop::describe_features
/// adds them from the image.
#include "parallax/slam/mono_slam.hpp"

namespace parallax::slam {

struct KeyframeSelection {
  double sigma_ratio = 0.1;  ///< EkfOptions::keyframe_sigma_ratio
  /// Anchor candidates to return (all converged ones when negative); the caller keeps the
  /// first `anchors` of them that can be described.
  int anchor_candidates = -1;
};

RobotKeyframe select_keyframe(const MonoSlam& slam, AgentId robot_id, KeyframeSeq seq,
                              const KeyframeSelection& options);

}  // namespace parallax::slam
