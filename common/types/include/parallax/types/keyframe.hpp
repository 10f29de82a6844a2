#pragma once
/// Domain types exchanged between the robot EKF, the human camera and the cooperative
/// initializer. These are *not* wire types: common/dds converts them to/from idl/parallax.idl.
///
/// Frames: T_w_c is world-from-camera. Pose covariances are 6×6 over [δp; δθ] (see se3.hpp).
/// Inverse-depth feature (Civera, Davison, Montiel, T-RO 2008): y = (x0, y0, z0, θ, φ, ρ),
/// the anchor (camera centre at first observation) in world coordinates, azimuth θ and
/// elevation φ of the ray, inverse depth ρ along it:
///     p_w = (x0, y0, z0) + m(θ, φ) / ρ,   m(θ, φ) = (cos φ sin θ, −sin φ, cos φ cos θ).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax {

using Descriptor = std::array<std::uint8_t, 32>;  ///< 256-bit BRIEF

enum class AgentRole : std::uint8_t { kRobot = 0, kHuman = 1, kInitializer = 2 };

struct PoseWithCovariance {
  geometry::SE3 T_w_c;
  Mat6 cov = Mat6::Zero();  ///< over [δp; δθ]
};

enum class FeatureParametrization : std::uint8_t { kInverseDepth = 0, kXyz = 1 };

/// One robot feature as the cooperative initializer needs it.
struct KeyframeFeature {
  FeatureId id = 0;
  Vec2 uv = Vec2::Zero();   ///< pixel in the robot keyframe image
  Descriptor descriptor{};  ///< BRIEF at uv in the robot image (unrotated)
  /// BRIEF at uv/2 in the half-resolution robot image (cv::pyrDown), for a second view that
  /// sees the feature at less than half the robot's scale (see coop::CoopOptions::half_scale_below).
  Descriptor descriptor_half{};
  bool has_descriptor_half = false;
  /// An already converged map feature sent only to align the second view's reported pose
  /// (coop view alignment); it is answered kAnchor, never initialized.
  bool anchor = false;
  /// Appearance for the warped-patch and SIFT scorers (coop::ScorerKind), empty when not sent:
  /// `patch` is the RobotKeyframe::patch_side² gray levels (row-major) centred on round(uv) of
  /// the robot image, `patch_half` the same centred on round(uv/2) of its half-resolution image
  /// (cv::pyrDown) and `patch_quarter` on round(uv/4) of the quarter-resolution one (pyrDown
  /// twice); `sift` is OpenCV's 128-byte SIFT descriptor (CV_8U) of the upright keypoint at uv
  /// of diameter RobotKeyframe::sift_size.
  std::vector<std::uint8_t> patch, patch_half, patch_quarter, sift;
  FeatureParametrization parametrization = FeatureParametrization::kInverseDepth;
  Vec6 inverse_depth = Vec6::Zero();  ///< (x0, y0, z0, θ, φ, ρ); valid for kInverseDepth
  Mat6 inverse_depth_cov = Mat6::Zero();
  Vec3 p_w = Vec3::Zero();  ///< valid for kXyz
  Mat3 p_w_cov = Mat3::Zero();
};

struct RobotKeyframe {
  AgentId robot_id = 0;
  KeyframeSeq seq = 0;
  TimestampNs stamp = 0;
  geometry::CameraIntrinsics intrinsics;
  PoseWithCovariance pose;  ///< estimated T_w_c of the robot camera at this keyframe
  std::vector<KeyframeFeature> features;
  cv::Mat image;           ///< optional (empty or CV_8UC1): display, and the matcher's back-match
  int patch_side = 0;      ///< side of every feature's patch (odd); 0: no patches
  double sift_size = 0.0;  ///< keypoint diameter of the features' SIFT descriptors; 0: none
};

enum class ImageEncoding : std::uint8_t { kRaw = 0, kPng = 1, kJpeg = 2 };

