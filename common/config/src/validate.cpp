#include "parallax/config/validate.hpp"

#include <cstdio>
#include <cstdlib>

namespace parallax::config {

void field_error(const std::string& file, const std::string& field, const std::string& problem) {
  throw ConfigError(file, field + " " + problem);
}

std::string path_index(const std::string& prefix, int i) { return prefix + "[" + std::to_string(i) + "]"; }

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
  std::snprintf(buf, sizeof buf, "%.17g", v);
  // Prefer the shortest representation that round-trips.
  for (int prec = 1; prec <= 17; ++prec) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*g", prec, v);
    if (std::strtod(b, nullptr) == v) return b;
  }
  return buf;
}

}  // namespace parallax::config
