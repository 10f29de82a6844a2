#pragma once
/// Helpers for semantic validation of configuration files: every message is one sentence
/// naming the file and the field path ("<file>: agents[0] ('robot-1').intrinsics.fx: must be > 0 (got -3)").
#include <filesystem>
#include <string>

#include "parallax/base/errors.hpp"

namespace parallax::config {

/// ConfigError "<file>: <field>: <problem>" (the style of the sim validators).
[[noreturn]] void field_error(const std::string& file, const std::string& field, const std::string& problem);

/// "<prefix>[<i>]" / "<prefix>.<name>" builders for field paths.
std::string path_index(const std::string& prefix, int i);
std::string path_field(const std::string& prefix, const std::string& name);

/// A path written in a file, resolved against the directory of that file (absolute paths
/// are returned unchanged).
std::filesystem::path resolve_relative(const std::string& file, const std::string& path_in_file);

/// Shortest text that prints `v` exactly (for messages).
std::string fmt_value(double v);

}  // namespace parallax::config
