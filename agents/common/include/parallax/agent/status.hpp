#pragma once
/// Agent status: the counters every agent process reports, twice —
///  * on DDS (AgentStatus topic, transient-local + liveliness + deadline, see dds/topics.hpp),
///    so any participant (initializer, tools) sees which agents are alive;
///  * as one JSON object per line on stdout when --status-stdout is given: the launcher
///    (`parallax run`) reads these to draw its live progress display.
/// Also enforces that an agent id is used once per domain (claim_id()).
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"
#include "parallax/dds/wire.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::agent {

const char* to_string(AgentRole role);

class StatusReporter {
 public:
  /// `participant` may be null (solo robot: no DDS at all; stdout only).
  StatusReporter(dds::Participant* participant, AgentRole role, AgentId id, std::string name, bool to_stdout);

  /// Refuses (throws ConfigError) if another live process already reports this agent id on
  /// the domain. Waits up to `discovery` for transient-local status samples to arrive.
  void claim_id(std::chrono::milliseconds discovery = std::chrono::milliseconds(1500));

  AgentStatus& status() { return status_; }
  /// Extra fields for the JSON line only (e.g. total_frames, fps).
  nlohmann::json& extra() { return extra_; }

  /// Will the next publish() send (kStatusPeriod passed since the last one)? Lets an agent
  /// fill the costly members (the viewer's path and landmarks) only for the samples sent.
  bool due() const { return std::chrono::steady_clock::now() - last_ >= dds::kStatusPeriod; }
  /// Publishes if at least `period` passed since the last publish (or `force`).
  void publish(bool force = false);

 private:
  dds::Participant* participant_;
  std::unique_ptr<dds::Topic<parallax_AgentStatus>> topic_;
  std::unique_ptr<dds::Writer<parallax_AgentStatus>> writer_;
  std::unique_ptr<dds::Reader<parallax_AgentStatus>> reader_;
  AgentStatus status_;
  std::string name_;
  bool to_stdout_;
  nlohmann::json extra_ = nlohmann::json::object();
  std::chrono::steady_clock::time_point last_{};
};

/// Wall-clock now as TimestampNs (CLOCK_REALTIME: comparable across processes and machines).
TimestampNs wall_now_ns();

}  // namespace parallax::agent
