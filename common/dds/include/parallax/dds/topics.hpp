#pragma once
/// Parallax topic names, partitions and the QoS of each topic (with the reason).
///
/// | topic              | type              | writer → reader         | QoS (function below)                       |
/// |--------------------|-------------------|-------------------------|--------------------------------------------|
/// | kRobotKeyframeTopic| RobotKeyframe     | robot → initializer     | robot_keyframe_qos(): reliable keep-last 8 +
/// liveliness | | kHumanKeyframeTopic| HumanKeyframe     | human → initializer     | human_keyframe_qos():
/// transient-local keep-last 4 + liveliness | | kLandmarkUpdateTopic| LandmarkUpdate   | initializer → robot k   |
/// landmark_update_qos(): reliable keep-all, bounded; partition robot_partition(k), key robot_id | | kAgentStatusTopic
/// | AgentStatus       | every agent → launcher  | agent_status_qos(): transient-local keep-last 1 + liveliness +
/// deadline |
///
///  * Keyframes and updates are reliable: while both ends live, none is lost (keep-all for
///    updates: the writer blocks rather than overwriting an unread update).
///  * Human keyframes are transient-local: a restarted initializer receives the last few
///    human keyframes at once instead of waiting for the next ones.
///  * Robot keyframes are volatile: a keyframe older than the restart is stale for the EKF.
///  * Liveliness (automatic, lease kAgentLease) on every topic lets the initializer notice an
///    agent that vanished (ReaderStatus::not_alive_writers, instance state kNoWriters) and
///    drop its history. Agents publish AgentStatus at least every kStatusPeriod; its
///    deadline (kStatusDeadline, on writer and reader: the offered deadline must not exceed
///    the requested one) flags an agent that is alive but stuck (deadline_missed).
///    Keyframe topics carry no deadline: a static robot legitimately sends no keyframe.
///  * Each robot subscribes to landmark updates in its own partition only, so it never
///    receives another robot's updates (and the key robot_id lets it check).
#include <string>

#include "parallax/dds/qos.hpp"

namespace parallax::dds {

inline constexpr const char* kRobotKeyframeTopic = "parallax_robot_keyframe";
inline constexpr const char* kHumanKeyframeTopic = "parallax_human_keyframe";
inline constexpr const char* kLandmarkUpdateTopic = "parallax_landmark_update";
inline constexpr const char* kAgentStatusTopic = "parallax_agent_status";

/// Liveliness lease of every agent's writers: a dead agent is noticed within this.
inline constexpr Duration kAgentLease = std::chrono::seconds(2);
/// Agents publish their status at least this often...
inline constexpr Duration kStatusPeriod = std::chrono::milliseconds(500);
/// ...and a reader reports a missed deadline after this long without one.
inline constexpr Duration kStatusDeadline = std::chrono::seconds(2);

/// Partition of the landmark updates addressed to robot `robot_id`.
std::string robot_partition(int robot_id);

Qos robot_keyframe_qos();
Qos human_keyframe_qos();
Qos landmark_update_qos();
Qos agent_status_qos();

}  // namespace parallax::dds
