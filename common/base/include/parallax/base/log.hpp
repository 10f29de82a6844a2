#pragma once
/// One logger for every Parallax process (spdlog). Libraries log through parallax::log();
/// main() calls init_logging() once.
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

namespace parallax {

/// The process-wide logger ("parallax"); created on first use with stderr output.
spdlog::logger& log();

/// Configure the process-wide logger: level name (trace, debug, info, warn, error, off), a tag
/// printed on every line (e.g. "robot-1"), optional log file (appended, in addition to stderr).
void init_logging(const std::string& level, const std::string& tag = "", const std::string& file = "");

}  // namespace parallax
