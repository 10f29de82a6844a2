#include "parallax/dds/topics.hpp"

namespace parallax::dds {

std::string robot_partition(int robot_id) {
  return "parallax.robot." + std::to_string(robot_id);
}

Qos robot_keyframe_qos() {
  return Qos::reliable_keep_last(8).liveliness_automatic(kAgentLease);
}

Qos human_keyframe_qos() {
  return Qos::transient_local(4).liveliness_automatic(kAgentLease);
}

Qos landmark_update_qos() {
  // Bounded keep-all: up to 64 unread updates per robot, 64 robots.
  return Qos::reliable_keep_all(64 * 64, 64, 64).liveliness_automatic(kAgentLease);
}

Qos agent_status_qos() {
  return Qos::transient_local(1).liveliness_automatic(kAgentLease).deadline(kStatusDeadline);
}

}  // namespace parallax::dds
