#include "parallax/dds/config.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::dds {
namespace {
std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}
}  // namespace

std::string default_config_path() {
  return PARALLAX_DEFAULT_DDS_CONFIG;
}

std::vector<std::string> config_files_in_uri(const std::string& uri) {
  std::vector<std::string> files;
  std::size_t pos = 0;
  while (pos <= uri.size()) {
    // Inline XML may itself contain commas: once an item starts with '<', the rest is XML.
    const std::string rest = trim(uri.substr(pos));
    if (rest.empty()) break;
    if (rest.front() == '<') break;
    const auto comma = uri.find(',', pos);
    std::string item = trim(uri.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (!item.empty()) {
      if (item.rfind("file://", 0) == 0) item = item.substr(7);
      files.push_back(item);
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return files;
}

std::string configure_environment() {
  const char* env = std::getenv("CYCLONEDDS_URI");
  std::string uri;
  if (env == nullptr || trim(env).empty()) {
    uri = "file://" + default_config_path();
    if (setenv("CYCLONEDDS_URI", uri.c_str(), 1) != 0)
      throw ConfigError("CYCLONEDDS_URI", "cannot set the environment variable");
    log().debug("CYCLONEDDS_URI unset: using {}", uri);
  } else {
    uri = env;
  }
  for (const std::string& f : config_files_in_uri(uri)) {
    std::error_code ec;
    if (!std::filesystem::exists(f, ec))
      throw ConfigError(f, "Cyclone DDS configuration file does not exist (CYCLONEDDS_URI=" + uri + ")");
    if (std::filesystem::is_directory(f, ec))
      throw ConfigError(f, "Cyclone DDS configuration is a directory, not a file (CYCLONEDDS_URI=" + uri + ")");
    std::ifstream in(f);
    if (!in || in.peek() == std::ifstream::traits_type::eof())
      throw ConfigError(f, "Cyclone DDS configuration file is unreadable or empty (CYCLONEDDS_URI=" + uri + ")");
  }
  return uri;
}

}  // namespace parallax::dds
