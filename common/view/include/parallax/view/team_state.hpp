#pragma once
/// The team as the live viewer sees it: the latest status of every agent that published one
/// on the domain, whether its writer is still alive, and what the viewer itself rejected.
/// snapshot() is the JSON message the page receives (schema: docs/viewer.md).
///
/// The run's state for the page:
///  * "waiting": no agent seen yet;
///  * "live": some agent is alive and neither finished nor failed;
///  * "ended": agents were seen and none is live any more (each finished, failed or gone).
#include <cstdint>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "parallax/geometry/types.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::view {

enum class RunState { kWaiting, kLive, kEnded };
const char* to_string(RunState s);

/// "robot-1", "human-101", "initializer-900".
std::string agent_name(AgentRole role, AgentId id);

class TeamState {
 public:
  /// A valid status sample of `status.agent_id` (its writer is alive).
  void on_status(AgentStatus status);
  /// The agent's writer is gone: it exited, or its liveliness lease expired. Ignored for an
  /// agent never seen.
  void on_gone(AgentId id);
  /// A sample the viewer rejected (malformed on the wire), by reason.
  void on_rejected(const std::string& reason);

  RunState run_state() const;
  /// Increases on every change that alters snapshot() (except its seq and stamp).
  std::uint64_t version() const { return version_; }
  std::size_t agent_count() const { return agents_.size(); }
  /// The message for the page: {"type":"state", "seq", "stamp_ns", "domain", "run", "viewer", "agents": [...]}.
  nlohmann::json snapshot(std::int64_t seq, TimestampNs stamp_ns, int domain) const;

 private:
  struct Entry {
    AgentStatus status;
    bool alive = true;
    std::int64_t samples = 0;
  };
  std::map<AgentId, Entry> agents_;
  std::map<std::string, std::int64_t> rejected_;
  std::int64_t rejected_total_ = 0;
  std::uint64_t version_ = 0;
};

}  // namespace parallax::view
