#pragma once
/// Error types that travel up to main(). Libraries throw; only main() decides the exit code.
///
///  * ConfigError — bad configuration, scenario, camera file, dataset or command line: exit 2.
///    Its message already names the file (and line/column or row where known).
///  * IoError — an output file could not be written (full disk, read-only folder...): exit 1.
///    Its message is "<file>: <strerror(errno)>" (out_file.hpp checks every write).
///  * std::runtime_error and others — runtime failures: exit 1.
#include <cstring>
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

class IoError : public std::runtime_error {
 public:
  /// "<file>: <strerror(err)>", e.g. "run/robot-1/map.csv: No space left on device".
  IoError(const std::string& file, int err) : std::runtime_error(file + ": " + std::strerror(err)), errno_(err) {}
  int error_number() const { return errno_; }

 private:
  int errno_;
};

/// Exit codes shared by every Parallax executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

}  // namespace parallax
