// `parallax run SCENARIO`: the launcher. Starts every agent of a scenario as its own OS
// process (initializer, humans, robots; with --solo also each robot without cooperation on
// the same frames), draws a live progress display, stops them cleanly at the end or on
// Ctrl-C (no orphans: see process_group.hpp), writes the run folder (docs/run_folder.md),
// evaluates it (report.json, report.html) and prints the summary table.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "launch.hpp"
#include "process_group.hpp"
#include "progress.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/config/scenario.hpp"

namespace parallax::cli {
namespace {

std::atomic<int> g_stop_signal{0};
extern "C" void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

/// The last non-empty line of an agent's log (its error message when it failed at start).
std::string last_log_line(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last.empty() ? "(no log: " + path.string() + ")" : last;
}

struct RunArgs {
  std::string scenario;
  std::string out;
  std::string config;
  bool solo = false;
  bool deterministic = false;
  bool realtime = false;
  bool no_eval = false;
  int domain = -1;
  int frames = 0;
  std::string image_encoding = "raw";
  std::string log_level = "info";
  std::string record;  ///< recording file (parallax record), empty: none
  bool view = false;   ///< start the live viewer (parallax-view) with the run
  int view_port = 8090;
};

/// parallax-view on the run's domain (127.0.0.1:view_port), started before any agent;
/// returns its URL once it listens. ConfigError (its own message: a port in use) when it
/// exits at start.
std::string start_viewer(ProcessGroup& group, const RunArgs& args, const LaunchPlan& plan, std::size_t& index) {
  const auto log_path = plan.run_dir / "viewer.log";
  index = group.spawn(ChildSpec{
      "viewer",
      {(agent_bin_dir() / "parallax-view").string(), "--domain", std::to_string(plan.domain), "--port",
       std::to_string(args.view_port), "--address", "127.0.0.1", "--status-stdout", "--log-level", args.log_level},
      log_path.string()});
  std::string url;
  bool exited = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (url.empty() && !exited && std::chrono::steady_clock::now() < end) {
    group.poll(
        std::chrono::milliseconds(100),
        [&](std::size_t gi, const std::string& line) {
          if (gi != index) return;
          const auto j = nlohmann::json::parse(line, nullptr, false);
          if (j.is_object() && j.contains("url") && j["url"].is_string()) url = j["url"].get<std::string>();
        },
        [&](std::size_t gi, int) {
          if (gi == index) exited = true;
        });
  }
  if (url.empty()) {
    group.terminate_all();
    std::string why = last_log_line(log_path);
    if (why.rfind("error: ", 0) == 0) why = why.substr(7);
    throw ConfigError("--view", "the viewer did not start: " + why);
  }
  return url;
}

/// `parallax record` on the run's domain, started before any agent; true once it records.
bool start_recorder(ProcessGroup& group, const RunArgs& args, const LaunchPlan& plan, std::size_t& index) {
  const auto file = std::filesystem::absolute(args.record);
  index = group.spawn(ChildSpec{"recorder",
                                {(agent_bin_dir() / "parallax").string(), "record", "--domain",
                                 std::to_string(plan.domain), "--out", file.string(), "--status-stdout"},
                                (plan.run_dir / "recorder.log").string()});
  bool ready = false, exited = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!ready && !exited && std::chrono::steady_clock::now() < end) {
    group.poll(
        std::chrono::milliseconds(100),
        [&](std::size_t gi, const std::string& line) {
          if (gi == index && line.find("\"running\"") != std::string::npos) ready = true;
        },
        [&](std::size_t gi, int) {
          if (gi == index) exited = true;
        });
  }
  if (!ready)
    log().error("the recorder did not start (log: {}): {}", (plan.run_dir / "recorder.log").string(),
                last_log_line(plan.run_dir / "recorder.log"));
  return ready;
}

int run_launcher(const RunArgs& args) {
  const auto scenario = config::load_scenario(args.scenario);
  // Held until the run ends: a second launcher's probe then sees this domain in use.
  const DomainClaim claim = claim_domain(args.domain);
  LaunchPlan plan =
      make_plan(scenario, LaunchSettings{
                              .bin_dir = agent_bin_dir(),
                              .run_dir = args.out.empty() ? default_run_dir(scenario) : std::filesystem::path(args.out),
                              .scenario_path = std::filesystem::absolute(args.scenario),
                              .config_path = args.config,
                              .domain = claim.domain,
                              .solo = args.solo,
                              .deterministic = args.deterministic,
                              .realtime = args.realtime,
                              .max_frames = args.frames,
                              .image_encoding = args.image_encoding,
                              .log_level = args.log_level,
                          });
  std::filesystem::create_directories(plan.run_dir);
  std::cerr << "parallax run: " << scenario.scenario.name << " — " << plan.agents.size() << " processes, DDS domain "
            << plan.domain << ", run folder " << plan.run_dir.string() << "\n";

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);

