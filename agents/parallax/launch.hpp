#pragma once
/// The launcher's plan: which processes `parallax run` starts for a scenario, with which
/// command lines, in which order, and where each writes (docs/run_folder.md).
#include <chrono>
#include <filesystem>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "parallax/config/scenario.hpp"
#include "parallax/dds/entity.hpp"

namespace parallax::cli {

enum class AgentStage { kService, kRobot };  ///< services (initializer, humans) start first

struct PlannedAgent {
  std::string name;  ///< display name, also the folder: robot-1, robot-1-solo, human-2, initializer
  std::string role;  ///< robot, human, initializer
  int id = 0;
  std::string mode;  ///< coop, solo, or "" for services
  std::string dir;
  AgentStage stage = AgentStage::kService;
  std::vector<std::string> argv;
};

struct LaunchSettings {
  std::filesystem::path bin_dir;
  std::filesystem::path run_dir;
  std::filesystem::path scenario_path;
  std::string config_path;
  int domain = 0;
  bool solo = false;
  bool deterministic = false;
  bool realtime = false;
  int max_frames = 0;
  std::string image_encoding = "raw";
  std::string log_level = "info";
};

struct LaunchPlan {
  std::filesystem::path run_dir;
  int domain = 0;
  std::vector<PlannedAgent> agents;
};

/// The plan for a scenario. An initializer is started when the scenario has robots and humans.
LaunchPlan make_plan(const config::ScenarioFile& scenario, const LaunchSettings& settings);

/// Folder of this executable (the agents are built next to it). Throws if it cannot be read.
std::filesystem::path agent_bin_dir();
/// runs/<scenario name>-<UTC yyyymmdd-HHMMSS> under the current directory.
std::filesystem::path default_run_dir(const config::ScenarioFile& scenario);
/// A DDS domain for one run, held by a participant of the launcher for as long as the claim
/// lives, so that another launcher's probe sees it in use even before any agent has started.
struct DomainClaim {
  int domain = -1;
  std::unique_ptr<dds::Participant> holder;
};
/// `requested` ≥ 0: that domain, or ConfigError when other participants are on it (another
/// run, or anything else). `requested` < 0: the first domain in 1..200 on which discovery
/// finds no one within `discovery`, tried in the order domain_candidates(seed) (seed: the
/// process id by default, so that two launchers starting together part ways). ConfigError
/// when all are in use.
DomainClaim claim_domain(int requested, std::chrono::milliseconds discovery = std::chrono::milliseconds(1000),
                         std::uint32_t seed = 0);
/// 1..200 in an order drawn from `seed`.
std::vector<int> domain_candidates(std::uint32_t seed);

/// Evaluates the run folder (report.json, report.html) and returns the per-agent summary rows.
nlohmann::json evaluate_and_summarize(const std::filesystem::path& run_dir);
/// The summary table: one row per robot run (coop and solo side by side) plus bandwidth.
void print_summary(const nlohmann::json& summary, std::ostream& out);

}  // namespace parallax::cli
