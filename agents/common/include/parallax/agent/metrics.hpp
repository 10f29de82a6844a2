#pragma once
/// Small helpers shared by the agents' metrics.json writers.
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

/// Writes pretty JSON to `path` (atomically: temp file + rename); throws on I/O failure.
void write_json(const std::filesystem::path& path, const nlohmann::json& j);

}  // namespace parallax::agent
