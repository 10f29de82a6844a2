// The end of `parallax run`: evaluate the run folder and print the side-by-side table.

// GCC 12 reports a false -Wrestrict inside std::string operator+ at -O3 (GCC PR 105651).
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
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
    }
    if (a.has_sim3) {  // else "-": degenerate (a straight path; the path-length ratio gives the scale)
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
    nlohmann::json ages = nlohmann::json::array();
    for (const auto& e : c.at_age) {
      if (e.pairs > 0) ages.push_back({{"age", e.age}, {"pairs", e.pairs}, {"coop_m", e.coop_m}, {"solo_m", e.solo_m}});
    }
    row["at_age"] = ages;
    if (c.final_map_pairs > 0) {
      row["final_map_pairs"] = c.final_map_pairs;
      row["coop_final_map_m"] = c.coop_final_map_m;
      row["solo_final_map_m"] = c.solo_final_map_m;
    }
    auto frames = [](double f) { return std::isfinite(f) ? nlohmann::json(f) : nlohmann::json("never"); };
    if (c.paired_landmarks > 0) {
      row["coop_frames_to_5pct"] = frames(c.coop_frames_to_5pct);
      row["solo_frames_to_5pct"] = frames(c.solo_frames_to_5pct);
    }
    if (c.coop_ate_m >= 0) row["coop_ate_m"] = c.coop_ate_m;
    if (c.solo_ate_m >= 0) row["solo_ate_m"] = c.solo_ate_m;
    if (c.coop_length_ratio >= 0) row["coop_length_ratio"] = c.coop_length_ratio;
    if (c.solo_length_ratio >= 0) row["solo_length_ratio"] = c.solo_length_ratio;
    row["coop_landmarks"] = c.coop_landmarks;
    row["with_coop_update"] = c.with_coop_update;
    row["updates_applied"] = c.updates_applied;
    row["updates_reverted"] = c.updates_reverted;
    row["updates_refused"] = c.updates_refused;
    row["corrupted_matches"] = c.corrupted_matches;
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
      << "σ-conv [fr]" << std::setw(10) << "updates" << std::setw(11) << "kB/s sent"
      << "\n";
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
    out << "\nDid cooperation help? Coop vs solo over the landmarks both runs created (same birth frame and pixel):\n";
    auto ratio = [](double coop, double solo) {
      std::ostringstream os;
      os << std::fixed << std::setprecision(1);
      if (coop > 0 && solo >= coop)
        os << solo / coop << "x lower";
      else if (solo > 0 && coop > solo)
        os << coop / solo << "x HIGHER";
      return os.str();
    };
    for (const auto& c : summary["comparisons"]) {
      out << "  robot " << c.value("robot_id", 0) << ": depth error ";
      if (c.contains("coop_paired_depth_error_m")) {
        const double a = c["coop_paired_depth_error_m"].get<double>(), b = c["solo_paired_depth_error_m"].get<double>();
        out << cell(c, "coop_paired_depth_error_m", 4, " m") << " vs " << cell(c, "solo_paired_depth_error_m", 4, " m")
            << " (" << ratio(a, b) << ", " << c.value("paired_landmarks", 0) << " landmarks)";
      } else {
        out << "- (no landmark in both runs)";
      }
      if (c.contains("coop_ate_m") && c.contains("solo_ate_m")) {
        out << "; trajectory error " << cell(c, "coop_ate_m", 3, " m") << " vs " << cell(c, "solo_ate_m", 3, " m")
            << " (" << ratio(c["coop_ate_m"].get<double>(), c["solo_ate_m"].get<double>()) << ")";
      }
      out << "\n    at age";
      std::string coop_s, solo_s, ages_s;
      for (const auto& e : c.value("at_age", nlohmann::json::array())) {
        ages_s += (ages_s.empty() ? " " : "/") + std::to_string(e.value("age", 0));
        coop_s += (coop_s.empty() ? "" : "/") + cell(e, "coop_m", 3);
        solo_s += (solo_s.empty() ? "" : "/") + cell(e, "solo_m", 3);
      }
      out << ages_s << " frames: " << coop_s << " vs " << solo_s << " m";
      if (c.contains("coop_final_map_m")) {
        out << "; final map " << cell(c, "coop_final_map_m", 4) << " vs " << cell(c, "solo_final_map_m", 4) << " m";
      }
      auto frames = [&](const char* k) {
        if (!c.contains(k)) return std::string("-");
        return c[k].is_number() ? cell(c, k, 0) : c[k].get<std::string>();
      };
      out << "; sigma < 5 % of depth after " << frames("coop_frames_to_5pct") << " vs " << frames("solo_frames_to_5pct")
          << " frames (median)\n";
      out << "    path length / true: " << cell(c, "coop_length_ratio", 3) << " vs " << cell(c, "solo_length_ratio", 3)
          << "; cooperative updates " << c.value("updates_applied", 0LL) << " applied to "
          << c.value("with_coop_update", 0) << " of " << c.value("coop_landmarks", 0) << " landmarks, "
          << c.value("updates_reverted", 0LL) << " reverted, " << c.value("updates_refused", 0LL) << " refused";
      if (c.value("corrupted_matches", 0LL) > 0)
        out << "; " << c.value("corrupted_matches", 0LL) << " matches corrupted by fault injection";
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
