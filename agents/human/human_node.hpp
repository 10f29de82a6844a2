#pragma once
/// parallax-human's node: a camera with a known pose (worn by a person) that publishes
/// human keyframes — image, pose as its sensors report it, and that pose's covariance — at a
/// configurable rate, not every frame (docs/method.md, "Keyframes: what a robot sends").
///
/// Pacing: real time (frame i no earlier than start + t_i) for the demo, or as fast as the
/// initializer acknowledges (deterministic mode: every keyframe is written and acknowledged
/// by the matched readers before the next, so none is overwritten in a history).
/// After the sequence the node stays alive (its transient-local keyframes remain available
/// to a restarted initializer) until SIGTERM, unless exit_at_end is set.
///
/// Output folder: groundtruth.txt, trajectory.txt and keyframes.csv are streamed (a row per
/// frame or keyframe as it happens), metrics.json is rewritten every 2 s and camera.pbtxt at
/// the first pose and at the end (both atomically): a killed human leaves all of them.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "parallax/agent/metrics.hpp"
#include "parallax/agent/status.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/types/decimated_path.hpp"

namespace parallax::human {

struct NodeOptions {
  AgentId id = 0;
  std::string name;
  int domain = 0;
  double keyframe_period_s = 0;  ///< > 0: resolved by the caller (CLI, agent config, scenario)
  dds::ImageOptions image;       ///< raw / PNG / JPEG
  bool realtime = true;
  bool wait_for_acks = false;           ///< deterministic mode
  double wait_for_initializer_s = 0.0;  ///< > 0: wait (bounded) for a matched reader before the first keyframe
  bool exit_at_end = false;
  std::filesystem::path out_dir;
  bool status_stdout = false;
};

/// The pose a human's sensors report for a frame, with covariance; nullopt if unknown.
using PoseLookup = std::function<std::optional<PoseWithCovariance>(const dataset::Frame&)>;

class HumanNode {
 public:
  HumanNode(NodeOptions options, std::unique_ptr<dataset::FrameSource> source, PoseLookup pose,
            dds::ShutdownSignal& shutdown);
  int run();

 private:
  /// The output folder's files (nothing without options_.out_dir).
  void open_outputs();
  void log_pose(OutFile& f, TimestampNs stamp, const geometry::SE3& T_w_c);
  void write_camera_file(const Mat6& cov) const;
  void write_metrics() const;

  NodeOptions options_;
  std::unique_ptr<dataset::FrameSource> source_;
  PoseLookup pose_;
  dds::ShutdownSignal& shutdown_;
  dds::Participant participant_;
  agent::StatusReporter status_;
  dds::Topic<parallax_HumanKeyframe> topic_;
  dds::Writer<parallax_HumanKeyframe> writer_;
  OutFile truth_, reported_, keyframes_csv_;
  agent::PeriodicWriter metrics_timer_;
  // Counters for metrics.json.
  long long frames_ = 0, no_pose_ = 0, keyframes_sent_ = 0;
  std::int64_t skipped_ = 0;  ///< unreadable frames (dataset::next_readable)
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
  std::optional<TimestampNs> stamp0_, last_reported_;
  /// Camera centres of the keyframes (as reported; true while every keyframe had truth),
  /// for the status (the live viewer).
  DecimatedPath<Eigen::Vector3f> path_{512}, true_path_{512};
  bool truth_complete_ = true;
};

}  // namespace parallax::human
