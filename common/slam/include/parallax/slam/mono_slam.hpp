#pragma once
/// Inverse-depth monocular EKF SLAM with 1-point RANSAC (Civera, Davison, Montiel T-RO 2008;
/// Civera, Grasa, Davison, Montiel JFR 2010), as a library: feed frames and cooperative
/// updates, read the state (docs/method.md, "The robot's filter").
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
///  5. probation of the cooperative updates (see apply_cooperative);
///  6. map management: delete features found in < 50 % of > 5 searches; convert inverse depth
///     → XYZ when the linearity index drops below 0.1; add Shi–Tomasi corners (masked around
///     predicted features) by undelayed inverse-depth initialisation until ≥ min features are
///     in view.
/// Scale: with known points (a starting target, e.g. a marker's corners with their pixels in
/// the first frame) the world frame and metric scale are fixed; without, the first camera is
/// the world origin (or the given initial pose) and the scale is set by ρ0 (Sim(3) evaluation).
///
/// The filter keeps no evaluation bookkeeping: observers (LandmarkLedger) read events() and
/// the state after each frame.
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/ekf/options.hpp"
#include "parallax/ekf/second_view.hpp"
#include "parallax/ekf/state.hpp"
#include "parallax/ekf/state_helper.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::slam {

using ekf::EkfOptions;
using ekf::State;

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
  int predicted = 0;  ///< features projected into the image and searched
  int matched = 0;    ///< NCC match inside the gate
  int inliers = 0;    ///< low-innovation + rescued
  int rescued = 0;
  int new_features = 0;
  int deleted = 0;
  int converted = 0;
  int coop_applied = 0;   ///< cooperative updates applied since the previous frame
  int coop_reverted = 0;  ///< cooperative updates reverted in this frame's probation
  double time_ms = 0.0;
  /// Breakdown of time_ms: prediction, active search, RANSAC + updates, map management.
  double predict_ms = 0.0, search_ms = 0.0, update_ms = 0.0, map_ms = 0.0;
};

struct CoopStats {
  int applied = 0;
  int ignored_deleted = 0;  ///< feature no longer in the state
  int rejected = 0;         ///< non-finite or inconsistent input
  int gated = 0;            ///< failed the χ² gate
  int not_initialized = 0;  ///< match status other than kInitialized (nothing to apply)
  int refused = 0;          ///< the feature already failed a probation coop_max_reverts times
  int on_probation = 0;     ///< the feature is on probation from an earlier update
  int little_gain = 0;      ///< the robot already knows the feature about as well (coop_min_gain)
};

struct SlamCounters {
  std::int64_t frames_accepted = 0;
  std::int64_t frames_rejected = 0;
  std::int64_t features_created = 0;
  std::int64_t features_deleted = 0;
  std::int64_t features_converted = 0;
  CoopStats coop;                       ///< accumulated over every apply_cooperative call
  std::int64_t coop_reverted = 0;       ///< updates whose probation failed (information removed)
  std::int64_t coop_revert_failed = 0;  ///< … whose removal was not possible: feature deleted instead
  std::int64_t coop_confirmed = 0;      ///< updates that passed their probation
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

/// What changed in the map: what a frame did, with the cooperative updates applied before it.
struct SlamEvents {
  struct Born {
    FeatureId id = 0;
    Vec2 uv = Vec2::Zero();
    bool known = false;  ///< a starting-target point
  };
  /// A cooperative event of a feature: the frame index it happened at (the last accepted frame
  /// for an update applied between frames) and a number increasing over the filter's life.
  struct Coop {
    FeatureId id = 0;
    std::int64_t frame = 0;
    std::uint64_t seq = 0;
  };
  /// A feature removed from the state, with its estimate at removal (after an unconfirmed
  /// cooperative update was taken out).
  struct Deleted {
    FeatureId id = 0;
    Vec3 p_w = Vec3::Zero();
    Mat3 p_w_cov = Mat3::Zero();
  };
  std::vector<Born> born;
  std::vector<Deleted> deleted;
  std::vector<Coop> coop_applied, coop_reverted, coop_confirmed;
  void clear() { born.clear(), deleted.clear(), coop_applied.clear(), coop_reverted.clear(), coop_confirmed.clear(); }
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

  /// Cooperative landmark update (ekf::second_view.hpp): for each match with status
  /// kInitialized, the feature's projection into the second camera of its view,
  /// R = σ²_px I + J_pose Σ_pose J_poseᵀ, χ²-gated iterated EKF. The measurement involves only
  /// the (static) feature, so it is exact whenever it arrives — and it can be removed again:
  /// for the next coop_probation_frames frames in which the feature is searched, an update is
  /// a hypothesis; if the robot's own measurement of the feature disagrees in
  /// coop_probation_misses of them, its information is removed (revert) and the feature goes
  /// on on the robot's evidence alone. A feature on probation takes no second update; one
  /// reverted coop_max_reverts times takes none at all.
  CoopStats apply_cooperative(const LandmarkUpdate& update);

