#pragma once
/// Subcommand registry of the `parallax` CLI. Each cmd_<name>.cpp registers itself with a
/// static CommandRegistrar; main() builds the CLI11 app from the registry. A command's run
/// function returns the process exit code; ConfigError thrown from it becomes exit 2.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace parallax::cli {

struct Command {
  std::string name;
  std::string description;
  /// Adds the subcommand's options to `sub` and returns the function that runs it.
  std::function<std::function<int()>(CLI::App& sub)> setup;
};

std::vector<Command>& registry();

struct CommandRegistrar {
  explicit CommandRegistrar(Command c) { registry().push_back(std::move(c)); }
};

}  // namespace parallax::cli