  nlohmann::json manifest;
  manifest["scenario"] = std::filesystem::absolute(args.scenario).string();
  manifest["scenario_name"] = scenario.scenario.name;
  manifest["started"] = iso_now();
  manifest["solo"] = args.solo;
  manifest["deterministic"] = args.deterministic;
  manifest["realtime"] = args.realtime;
  manifest["domain"] = plan.domain;

  ProgressDisplay display;
  ProcessGroup group;
  std::vector<int> exit_codes(plan.agents.size(), -1);
  std::vector<bool> started(plan.agents.size(), false);
  std::vector<nlohmann::json> last_status(plan.agents.size());
  for (const auto& a : plan.agents) display.add_agent(a.name);

  auto start = [&](std::size_t i) {
    const auto& a = plan.agents[i];
    std::filesystem::create_directories(plan.run_dir / a.dir);
    const std::size_t idx = group.spawn(ChildSpec{a.name, a.argv, (plan.run_dir / a.dir / "log.txt").string()});
    (void)idx;
    started[i] = true;
  };
  // Start order: services first (initializer, then humans), robots when the services are up.
  std::vector<std::size_t> spawn_index(plan.agents.size(), SIZE_MAX);
  std::size_t next_spawn = 0;
  // The recorder first (group index 0), so that it holds every sample of the run.
  std::size_t recorder = SIZE_MAX;
  bool recorder_stopping = false;
  if (!args.record.empty()) {
    manifest["recording"] = std::filesystem::absolute(args.record).string();
    if (!start_recorder(group, args, plan, recorder)) {
      group.terminate_all();
      write_file_atomic(plan.run_dir / "run.json", manifest.dump(2) + "\n");
      throw ConfigError("--record", "the recorder did not start: " + last_log_line(plan.run_dir / "recorder.log"));
    }
    next_spawn = recorder + 1;
  }
  // The viewer next: it follows the run from its first status sample.
  std::size_t viewer = SIZE_MAX;
  bool viewer_stopping = false;
  std::string viewer_run;  // the run's state as the viewer last reported it
  std::optional<std::chrono::steady_clock::time_point> agents_gone_at, viewer_ended_at;
  if (args.view) {
    const std::string url = start_viewer(group, args, plan, viewer);
    manifest["viewer_url"] = url;
    std::cerr << "parallax run: live view at " << url << "\n";
    next_spawn = viewer + 1;
  }
  auto spawn_next_stage = [&](AgentStage stage) {
    for (std::size_t i = 0; i < plan.agents.size(); ++i) {
      if (plan.agents[i].stage == stage && !started[i]) {
        spawn_index[i] = next_spawn++;
        start(i);
      }
    }
  };
  auto plan_index_of = [&](std::size_t group_index) {
    for (std::size_t i = 0; i < spawn_index.size(); ++i)
      if (spawn_index[i] == group_index) return i;
    return SIZE_MAX;
  };

  spawn_next_stage(AgentStage::kService);
  auto stage_ready = [&](AgentStage stage) {
    // Humans are ready once they published a first keyframe; the initializer once running.
    for (std::size_t i = 0; i < plan.agents.size(); ++i) {
      if (plan.agents[i].stage != stage || exit_codes[i] >= 0) continue;
      const auto& s = last_status[i];
      const std::string state = s.contains("state") ? s["state"].get<std::string>() : "";
      if (plan.agents[i].role == "human") {
        if (!(s.contains("keyframes_sent") && s["keyframes_sent"].get<long long>() > 0) && state != "finished")
          return false;
      } else if (state != "running" && state != "finished") {
        return false;
      }
    }
    return true;
  };
  const auto t_services = std::chrono::steady_clock::now();
  bool robots_started = false;
  bool services_stopping = false;
  bool interrupted = false;
  int failures = 0;
  std::string abort_reason;  // set once: the run is being stopped because of it
  bool aborting = false;

