#pragma once
/// AgentConfig (idl/agent.proto) ↔ parallax::agent::AgentConfig: the one converter each way
/// (load_agent_config() reads a file through the first).
#include <string>

#include "parallax/agent/agent_config.hpp"
#include "parallax/proto/agent.pb.h"

namespace parallax::agent {

/// Checks every field (ConfigError "<file>: <section>.<field>: ..."); ekf_config and
/// coop_config are resolved against the folder of `file` and loaded.
AgentConfig agent_config_from_proto(const proto::AgentConfig& p, const std::string& file);
/// Every field of the robot, human and initializer sections written, defaults included; the
/// paths (and human.keyframe_period_s) only when set.
proto::AgentConfig to_proto(const AgentConfig& cfg);

}  // namespace parallax::agent
