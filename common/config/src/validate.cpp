#include "parallax/config/validate.hpp"

#include <charconv>

namespace parallax::config {

void field_error(const std::string& file, const std::string& field, const std::string& problem) {
  throw ConfigError(file, field + ": " + problem);
}

std::string path_index(const std::string& prefix, int i) {
  return prefix + "[" + std::to_string(i) + "]";
}

std::string path_field(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

std::filesystem::path resolve_relative(const std::string& file, const std::string& path_in_file) {
  std::filesystem::path p(path_in_file);
  if (p.is_absolute()) return p;
  return std::filesystem::path(file).parent_path() / p;
}

std::string fmt_value(double v) {
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return ec == std::errc() ? std::string(buf, p) : std::to_string(v);
}

}  // namespace parallax::config