struct HumanKeyframe {
  AgentId human_id = 0;
  KeyframeSeq seq = 0;
  TimestampNs stamp = 0;
  geometry::CameraIntrinsics intrinsics;
  PoseWithCovariance pose;  ///< known T_w_c (from the human's sensors) and its covariance
  cv::Mat image;            ///< CV_8UC1, intrinsics.width × intrinsics.height
};

/// Outcome of the cooperative initializer for one feature: exactly one per feature.
enum class MatchStatus : std::uint8_t {
  kInitialized = 0,          ///< matched and triangulated
  kOutsideCommonRegion = 1,  ///< its search segment does not meet the common region
  kOutsideImage2 = 2,        ///< the segment projects outside the second image
  kNoMatch = 3,              ///< best cost above the threshold
  kAmbiguous = 4,            ///< best and second-best costs too close
  kLowParallax = 5,          ///< triangulated with parallax under φ_min
  kBehindCamera = 6,         ///< triangulated point behind either camera
  kInvalidFeature = 7,       ///< non-finite or inconsistent feature data
  kAnchor = 8,               ///< an anchor (KeyframeFeature::anchor): used to align the view, never initialized
  kUnverified = 9,           ///< the best candidate failed a verification (sub-pixel alignment, back-match)
};
const char* to_string(MatchStatus s);
inline constexpr int kMatchStatusCount = 10;

/// The second camera of a landmark update (a human keyframe, or another robot's camera).
struct SecondView {
  AgentId agent_id = 0;
  KeyframeSeq seq = 0;
  TimestampNs stamp = 0;
  geometry::CameraIntrinsics intrinsics;
  PoseWithCovariance pose;  ///< the pose the matches were made with (the initializer's aligned pose)
  /// The pose as the view's owner reported it, independent of the robot's features; absent
  /// (an older writer) means the same as `pose`.
  std::optional<PoseWithCovariance> reported;
};

struct LandmarkMatch {
  FeatureId feature_id = 0;
  MatchStatus status = MatchStatus::kNoMatch;
  std::int32_t view_index = -1;   ///< index into LandmarkUpdate::views; -1 when unmatched
  Vec2 uv_second = Vec2::Zero();  ///< matched pixel in the second image
  Vec3 p_w = Vec3::Zero();        ///< triangulated point
  Mat3 p_w_cov = Mat3::Zero();
  double cost = 0.0;  ///< Hamming distance of the best match (bits)
  double parallax_rad = 0.0;
};

struct LandmarkUpdate {
  AgentId robot_id = 0;
  KeyframeSeq keyframe_seq = 0;  ///< the robot keyframe this answers
  TimestampNs stamp = 0;         ///< when the initializer produced it
  std::vector<SecondView> views;
  std::vector<LandmarkMatch> matches;
};

/// One landmark of a robot's map for the live viewer (AgentStatus::landmarks).
struct LandmarkSummary {
  FeatureId id = 0;
  Eigen::Vector3f p_w = Eigen::Vector3f::Zero();  ///< [m], world frame
  bool cooperative = false;                       ///< holds a cooperative update
};

struct AgentStatus {
  AgentId agent_id = 0;
  AgentRole role = AgentRole::kRobot;
  std::string state;  ///< "starting", "running", "finished", "failed"
  TimestampNs stamp = 0;
  std::int64_t seq = 0;  ///< status sequence number, increasing per agent
  std::int64_t frames = 0;
  std::int64_t features = 0;
  std::int64_t keyframes_sent = 0;
  std::int64_t updates_applied = 0;
  std::int64_t messages_rejected = 0;
  std::int64_t bytes_sent = 0;
  // What the live viewer draws (docs/viewer.md); empty for agents that have none.
  std::optional<PoseWithCovariance> pose;  ///< estimated T_w_c (robot), latest keyframe's (human)
  std::optional<geometry::SE3> true_pose;  ///< ground truth at the same frame
  std::optional<geometry::CameraIntrinsics> camera;
  std::vector<Eigen::Vector3f> path;       ///< estimated camera centres, oldest first, decimated
  std::vector<Eigen::Vector3f> true_path;  ///< true camera centres of the same frames, or empty
  std::vector<LandmarkSummary> landmarks;  ///< the features in the state
};

}  // namespace parallax
