#pragma once
/// parallax-robot's node: runs the inverse-depth EKF on its frames, publishes a keyframe
/// when it holds features whose depth is still uncertain (rays, inverse-depth state and
/// covariance, BRIEF descriptors; no image unless asked), applies the landmark updates
/// addressed to it (its own partition; updates for another robot are rejected and counted,
/// duplicates ignored), and writes trajectory, map and metrics (docs/run_folder.md).
///
/// Solo mode: no DDS at all (the same EKF on the same frames, for comparison).
/// Deterministic mode: before frame k + lag the robot waits (bounded) for the update of the
/// keyframe it sent at frame k — unless no initializer is matched (then it goes on solo
/// and resumes cooperating when one appears). Real-time mode paces frames at the frame rate.
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/metrics.hpp"
#include "parallax/agent/status.hpp"
#include "parallax/coop/initializer.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/slam/mono_slam.hpp"
#include "parallax/slam/recorder.hpp"
#include "parallax/types/decimated_path.hpp"

namespace parallax::robot {

struct NodeOptions {
  AgentId id = 0;
  std::string name;
  int domain = 0;
  bool solo = false;
  bool deterministic = false;
  bool realtime = false;
  agent::RobotConfig config;  ///< the agent config's `robot` section; config.ekf: the EKF options used
  /// What the keyframes' features carry (BRIEF, patches, SIFT), from the initializer's options
  /// (coop::describe_options); with_robot_image: every keyframe carries the image.
  coop::DescribeOptions describe;
  bool every_keyframe_image = false;
  std::filesystem::path out_dir;
  bool status_stdout = false;
};

class RobotNode {
 public:
  RobotNode(NodeOptions options, std::unique_ptr<dataset::FrameSource> source, geometry::SE3 T_w_c0,
            std::vector<slam::KnownPoint> known_points, dds::ShutdownSignal& shutdown);
  ~RobotNode();
  int run();

 private:
  struct Transport;  ///< the DDS entities
  void poll_updates(bool block, std::chrono::milliseconds timeout);
  void maybe_publish_keyframe(std::int64_t frame_index, const dataset::Frame& frame);
  /// The keyframe of the last frame: selected from the filter, described from its image.
  RobotKeyframe build_keyframe(const cv::Mat& gray, bool with_image);
  bool initializer_matched() const;
  /// metrics.json's content so far (the recorder's counters and the node's).
  slam::RunSummary run_summary() const;
  nlohmann::json node_metrics() const;
  /// Rewrites metrics.json (atomically) every agent::kMetricsPeriod: a kill leaves the last one.
  void maybe_write_metrics();
  /// The live viewer's members of the status (pose, paths, landmarks), from the filter now.
  void fill_view_status();

  NodeOptions options_;
  std::unique_ptr<dataset::FrameSource> source_;
  dds::ShutdownSignal& shutdown_;
  slam::MonoSlam slam_;
  std::optional<slam::SlamRecorder> recorder_;
  std::unique_ptr<Transport> transport_;  ///< null in solo mode
  std::unique_ptr<agent::StatusReporter> status_;

  KeyframeSeq next_seq_ = 0;
  std::int64_t last_keyframe_frame_ = -1000000;
  struct Sent {
    std::int64_t frame;
    std::chrono::steady_clock::time_point at;
  };
  std::map<KeyframeSeq, Sent> awaiting_;  ///< keyframes sent, update not yet received
  /// Deterministic mode: updates received but not yet applied, with their keyframe's frame.
  /// Each is applied just before frame (keyframe's frame + lag) — the same frame in every run —
  /// or, if it arrived later than that (the bounded wait timed out), before the next frame.
  struct Parked {
    std::int64_t keyframe_frame;
    LandmarkUpdate update;
  };
  std::map<KeyframeSeq, Parked> parked_;
  std::set<KeyframeSeq> answered_;                                 ///< updates applied (duplicates ignored)
  std::vector<double> latency_ms_;                                 ///< keyframe publish → update receipt
  std::vector<std::pair<KeyframeSeq, std::int64_t>> applied_log_;  ///< (keyframe seq, frames processed at receipt)
  std::int64_t frames_processed_ = 0, frames_rejected_ = 0, frames_skipped_ = 0;
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
  std::optional<TimestampNs> stamp0_;  ///< the first frame's stamp
  agent::PeriodicWriter metrics_timer_;
  void apply_update(const LandmarkUpdate& update);
  void apply_parked(std::int64_t frames, bool all);
  long long updates_applied_ = 0, updates_duplicate_ = 0, updates_rejected_ = 0, updates_foreign_ = 0;
  long long features_initialized_ = 0, coop_features_applied_ = 0;
  long long keyframes_sent_ = 0, waits_timed_out_ = 0;
  std::map<std::string, long long> rejected_;
  /// Camera centres of the accepted frames (estimated; true while every frame had truth),
  /// decimated to kViewPathPoints for the status (the live viewer).
  static constexpr std::size_t kViewPathPoints = 512;
  DecimatedPath<Eigen::Vector3f> path_{kViewPathPoints}, true_path_{kViewPathPoints};
  bool truth_complete_ = true;
  std::optional<geometry::SE3> last_true_pose_;
};

}  // namespace parallax::robot
