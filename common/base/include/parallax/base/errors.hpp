#pragma once
/// Error types that travel up to main(). Libraries throw; only main() decides the exit code.
///
///  * ConfigError — bad configuration, scenario, camera file, dataset or command line: exit 2.
///    Its message already names the file (and line/column or row where known).
///  * std::runtime_error and others — runtime failures: exit 1.
#include <stdexcept>
#include <string>

namespace parallax {

class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
  /// "<file>: <what>"
  ConfigError(const std::string& file, const std::string& what) : std::runtime_error(file + ": " + what) {}
  /// "<file>:<line>:<column>: <what>"
  ConfigError(const std::string& file, int line, int column, const std::string& what)
      : std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + what) {}
};

/// Exit codes shared by every Parallax executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

}  // namespace parallax
