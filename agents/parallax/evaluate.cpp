// The end of `parallax run`: evaluate the run folder and print the side-by-side table.
#include <cmath>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "launch.hpp"
#include "parallax/base/log.hpp"
#include "parallax/eval/map_metrics.hpp"
#include "parallax/report/report.hpp"

namespace parallax::cli {

namespace {
nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  if (!in) return nlohmann::json::object();
  auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_discarded() ? nlohmann::json::object() : j;
}
long long sum_bytes(const nlohmann::json& m) {
  long long total = 0;
  if (m.contains("bytes_sent") && m["bytes_sent"].is_object())
    for (const auto& [k, v] : m["bytes_sent"].items()) total += v.is_number() ? v.get<long long>() : 0;
  return total;
}
}  // namespace

nlohmann::json evaluate_and_summarize(const std::filesystem::path& run_dir) {
  const report::RunSummary summary = report::evaluate_run(run_dir);
  const auto manifest = read_json(run_dir / "run.json");
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& a : summary.agents) {
    nlohmann::json row;
    row["name"] = a.name;
    row["role"] = a.role;
    row["mode"] = a.mode;
    std::string dir = a.name;
    if (manifest.contains("agents"))
      for (const auto& m : manifest["agents"])
        if (m.value("name", "") == a.name) dir = m.value("dir", a.name);
    const auto metrics = read_json(run_dir / dir / "metrics.json");
    if (a.has_ate) {
      row["ate_m"] = a.ate_m;
      row["ate_sim3_m"] = a.ate_sim3_m;
      row["scale_error"] = a.scale_error;
    }
    if (a.has_depth) row["mean_depth_error_m"] = a.mean_depth_error_m;
    if (a.role == "robot" && std::filesystem::exists(run_dir / dir / "landmarks.csv")) {
      try {
        const auto lm = eval::read_landmarks_csv((run_dir / dir / "landmarks.csv").string());
        const auto d = eval::landmark_depth_errors(lm.landmarks, 1.0);
        if (d.converged > 0) row["frames_to_converge_median"] = d.frames_to_converge.median;
        row["landmarks"] = d.created;
        row["converged_fraction"] = d.created ? static_cast<double>(d.converged) / d.created : 0.0;
      } catch (const std::exception& e) {
        log().warn("{}: {}", (run_dir / dir / "landmarks.csv").string(), e.what());
      }
    }
    row["updates_applied"] = metrics.value("updates_applied", 0LL);
    const double duration = metrics.value("sequence_s", metrics.value("duration_s", 0.0));
    const double wall = metrics.value("duration_s", 0.0);
    row["bytes_sent"] = sum_bytes(metrics);
    row["kB_per_s"] = wall > 0 ? sum_bytes(metrics) / wall / 1e3 : 0.0;
    row["sequence_s"] = duration;
    rows.push_back(row);
  }
  nlohmann::json comparisons = nlohmann::json::array();
  for (const auto& c : summary.comparisons) {
    nlohmann::json row{{"robot_id", c.robot_id}, {"paired_landmarks", c.paired_landmarks}};
    if (c.paired_landmarks > 0) {
      row["coop_paired_depth_error_m"] = c.coop_paired_depth_error_m;
      row["solo_paired_depth_error_m"] = c.solo_paired_depth_error_m;
    }
    comparisons.push_back(row);
  }
  nlohmann::json out;
  out["agents"] = rows;
  out["comparisons"] = comparisons;
  out["report_html"] = summary.report_html.string();
  out["problems"] = summary.problems;
  return out;
}

void print_summary(const nlohmann::json& summary, std::ostream& out) {
  auto cell = [](const nlohmann::json& row, const char* key, int precision, const char* unit = "") {
    if (!row.contains(key) || !row[key].is_number()) return std::string("-");
    std::ostringstream os;
    os << std::fixed << std::setprecision(precision) << row[key].get<double>() << unit;
    return os.str();
  };
  out << "\n"
      << std::left << std::setw(18) << "agent" << std::setw(6) << "mode" << std::right << std::setw(10) << "ATE [m]"
      << std::setw(11) << "ATE-S3 [m]" << std::setw(9) << "scale±" << std::setw(13) << "depth err[m]" << std::setw(12)
      << "σ-conv [fr]" << std::setw(10) << "updates" << std::setw(11) << "kB/s sent" << "\n";
  out << std::string(100, '-') << "\n";
  for (const auto& row : summary["agents"]) {
    out << std::left << std::setw(18) << row.value("name", "") << std::setw(6) << row.value("mode", "") << std::right
        << std::setw(10) << cell(row, "ate_m", 3) << std::setw(11) << cell(row, "ate_sim3_m", 3) << std::setw(9)
        << cell(row, "scale_error", 3) << std::setw(13) << cell(row, "mean_depth_error_m", 3) << std::setw(12)
        << cell(row, "frames_to_converge_median", 0) << std::setw(10)
        << (row.value("role", "") == "robot" ? std::to_string(row.value("updates_applied", 0LL)) : std::string("-"))
        << std::setw(11) << cell(row, "kB_per_s", 1) << "\n";
  }
  // The depth errors above are over each run's own landmarks; once the runs diverge these are
  // different sets, so the landmarks both runs created are compared on their own too.
  if (summary.contains("comparisons") && !summary["comparisons"].empty()) {
    out << "\nlandmarks both runs of a robot created (same birth frame and pixel), mean depth error:\n";
    for (const auto& c : summary["comparisons"]) {
      out << "  robot " << c.value("robot_id", 0) << ": " << c.value("paired_landmarks", 0) << " landmarks";
      if (c.contains("coop_paired_depth_error_m")) {
        out << ", coop " << cell(c, "coop_paired_depth_error_m", 4, " m") << ", solo "
            << cell(c, "solo_paired_depth_error_m", 4, " m");
      }
      out << "\n";
    }
  }
  if (summary.contains("problems") && !summary["problems"].empty()) {
    out << "\nproblems found while evaluating:\n";
    for (const auto& p : summary["problems"]) out << "  " << p.get<std::string>() << "\n";
  }
  if (summary.contains("report_html")) out << "\nreport: " << summary["report_html"].get<std::string>() << "\n";
}

}  // namespace parallax::cli
