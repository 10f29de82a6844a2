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
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "parallax/agent/status.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"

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
  NodeOptions options_;
  std::unique_ptr<dataset::FrameSource> source_;
  PoseLookup pose_;
  dds::ShutdownSignal& shutdown_;
  dds::Participant participant_;
  agent::StatusReporter status_;
  dds::Topic<parallax_HumanKeyframe> topic_;
  dds::Writer<parallax_HumanKeyframe> writer_;
};

}  // namespace parallax::human
