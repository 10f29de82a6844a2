#include "launch.hpp"

#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <numeric>
#include <random>
#include <stdexcept>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::cli {

std::filesystem::path agent_bin_dir() {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot locate the parallax executable: " + ec.message());
  return self.parent_path();
}

std::filesystem::path default_run_dir(const config::ScenarioFile& scenario) {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::gmtime(&t));
  const std::string name = scenario.scenario.name.empty() ? scenario.path.stem().string() : scenario.scenario.name;
  return std::filesystem::path("runs") / (name + "-" + buf);
}

std::vector<int> domain_candidates(std::uint32_t seed) {
  std::vector<int> order(200);
  std::iota(order.begin(), order.end(), 1);
  std::shuffle(order.begin(), order.end(), std::mt19937(seed));
  return order;
}

DomainClaim claim_domain(int requested, std::chrono::milliseconds discovery, std::uint32_t seed) {
  auto try_domain = [&](int d, std::size_t* others) {
    DomainClaim c{d, std::make_unique<dds::Participant>(d)};
    *others = c.holder->count_other_participants(discovery);
    return c;
  };
  std::size_t others = 0;
  if (requested >= 0) {
    DomainClaim c = try_domain(requested, &others);
    if (others > 0)
      throw ConfigError("DDS domain " + std::to_string(requested) + " is in use: " + std::to_string(others) +
                        " other participant(s) on it (another run?); give another --domain, or none to get a free one");
    return c;
  }
  for (const int d : domain_candidates(seed != 0 ? seed : static_cast<std::uint32_t>(getpid()))) {
    DomainClaim c = try_domain(d, &others);
    if (others == 0) return c;
    log().info("DDS domain {} is in use ({} participants): trying another", d, others);
  }
  throw ConfigError("every DDS domain in 1..200 is in use; give one with --domain");
}

LaunchPlan make_plan(const config::ScenarioFile& scenario, const LaunchSettings& s) {
  LaunchPlan plan;
  plan.run_dir = std::filesystem::absolute(s.run_dir);
  plan.domain = s.domain;
  const auto& agents = scenario.scenario.agents;
  bool has_robot = false, has_human = false;
  int max_id = 0;
  for (const auto& a : agents) {
    has_robot = has_robot || a.role == AgentRole::kRobot;
    has_human = has_human || a.role == AgentRole::kHuman;
    max_id = std::max(max_id, static_cast<int>(a.id));
  }
  auto common = [&](const std::string& exe, const std::string& dir) {
    std::vector<std::string> argv{(s.bin_dir / exe).string(),
                                  "--scenario",
                                  s.scenario_path.string(),
                                  "--domain",
                                  std::to_string(s.domain),
                                  "--out",
                                  (plan.run_dir / dir).string(),
                                  "--status-stdout",
                                  "--log-level",
                                  s.log_level};
    if (!s.config_path.empty()) {
      argv.push_back("--config");
      argv.push_back(std::filesystem::absolute(s.config_path).string());
    }
    if (s.deterministic) argv.push_back("--deterministic");
    if (s.realtime) argv.push_back("--realtime");
    return argv;
  };
  if (has_robot && has_human) {
    PlannedAgent init{"initializer", "initializer", max_id + 1, "", "initializer", AgentStage::kService, {}};
    init.argv = common("parallax-initializer", init.dir);
    init.argv.insert(init.argv.begin() + 1, {"--id", std::to_string(init.id)});
    plan.agents.push_back(std::move(init));
  }
  for (const auto& a : agents) {
    if (a.role != AgentRole::kHuman) continue;
    // Folders are named <role>-<id> (docs/run_folder.md), whatever the scenario calls the agent.
    const std::string dir = "human-" + std::to_string(a.id);
    PlannedAgent h{dir, "human", a.id, "", dir, AgentStage::kService, {}};
    h.argv = common("parallax-human", h.dir);
    h.argv.insert(h.argv.begin() + 1, {"--id", std::to_string(a.id), "--image-encoding", s.image_encoding});
    if (s.max_frames > 0) h.argv.insert(h.argv.end(), {"--frames", std::to_string(s.max_frames)});
    plan.agents.push_back(std::move(h));
  }
  for (const auto& a : agents) {
    if (a.role != AgentRole::kRobot) continue;
    for (int solo = 0; solo <= (s.solo ? 1 : 0); ++solo) {
      const bool cooperative = solo == 0 && has_human;
      const std::string dir = "robot-" + std::to_string(a.id) + (solo ? "-solo" : "");
      PlannedAgent r{dir, "robot", a.id, cooperative ? "coop" : "solo", dir, AgentStage::kRobot, {}};
      r.argv = common("parallax-robot", r.dir);
      r.argv.insert(r.argv.begin() + 1, {"--id", std::to_string(a.id)});
      if (!cooperative) r.argv.push_back("--solo");
      if (s.max_frames > 0) r.argv.insert(r.argv.end(), {"--frames", std::to_string(s.max_frames)});
      plan.agents.push_back(std::move(r));
    }
  }
  return plan;
}

}  // namespace parallax::cli
