#pragma once
/// The launcher's plan: which processes `parallax run` starts for a scenario, with which
/// command lines, in which order, and where each writes (docs/run_folder.md).
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "parallax/config/scenario.hpp"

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
/// A domain id in 1..200 derived from the process id (keeps concurrent runs apart).
int default_domain();

/// Evaluates the run folder (report.json, report.html) and returns the per-agent summary rows.
nlohmann::json evaluate_and_summarize(const std::filesystem::path& run_dir);
/// The summary table: one row per robot run (coop and solo side by side) plus bandwidth.
void print_summary(const nlohmann::json& summary, std::ostream& out);

}  // namespace parallax::cli
