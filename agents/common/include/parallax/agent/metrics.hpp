#pragma once
/// Small helpers shared by the agents' metrics.json writers.
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace parallax::agent {

/// {"n", "median", "p90", "p99", "max", "mean"} of a sample (empty sample: n = 0 only).
nlohmann::json summarize(std::vector<double> values);

/// The counter key of a rejection reason: its text up to the first ':' (the field it names),
/// so that rejections are counted per field, not per value.
std::string rejection_key(const std::string& reason);

/// Writes pretty JSON to `path` atomically (`<path>.tmp`, renamed over it: a reader or a kill
/// sees the previous complete version or the new one). Throws IoError ("<path>: <strerror>").
void write_json(const std::filesystem::path& path, const nlohmann::json& j);

/// How often an agent rewrites its metrics.json while it runs, so that a SIGKILL leaves the
/// last complete one (docs/run_folder.md).
inline constexpr std::chrono::seconds kMetricsPeriod{2};

/// True at most once per period of wall time (the first call: true).
class PeriodicWriter {
 public:
  explicit PeriodicWriter(std::chrono::steady_clock::duration period = kMetricsPeriod) : period_(period) {}
  bool due();

 private:
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point next_{};
};

}  // namespace parallax::agent
