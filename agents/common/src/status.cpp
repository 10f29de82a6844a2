#include "parallax/agent/status.hpp"

#include <unistd.h>

#include <thread>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::agent {

const char* to_string(AgentRole role) {
  switch (role) {
    case AgentRole::kRobot: return "robot";
    case AgentRole::kHuman: return "human";
    case AgentRole::kInitializer: return "initializer";
  }
  return "unknown";
}

TimestampNs wall_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

StatusReporter::StatusReporter(dds::Participant* participant, AgentRole role, AgentId id, std::string name,
                               bool to_stdout)
    : participant_(participant), name_(std::move(name)), to_stdout_(to_stdout) {
  status_.agent_id = id;
  status_.role = role;
  status_.state = "starting";
  if (participant_) {
    topic_ = std::make_unique<dds::Topic<parallax_AgentStatus>>(*participant_, dds::kAgentStatusTopic);
    writer_ = std::make_unique<dds::Writer<parallax_AgentStatus>>(*participant_, *topic_, dds::agent_status_qos());
    reader_ = std::make_unique<dds::Reader<parallax_AgentStatus>>(*participant_, *topic_, dds::agent_status_qos());
  }
}

void StatusReporter::claim_id(std::chrono::milliseconds discovery) {
  if (!participant_) return;
  // Transient-local status samples of agents already running reach us after discovery.
  const auto deadline = std::chrono::steady_clock::now() + discovery;
  const dds::InstanceHandle own = writer_->publication_handle();
  while (std::chrono::steady_clock::now() < deadline) {
    for (auto& s : reader_->read(256)) {
      if (!s.info.valid_data || !s.rejected.empty() || s.info.publication_handle == own) continue;
      if (s.info.instance_state != dds::InstanceState::kAlive) continue;
      auto decoded = dds::from_msg(*s.data);
      if (!decoded.ok() || decoded.value().agent_id != status_.agent_id) continue;
      if (decoded.value().state == "finished" || decoded.value().state == "failed") continue;
      throw ConfigError("agent id " + std::to_string(status_.agent_id) + " is already used on DDS domain " +
                        std::to_string(participant_->domain_id()) + " by a live " + to_string(decoded.value().role) +
                        " (state '" + decoded.value().state + "'); agent ids must be unique per domain");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

void StatusReporter::publish(bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_ < dds::kStatusPeriod) return;
  last_ = now;
  status_.stamp = wall_now_ns();
  ++status_.seq;
  if (writer_) {
    try {
      writer_->write(*dds::to_msg(status_));
    } catch (const std::exception& e) {
      log().warn("status publish failed: {}", e.what());
    }
  }
  if (to_stdout_) {
    nlohmann::json j = extra_;
    j["agent"] = name_;
    j["role"] = to_string(status_.role);
    j["id"] = status_.agent_id;
    j["state"] = status_.state;
    j["frames"] = status_.frames;
    j["features"] = status_.features;
    j["keyframes_sent"] = status_.keyframes_sent;
    j["updates_applied"] = status_.updates_applied;
    j["messages_rejected"] = status_.messages_rejected;
    j["bytes_sent"] = status_.bytes_sent;
    std::fprintf(stdout, "%s\n", j.dump().c_str());
    std::fflush(stdout);
  }
}

}  // namespace parallax::agent