  bool initialized() const { return state_ != nullptr; }
  const State& state() const;  ///< throws std::logic_error before the first frame
  PoseWithCovariance pose() const;
  const geometry::Camera& camera() const { return camera_; }
  const EkfOptions& options() const { return options_; }
  std::int64_t frame_index() const { return frame_; }
  TimestampNs last_stamp() const { return last_stamp_; }
  const SlamCounters& counters() const { return counters_; }
  const std::vector<TrackedFeature>& tracked() const { return tracked_; }
  /// What the last process_frame did (with the cooperative updates applied just before it).
  const SlamEvents& events() const { return events_; }
  /// Cooperative events since the last process_frame (they move into the next frame's events).
  const SlamEvents& pending_events() const { return pending_; }
  /// Has the feature received a cooperative update still in its state (fused, not reverted)?
  bool has_cooperative_information(FeatureId id) const;
  /// Is a cooperative update of the feature on probation?
  bool on_probation(FeatureId id) const { return probation_.count(id) > 0; }

 private:
  struct Track;
  struct Candidate;
  struct Probation {
    ekf::SecondViewMeasurement measurement;
    ekf::SecondViewLinearization linearization;
    /// The feature before the update (its parametrisation then, mean, covariance block): where
    /// a revert that cannot remove the measurement puts it back.
    FeatureParametrization param_before = FeatureParametrization::kInverseDepth;
    Eigen::VectorXd y_before;
    Eigen::MatrixXd P_before;
    int searched = 0;  ///< frames since the update in which the feature was searched
    int misses = 0;    ///< … in which it was not an inlier
    /// The view block (ekf::ViewBlock key) the update was fused through, with R_pixel and
    /// measurement.J_pose; its test and revert are joint on [feature; view]. 0: none (R).
    std::uint64_t view_key = 0;
  };
  /// A second view's pose-error block in the state: the view's nominal pose, the block's
  /// linearisation point (a view sent again with another pose is another view, unless both
  /// carry the owner's report: then the same block, see view_block).
  struct ViewEntry {
    std::uint64_t key = 0;
    geometry::SE3 T_w_c;
    bool reported = false;  ///< the block's prior is the owner's report
  };
  void initialize(const cv::Mat& gray);
  void search(const cv::Mat& gray, std::vector<Candidate>& cands, FrameStats& st);
  void ransac_update(std::vector<Candidate>& cands, FrameStats& st);
  void check_probation(FrameStats& st);
  void manage_map(const cv::Mat& gray, FrameStats& st);
  void remove_feature(int index, FrameStats& st);
  void add_features(const cv::Mat& gray, FrameStats& st);
  bool linearise(int feature, const Vec2& z, ekf::FeatureMeasurement& m, Vec2* h = nullptr) const;
  bool predict_pixel(const Eigen::VectorXd& x, int feature, Vec2& uv) const;
  bool project_current(int feature, Vec2& uv) const;
  bool predicted_patch(const Track& t, int feature, const Vec2& uv_pred, cv::Mat& out) const;
  int add_inverse_depth_feature(const cv::Mat& gray, const Vec2& uv);
  /// `view_key`: the key of the match's view's pose-error block in the state, or 0.
  bool apply_match(const LandmarkMatch& match, const LandmarkUpdate& update, std::uint64_t view_key, CoopStats& cs,
                   const Vec6& view_offset = Vec6::Zero());
  /// Takes a probation's update back (see apply_cooperative); false if neither way works.
  bool revert(int index, const Probation& p);
  /// The key of the view's block in the state, added with prior N(0, Σ_pose) if not there; 0
  /// if the view's covariance is not valid.
  /// The view's block (0: none); `offset` = T_block ⊖ view.pose, the block's linearisation
  /// pose from this update's (non-zero when a reported view's block is reused by a later update).
  std::uint64_t view_block(const SecondView& view, Vec6& offset);
  /// The probation's view block as a nuisance (into `out`), or nullptr if it has none.
  const ekf::StateHelper::Nuisance* probation_view(const Probation& p, ekf::StateHelper::Nuisance& out) const;
  /// Marginalises out the view blocks no probation refers to any more.
  void release_views();

  geometry::Camera camera_;
  EkfOptions options_;
  geometry::SE3 T_w_c0_;
  std::vector<KnownPoint> known_;
  std::unique_ptr<State> state_;
  std::unordered_map<FeatureId, Track> tracks_;
  std::unordered_map<FeatureId, Probation> probation_;
  std::unordered_map<FeatureId, int> reverts_;                  ///< failed probations per feature
  std::unordered_map<FeatureId, int> coop_fused_;               ///< cooperative updates in the state per feature
  std::map<std::pair<AgentId, KeyframeSeq>, ViewEntry> views_;  ///< the view blocks in the state
  std::uint64_t next_view_key_ = 1;
  std::vector<TrackedFeature> tracked_;
  SlamEvents events_, pending_;
  SlamCounters counters_;
  int coop_since_frame_ = 0;
  std::uint64_t coop_event_seq_ = 0;
  std::int64_t frame_ = -1;
  TimestampNs last_stamp_ = 0;
  FeatureId next_id_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace parallax::slam
