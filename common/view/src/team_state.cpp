#include "parallax/view/team_state.hpp"

#include <cmath>

namespace parallax::view {
namespace {

/// Millimetres are enough for drawing and keep the JSON short.
double mm(double v) {
  return std::round(v * 1000.0) / 1000.0;
}

nlohmann::json point(const Eigen::Vector3f& p) {
  return nlohmann::json::array({mm(p.x()), mm(p.y()), mm(p.z())});
}

nlohmann::json pose(const geometry::SE3& T_w_c) {
  const Vec3 p = T_w_c.translation();
  const Quat& q = T_w_c.quaternion();
  auto r = [](double v) { return std::round(v * 1e6) / 1e6; };
  return {{"p", {mm(p.x()), mm(p.y()), mm(p.z())}}, {"q", {r(q.w()), r(q.x()), r(q.y()), r(q.z())}}};
}

bool live_state(const std::string& state) {
  return state != "finished" && state != "failed";
}

}  // namespace

const char* to_string(RunState s) {
  switch (s) {
    case RunState::kWaiting: return "waiting";
    case RunState::kLive: return "live";
    case RunState::kEnded: return "ended";
  }
  return "unknown";
}

std::string agent_name(AgentRole role, AgentId id) {
  switch (role) {
    case AgentRole::kRobot: return "robot-" + std::to_string(id);
    case AgentRole::kHuman: return "human-" + std::to_string(id);
    case AgentRole::kInitializer: return "initializer-" + std::to_string(id);
  }
  return "agent-" + std::to_string(id);
}

void TeamState::on_status(AgentStatus status) {
  // DDS delivers one writer's samples in order; a restarted agent (same id) starts its seq
  // again, so the latest sample always wins.
  Entry& e = agents_[status.agent_id];
  e.status = std::move(status);
  e.alive = true;
  ++e.samples;
  ++version_;
}

void TeamState::on_gone(AgentId id) {
  const auto it = agents_.find(id);
  if (it == agents_.end() || !it->second.alive) return;
  it->second.alive = false;
  ++version_;
}

void TeamState::on_rejected(const std::string& reason) {
  ++rejected_[reason];
  ++rejected_total_;
  ++version_;
}

RunState TeamState::run_state() const {
  if (agents_.empty()) return RunState::kWaiting;
  for (const auto& [id, e] : agents_)
    if (e.alive && live_state(e.status.state)) return RunState::kLive;
  return RunState::kEnded;
}

nlohmann::json TeamState::snapshot(std::int64_t seq, TimestampNs stamp_ns, int domain) const {
  nlohmann::json j;
  j["type"] = "state";
  j["seq"] = seq;
  j["stamp_ns"] = stamp_ns;
  j["domain"] = domain;
  j["run"] = to_string(run_state());
  j["viewer"] = {{"rejected", rejected_total_}, {"rejected_by_reason", rejected_}};
  nlohmann::json agents = nlohmann::json::array();
  for (const auto& [id, e] : agents_) {
    const AgentStatus& s = e.status;
    nlohmann::json a;
    a["id"] = s.agent_id;
    a["name"] = agent_name(s.role, s.agent_id);
    a["role"] = s.role == AgentRole::kRobot ? "robot" : s.role == AgentRole::kHuman ? "human" : "initializer";
    a["state"] = s.state;
    a["alive"] = e.alive;
    a["frames"] = s.frames;
    a["features"] = s.features;
    a["keyframes"] = s.keyframes_sent;
    a["updates"] = s.updates_applied;
    a["rejected"] = s.messages_rejected;
    a["status_seq"] = s.seq;
    a["pose"] = s.pose ? pose(s.pose->T_w_c) : nlohmann::json(nullptr);
    a["true_pose"] = s.true_pose ? pose(*s.true_pose) : nlohmann::json(nullptr);
    if (s.camera) {
      a["camera"] = {{"width", s.camera->width}, {"height", s.camera->height}, {"fx", s.camera->fx},
                     {"fy", s.camera->fy},       {"cx", s.camera->cx},         {"cy", s.camera->cy}};
    } else {
      a["camera"] = nullptr;
    }
    nlohmann::json path = nlohmann::json::array(), true_path = nlohmann::json::array();
    for (const auto& p : s.path) path.push_back(point(p));
    for (const auto& p : s.true_path) true_path.push_back(point(p));
    a["path"] = std::move(path);
    a["true_path"] = std::move(true_path);
    nlohmann::json landmarks = nlohmann::json::array();
    std::int64_t cooperative = 0;
    for (const auto& l : s.landmarks) {
      landmarks.push_back({mm(l.p_w.x()), mm(l.p_w.y()), mm(l.p_w.z()), l.cooperative ? 1 : 0});
      cooperative += l.cooperative ? 1 : 0;
    }
    a["landmarks"] = std::move(landmarks);
    a["landmarks_cooperative"] = cooperative;
    agents.push_back(std::move(a));
  }
  j["agents"] = std::move(agents);
  return j;
}

}  // namespace parallax::view
