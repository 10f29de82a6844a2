// `parallax`: the user-facing CLI. Thin: parse, dispatch, map exceptions to exit codes.
#include <algorithm>
#include <iostream>
#include <map>

#include "command.hpp"

#include "parallax/agent/isa_check.hpp"
#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::cli {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace parallax::cli

int main(int argc, char** argv) {
  using namespace parallax;
  CLI::App app{"Parallax: cooperative monocular SLAM (inverse-depth EKF + common-region matching over DDS)"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();

  auto commands = cli::registry();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<std::string, std::function<int()>> runners;
  for (const auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.description);
    runners[c.name] = c.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    init_logging(log_level);
    for (const auto& [name, run] : runners) {
      if (app.got_subcommand(name)) return run();
    }
    return kExitUsage;
  } catch (const ConfigError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}
