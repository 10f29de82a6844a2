#pragma once
/// Inverse-depth monocular EKF SLAM with 1-point RANSAC (Civera, Davison, Montiel T-RO 2008;
/// Civera, Grasa, Davison, Montiel JFR 2010), as a library: feed frames, read the state.
///
/// Per frame (process_frame):
///  1. validate (CV_8UC1 of the camera's size, strictly increasing stamp; else rejected,
///     counted, state untouched);
///  2. predict (constant velocity, StateHelper::predict);
///  3. active search: every feature that projects into the image is searched by NCC (≥ ncc
///     threshold) inside its 95 % innovation ellipse, with its stored patch warped to the
///     predicted view (plane through the feature, normal along its initialisation ray);
///  4. 1-point RANSAC: hypotheses are single-match EKF mean updates; the largest consensus
///     (|z − h| < threshold px) is applied as one EKF update ("low-innovation inliers"), then the
///     remaining matches are re-predicted and those inside the χ² gate ("rescued high-innovation
///     inliers") are applied in a second, partial update;
///  5. map management: delete features found in < 50 % of > 5 searches; convert inverse depth
///     → XYZ when the linearity index drops below 0.1; add Shi–Tomasi corners (masked around
///     predicted features) by undelayed inverse-depth initialisation until ≥ min features are
///     in view.
/// Scale: with known points (a starting target, e.g. a marker's corners with their pixels in
/// the first frame) the world frame and metric scale are fixed; without, the first camera is
/// the world origin (or the given initial pose) and the scale is set by ρ0 (Sim(3) evaluation).
#include <chrono>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/ekf/options.hpp"
#include "parallax/ekf/state.hpp"
#include "parallax/ekf/state_helper.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::vision {
class Brief;
}

namespace parallax::ekf {

/// A point of a known starting target: its world position and its pixel in the first frame.
struct KnownPoint {
  Vec3 p_w = Vec3::Zero();
  Vec2 uv = Vec2::Zero();
};

struct FrameStats {
  std::int64_t frame = -1;  ///< index among accepted frames
  TimestampNs stamp = 0;
  bool accepted = false;
  std::string reject_reason;
  int features_in_state = 0;
  int predicted = 0;    ///< features projected into the image and searched
  int matched = 0;      ///< NCC match inside the gate
  int inliers = 0;      ///< low-innovation + rescued
  int rescued = 0;
  int new_features = 0;
  int deleted = 0;
  int converted = 0;
  int coop_applied = 0;  ///< cooperative updates applied since the previous frame
  double time_ms = 0.0;
  /// Breakdown of time_ms: prediction, active search, RANSAC + updates, map management.
  double predict_ms = 0.0, search_ms = 0.0, update_ms = 0.0, map_ms = 0.0;
};

/// Life of one landmark (for landmarks.csv / convergence.csv, docs/run_folder.md).
struct LandmarkRecord {
  FeatureId id = 0;
  bool known = false;              ///< a starting-target point
  std::int64_t birth_frame = 0;
  Vec2 birth_uv = Vec2::Zero();
  Vec3 anchor_w = Vec3::Zero();    ///< camera centre at birth (estimate)
  Vec3 ray_w = Vec3::UnitZ();      ///< unit birth ray (estimate)
  std::int64_t deleted_frame = -1;
  std::int64_t converged_frame = -1;
  std::int64_t coop_frame = -1;
  int coop_updates = 0;
  double depth = 0.0;              ///< latest depth along the birth ray from the anchor
  double depth_sigma = 0.0;
  std::optional<double> gt_depth;  ///< exact depth along the birth ray, when known
  /// (depth, depth σ) for the first 100 frames of life (index = age).
  std::vector<std::pair<double, double>> history;
};

struct CoopStats {
  int applied = 0;
  int ignored_deleted = 0;  ///< feature no longer in the state
  int rejected = 0;         ///< non-finite or inconsistent input
  int gated = 0;            ///< failed the χ² gate
  int not_initialized = 0;  ///< match status other than kInitialized (nothing to apply)
};

struct SlamCounters {
  std::int64_t frames_accepted = 0;
  std::int64_t frames_rejected = 0;
  std::int64_t features_created = 0;
  std::int64_t features_deleted = 0;
  std::int64_t features_converted = 0;
  CoopStats coop;  ///< accumulated over every apply_cooperative call
};

/// A feature as seen in the last frame (display, keyframes).
struct TrackedFeature {
  FeatureId id = 0;
  Vec2 uv = Vec2::Zero();  ///< measured pixel (or predicted if not matched)
  bool predicted = false;
  bool matched = false;
  bool inlier = false;
  FeatureParametrization param = FeatureParametrization::kInverseDepth;
};

class MonoSlam {
 public:
  /// Throws std::invalid_argument for invalid intrinsics or options (message names the field).
  MonoSlam(const geometry::CameraIntrinsics& intrinsics, const EkfOptions& options,
           const geometry::SE3& T_w_c0 = geometry::SE3(), std::vector<KnownPoint> known_points = {});
  ~MonoSlam();
  MonoSlam(const MonoSlam&) = delete;
  MonoSlam& operator=(const MonoSlam&) = delete;

