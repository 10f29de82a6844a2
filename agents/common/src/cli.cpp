#include "parallax/agent/cli.hpp"

#include <signal.h>

#include <iostream>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::agent {

void add_common_options(CLI::App& app, CommonArgs& a, bool with_source) {
  app.add_option("--id", a.id, "Agent id, unique on the DDS domain")->required()->check(CLI::NonNegativeNumber);
  if (with_source) {
    app.add_option("--scenario", a.scenario, "Scenario file: the synthetic world (default data source)")
        ->check(CLI::ExistingFile);
    app.add_option("--dataset", a.dataset,
                   "dataset folder, TUM convention (rgb.txt, camera.pbtxt, ...) or EuRoC MAV (mav0/cam0/...)")
        ->check(CLI::ExistingDirectory);
    app.add_option("--frames", a.frames, "Use only the first N frames (0: all)")->check(CLI::NonNegativeNumber);
  }
  app.add_option("--domain", a.domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--config", a.config, "Agent configuration (protobuf text, idl/agent.proto)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", a.out, "Output folder (trajectory, map, metrics)");
  app.add_flag("--status-stdout", a.status_stdout,
               "Print one JSON status line per update on stdout (for the launcher)");
  app.add_flag("--deterministic", a.deterministic, "Deterministic mode (bounded waits so that results repeat)");
  app.add_flag("--realtime", a.realtime, "Pace frames at the sequence's frame rate");
  app.add_option("--log-level", a.log_level, "trace, debug, info, warn, error, off")->capture_default_str();
}

int run_agent_main(int argc, char** argv, CLI::App& app, CommonArgs& args, const std::string& tag_prefix,
                   bool with_source, const std::function<int()>& body) {
  // A closed stdout (the launcher that read the status lines is gone) is an EPIPE write
  // error, not a reason to die and lose the run's files.
  ::signal(SIGPIPE, SIG_IGN);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    init_logging(args.log_level, tag_prefix + "-" + std::to_string(args.id));
    if (with_source && args.scenario.empty() == args.dataset.empty()) {
      throw ConfigError("give exactly one data source: --scenario FILE or --dataset DIR");
    }
    return body();
  } catch (const ConfigError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace parallax::agent