  auto on_line = [&](std::size_t gi, const std::string& line) {
    if (gi == viewer && viewer != SIZE_MAX) {
      const auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_object() && j.contains("run") && j["run"].is_string()) viewer_run = j["run"].get<std::string>();
      return;
    }
    const std::size_t i = plan_index_of(gi);
    if (i == SIZE_MAX) return;
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return;  // not a status line
    last_status[i] = j;
    display.update(plan.agents[i].name, j);
  };
  auto on_exit = [&](std::size_t gi, int code) {
    if (gi == recorder && recorder != SIZE_MAX) {
      if (!recorder_stopping || (code != 0 && code != 128 + SIGTERM)) {
        ++failures;
        log().error("the recorder exited with code {} (log: {})", code, (plan.run_dir / "recorder.log").string());
      }
      return;
    }
    if (gi == viewer && viewer != SIZE_MAX) {
      if (!viewer_stopping && !interrupted && !aborting) {
        ++failures;
        log().error("the viewer exited with code {} (log: {})", code, (plan.run_dir / "viewer.log").string());
      }
      return;
    }
    const std::size_t i = plan_index_of(gi);
    if (i == SIZE_MAX) return;
    exit_codes[i] = code;
    display.finished(plan.agents[i].name, code);
    const bool expected_stop =
        services_stopping && plan.agents[i].stage == AgentStage::kService && (code == 0 || code == 128 + SIGTERM);
    if (code != 0 && !expected_stop && !interrupted) {
      ++failures;
      const auto log_path = plan.run_dir / plan.agents[i].dir / "log.txt";
      log().error("{} exited with code {} (log: {})", plan.agents[i].name, code, log_path.string());
      // An agent refused at start (its id taken on the domain, a bad configuration: exit 2), or
      // any service failing before the robots start, ends the whole run: robots must not run
      // against someone else's services or none.
      if (abort_reason.empty() && (!robots_started || code == kExitUsage)) {
        abort_reason = plan.agents[i].name + " exited with code " + std::to_string(code) +
                       (robots_started ? "" : " before the robots started") + ": " + last_log_line(log_path);
      }
    }
  };

  while (true) {
    const bool alive = group.poll(std::chrono::milliseconds(100), on_line, on_exit);
    display.render();
    if (g_stop_signal.load() != 0 && !interrupted) {
      interrupted = true;
      std::cerr << "\nparallax run: signal " << g_stop_signal.load() << " — stopping every agent\n";
      group.terminate_all(std::chrono::milliseconds(5000));
      continue;
    }
    if (!abort_reason.empty() && !aborting) {
      aborting = true;
      group.terminate_all(std::chrono::milliseconds(5000));
      continue;
    }
    if (aborting) {
      if (!alive) break;
      continue;
    }
    if (!robots_started) {
      const bool waited_too_long = std::chrono::steady_clock::now() - t_services > std::chrono::seconds(30);
      if (stage_ready(AgentStage::kService) || waited_too_long) {
        if (waited_too_long) log().warn("services not ready after 30 s; starting the robots anyway");
        spawn_next_stage(AgentStage::kRobot);
        robots_started = true;
      }
    } else if (!services_stopping) {
      bool robots_done = true;
      for (std::size_t i = 0; i < plan.agents.size(); ++i)
        if (plan.agents[i].stage == AgentStage::kRobot && exit_codes[i] < 0) robots_done = false;
      if (robots_done) {
        services_stopping = true;
        for (std::size_t i = 0; i < plan.agents.size(); ++i)
          if (plan.agents[i].stage == AgentStage::kService && exit_codes[i] < 0) group.terminate(spawn_index[i]);
      }
    }
    // The recorder stops last, once every agent is gone (it holds their final samples).
    if (recorder != SIZE_MAX && !recorder_stopping && (services_stopping || aborting || interrupted) &&
        std::all_of(exit_codes.begin(), exit_codes.end(), [&](int c) { return c >= 0; })) {
      recorder_stopping = true;
      group.terminate(recorder);
    }
    // The viewer stops once every agent is gone and its pages were told the run ended (or 4 s
    // after, should an agent's end not reach it).
    if (viewer != SIZE_MAX && !viewer_stopping && (services_stopping || aborting || interrupted) &&
        std::all_of(exit_codes.begin(), exit_codes.end(), [&](int c) { return c >= 0; })) {
      const auto now = std::chrono::steady_clock::now();
      if (!agents_gone_at) agents_gone_at = now;
      if (viewer_run == "ended" && !viewer_ended_at) viewer_ended_at = now;
      if ((viewer_ended_at && now - *viewer_ended_at > std::chrono::milliseconds(600)) ||
          now - *agents_gone_at > std::chrono::seconds(4)) {
        viewer_stopping = true;
        group.terminate(viewer);
      }
    }
    if (!alive && (robots_started || interrupted)) break;
    if (!alive && !robots_started && failures > 0) break;
  }
  group.terminate_all();
  for (std::size_t i = 0; i < plan.agents.size(); ++i)
    if (!started[i]) display.not_started(plan.agents[i].name);
  display.render(true);

  manifest["finished"] = iso_now();
  manifest["interrupted"] = interrupted;
  if (!abort_reason.empty()) manifest["stopped_because"] = abort_reason;
  nlohmann::json agents = nlohmann::json::array();
  for (std::size_t i = 0; i < plan.agents.size(); ++i) {
    const auto& a = plan.agents[i];
    agents.push_back({{"name", a.name},
                      {"role", a.role},
                      {"id", a.id},
                      {"mode", a.mode},
                      {"dir", a.dir},
                      {"exit_code", exit_codes[i]},
                      {"argv", a.argv}});
  }
  manifest["agents"] = agents;
  write_file_atomic(plan.run_dir / "run.json", manifest.dump(2) + "\n");
  if (aborting) {
    std::cerr << "parallax run: stopped the run: " << abort_reason << "\n"
              << "run folder (not evaluated): " << plan.run_dir.string() << "\n";
    return kExitFailure;
  }
  if (interrupted) {
    std::cerr << "parallax run: interrupted; partial run folder " << plan.run_dir.string() << "\n";
    return 128 + g_stop_signal.load();
  }
  if (!args.no_eval) print_summary(evaluate_and_summarize(plan.run_dir), std::cout);
  std::cerr << "run folder: " << plan.run_dir.string() << "\n";
  return failures == 0 ? kExitOk : kExitFailure;
}