  FrameStats process_frame(TimestampNs stamp, const cv::Mat& gray);

  /// Cooperative landmark update (see StateHelper::iterated_feature_update): for each match
  /// with status kInitialized, the feature's projection into the second camera of its view,
  /// R = σ²_px I + J_pose Σ_pose J_poseᵀ, χ²-gated iterated EKF. Exact whenever it arrives: the
  /// measurement involves only the (static) feature.
  CoopStats apply_cooperative(const LandmarkUpdate& update);

  /// Keyframe of the last accepted frame: inverse-depth features seen in it whose σ_ρ/ρ is above
  /// keyframe_sigma_ratio, with BRIEF descriptors (full and half resolution) at their pixels;
  /// then up to `anchors` converged features seen in it (σ_d/d at most keyframe_sigma_ratio,
  /// or XYZ; the most certain first), flagged `anchor` (for the view alignment only); pose
  /// with [δp; δθ] covariance.
  RobotKeyframe make_keyframe(AgentId robot_id, KeyframeSeq seq, const vision::Brief& brief,
                              bool with_image = false, int anchors = 0) const;

  /// Set the exact depth along the birth ray of a landmark (ground truth, evaluation only).
  void set_ground_truth_depth(FeatureId id, double depth);

  bool initialized() const { return state_ != nullptr; }
  const State& state() const;  ///< throws std::logic_error before the first frame
  PoseWithCovariance pose() const;
  const geometry::Camera& camera() const { return camera_; }
  const EkfOptions& options() const { return options_; }
  std::int64_t frame_index() const { return frame_; }
  TimestampNs last_stamp() const { return last_stamp_; }
  const SlamCounters& counters() const { return counters_; }
  const std::vector<LandmarkRecord>& landmarks() const { return records_; }  ///< indexed by id
  const std::vector<FeatureId>& born_last_frame() const { return born_; }
  const std::vector<TrackedFeature>& tracked() const { return tracked_; }

 private:
  struct Track;
  struct Candidate;
  void initialize(const cv::Mat& gray);
  void search(const cv::Mat& gray, std::vector<Candidate>& cands, FrameStats& st);
  void ransac_update(std::vector<Candidate>& cands, FrameStats& st);
  void manage_map(const cv::Mat& gray, FrameStats& st);
  void add_features(const cv::Mat& gray, FrameStats& st);
  void update_records();
  bool linearise(int feature, const Vec2& z, FeatureMeasurement& m, Vec2* h = nullptr) const;
  bool predict_pixel(const Eigen::VectorXd& x, int feature, Vec2& uv) const;
  bool project_current(int feature, Vec2& uv) const;
  bool predicted_patch(const Track& t, int feature, const Vec2& uv_pred, cv::Mat& out) const;
  int add_inverse_depth_feature(const cv::Mat& gray, const Vec2& uv);

  geometry::Camera camera_;
  EkfOptions options_;
  geometry::SE3 T_w_c0_;
  std::vector<KnownPoint> known_;
  std::unique_ptr<State> state_;
  std::unordered_map<FeatureId, Track> tracks_;
  std::vector<LandmarkRecord> records_;
  std::vector<FeatureId> born_;
  std::vector<TrackedFeature> tracked_;
  SlamCounters counters_;
  int coop_since_frame_ = 0;
  std::int64_t frame_ = -1;
  TimestampNs last_stamp_ = 0;
  FeatureId next_id_ = 0;
  cv::Mat last_gray_;
  std::mt19937_64 rng_;
};

}  // namespace parallax::ekf
