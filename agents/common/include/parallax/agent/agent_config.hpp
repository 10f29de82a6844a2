#pragma once
/// The agent configuration file (`--config FILE`, protobuf text, schema idl/agent.proto):
/// one file for every agent process of a run, each reading its own section. Unset fields
/// keep the defaults of the structs below, which are the defaults: the schema's
/// [default = ...] mirror them for the reader of the .proto, and tests/launcher checks every
/// one against them. The nodes hold these structs (robot::NodeOptions::config, ...), so a
/// default is written here only. Unknown fields are errors (file:line:col).
#include <optional>
#include <string>

#include "parallax/agent/initializer_service.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/ekf/options.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::agent {

/// Section `robot` (RobotAgentConfig).
struct RobotConfig {
  int keyframe_every_frames = 10;  ///< at most one keyframe per this many frames
  int min_keyframe_features = 3;   ///< uncertain features needed to publish a keyframe
  int keyframe_image_every = 10;   ///< attach the image to every N-th keyframe (display only); 0: never
  int keyframe_anchors = 20;       ///< converged features added for the view alignment; 0: none
  int deterministic_lag_frames = 5;
  double update_wait_s = 3.0;        ///< bound of the deterministic wait for one update
  double initializer_wait_s = 10.0;  ///< deterministic: wait this long for an initializer at start
  ekf::EkfOptions ekf;               ///< from ekf_config (a scenario's per-robot file overrides it)
  std::string ekf_config;            ///< resolved path, empty: defaults
};

/// Section `human` (HumanAgentConfig).
struct HumanConfig {
  std::optional<double> keyframe_period_s;  ///< unset: 1 / the scenario's keyframe_rate_hz
  dds::ImageOptions image;
  enum class PoseSource { kReported, kMarkers };
  PoseSource pose_source = PoseSource::kReported;
  std::string marker_map;               ///< resolved path; empty: the scenario world's markers
  double marker_corner_sigma_px = 0.5;  ///< σ of one detected corner coordinate
};

/// Section `initializer` (InitializerAgentConfig); service.coop comes from coop_config.
struct InitializerConfig {
  initializer::ServiceOptions service;
  double deterministic_wait_s = 5.0;  ///< bound of the wait for human coverage
  /// A human whose liveliness is lost keeps its history this long before it is dropped; heard
  /// from again meanwhile (a paused process), it is welcomed back.
  double human_grace_s = 30.0;
};

struct AgentConfig {
  RobotConfig robot;
  HumanConfig human;
  InitializerConfig initializer;
  std::string coop_config;  ///< resolved path, empty: defaults
  /// BRIEF used by robots (describe) and the initializer (match): one setting for both.
  vision::BriefOptions brief() const { return initializer.service.coop.brief; }
};

/// Defaults when `path` is empty. Throws ConfigError (file:line:col, or the field name).
AgentConfig load_agent_config(const std::string& path);

}  // namespace parallax::agent