const CommandRegistrar kRun{Command{
    "run", "Launch every agent of a scenario as its own process, show progress, write and evaluate a run folder",
    [](CLI::App& sub) -> std::function<int()> {
      auto args = std::make_shared<RunArgs>();
      sub.add_option("scenario", args->scenario,
                     "Scenario file (protobuf text), e.g. deploy/scenarios/two_robots.pbtxt")
          ->required()
          ->check(CLI::ExistingFile);
      sub.add_option("--out", args->out, "Run folder (default: runs/<scenario>-<UTC time>)");
      sub.add_option("--config", args->config, "Agent configuration file (protobuf text, idl/agent.proto)")
          ->check(CLI::ExistingFile);
      sub.add_flag("--solo", args->solo, "Also run each robot without cooperation on the same frames, for comparison");
      sub.add_flag("--deterministic", args->deterministic,
                   "Repeatable results: robots wait (bounded) for each keyframe's update; humans publish ahead");
      sub.add_flag("--realtime", args->realtime,
                   "Pace every agent at the scenario's frame rate (default: as fast as possible)");
      sub.add_option("--domain", args->domain,
                     "DDS domain id; refused if anyone is on it (default: a free one in 1..200, found by discovery)")
          ->check(CLI::Range(0, 232));
      sub.add_option("--frames", args->frames, "Limit every agent to its first N frames (0: all)")
          ->check(CLI::NonNegativeNumber);
      sub.add_option("--image-encoding", args->image_encoding, "Human keyframe images: raw, png or jpeg")
          ->check(CLI::IsMember({"raw", "png", "jpeg"}))
          ->capture_default_str();
      sub.add_option("--agent-log-level", args->log_level, "Log level of the agent processes")->capture_default_str();
      sub.add_flag("--no-eval", args->no_eval, "Do not evaluate the run folder at the end");
      sub.add_option("--record", args->record,
                     "Record every Parallax topic of the run into this file (parallax record; SQLite, rosbag2 layout)");
      sub.add_flag("--view", args->view,
                   "Start the live viewer (parallax view) with the run and print its URL (http://127.0.0.1:PORT/)");
      sub.add_option("--view-port", args->view_port, "TCP port of the live viewer's page")
          ->check(CLI::Range(1, 65535))
          ->capture_default_str();
      return [args] { return run_launcher(*args); };
    }}};

}  // namespace
}  // namespace parallax::cli
