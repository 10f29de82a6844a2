#pragma once
/// The agent configuration file (`--config FILE`, protobuf text, schema idl/agent.proto):
/// one file for every agent process of a run, each reading its own section. Unset fields
/// keep the defaults of the option structs; unknown fields are errors (file:line:col).
#include <string>

#include "parallax/dds/convert.hpp"
#include "parallax/ekf/options.hpp"
#include "parallax/agent/initializer_service.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::agent {

struct RobotConfig {
  int keyframe_every_frames = 10;
  int min_keyframe_features = 3;
  int keyframe_image_every = 10;  ///< attach the image to every N-th keyframe; 0: never
  int keyframe_anchors = 20;      ///< converged features added for the view alignment; 0: none
  int deterministic_lag_frames = 5;
  double update_wait_s = 3.0;
  double initializer_wait_s = 10.0;
  ekf::EkfOptions ekf;
  std::string ekf_config;  ///< resolved path, empty: defaults
};

struct HumanConfig {
  double keyframe_period_s = 0.5;  ///< overridden by the scenario's keyframe_rate_hz when not set here
  bool keyframe_period_set = false;
  dds::ImageOptions image;
};

struct AgentConfig {
  RobotConfig robot;
  HumanConfig human;
  initializer::ServiceOptions initializer;
  double initializer_deterministic_wait_s = 5.0;
  std::string coop_config;  ///< resolved path, empty: defaults
  /// BRIEF used by robots (describe) and the initializer (match): one setting for both.
  vision::BriefOptions brief() const { return initializer.coop.brief; }
};

/// Defaults when `path` is empty. Throws ConfigError (file:line:col, or the field name).
AgentConfig load_agent_config(const std::string& path);

}  // namespace parallax::agent
