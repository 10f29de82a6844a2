#include "parallax/base/log.hpp"

#include <mutex>

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "parallax/base/errors.hpp"

namespace parallax {
namespace {
std::shared_ptr<spdlog::logger>& logger_slot() {
  static std::shared_ptr<spdlog::logger> logger;
  return logger;
}
std::mutex& logger_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

spdlog::logger& log() {
  std::lock_guard lock(logger_mutex());
  auto& slot = logger_slot();
  if (!slot) {
    slot = std::make_shared<spdlog::logger>("parallax", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    slot->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    slot->set_level(spdlog::level::info);
  }
  return *slot;
}

void init_logging(const std::string& level, const std::string& tag, const std::string& file) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off") {
    throw ConfigError("--log-level: unknown level '" + level + "' (trace, debug, info, warn, error, off)");
  }
  std::vector<spdlog::sink_ptr> sinks{std::make_shared<spdlog::sinks::stderr_color_sink_mt>()};
  if (!file.empty()) sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(file, false));
  auto logger = std::make_shared<spdlog::logger>("parallax", sinks.begin(), sinks.end());
  logger->set_pattern(tag.empty() ? "[%H:%M:%S.%e] [%^%l%$] %v" : "[%H:%M:%S.%e] [%^%l%$] [" + tag + "] %v");
  logger->set_level(lvl);
  logger->flush_on(spdlog::level::warn);
  std::lock_guard lock(logger_mutex());
  logger_slot() = logger;
}

}  // namespace parallax
