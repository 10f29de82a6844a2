#pragma once
/// Command-line options every agent process takes, and the main() wrapper that maps
/// exceptions to exit codes (ConfigError and CLI errors → 2, other failures → 1).
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace parallax::agent {

struct CommonArgs {
  int id = -1;
  std::string scenario;  ///< the synthetic world (default data source)
  std::string dataset;   ///< or a dataset folder (TUM convention or EuRoC MAV)
  int domain = 0;
  std::string config;  ///< agent configuration (protobuf text, idl/agent.proto)
  std::string out;     ///< output folder
  bool status_stdout = false;
  bool deterministic = false;
  bool realtime = false;
  int frames = 0;  ///< 0: all
  std::string log_level = "info";
};

/// Adds the common options. `with_source`: --scenario/--dataset/--frames (not the initializer).
void add_common_options(CLI::App& app, CommonArgs& args, bool with_source);

/// Parses argv, initialises logging (tag = `tag_prefix`-<id>), runs `body`, and maps
/// exceptions to exit codes. Also checks that exactly one of --scenario/--dataset is given
/// when `with_source`.
int run_agent_main(int argc, char** argv, CLI::App& app, CommonArgs& args, const std::string& tag_prefix,
                   bool with_source, const std::function<int()>& body);

}  // namespace parallax::agent
