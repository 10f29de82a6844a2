#pragma once
/// The run report: `parallax eval RUN_DIR` and the end of `parallax run` call evaluate_run().
///
/// Reads a run folder (docs/run_folder.md), computes every metric with parallax::eval and
/// writes OUT_DIR/report.json (schema idl/report.proto, protobuf JSON mapping, original field
/// names) and OUT_DIR/report.html: one self-contained page (no network access; plots are
/// inline SVG, see src/svg_plot.hpp for why; match.png inlined as base64 when present).
///
/// Bad input: a folder without run.json is not a run → ConfigError (exit 2 in the CLI).
/// Any other missing, truncated or malformed file becomes an entry in the report's
/// `problems` (file relative to the run folder, reason, line when one row is at fault) and
/// everything that could be read is still evaluated and drawn. An unparsable run.json is a
/// problem too: the agent folders are then discovered by name (robot-<id>[-solo], human-<id>,
/// initializer).
#include <filesystem>
#include <string>
#include <vector>

#include "parallax/eval/match_metrics.hpp"
#include "parallax/eval/trajectory_metrics.hpp"

namespace parallax::report {

struct EvalOptions {
  eval::AssociationOptions association;  ///< estimate ↔ ground truth stamps
  double rpe_delta = 1.0;
  eval::DeltaUnit rpe_unit = eval::DeltaUnit::kMetres;
  eval::MatchCriterion match_criterion;
  std::size_t max_points_per_series = 2500;    ///< plots decimate longer trajectories
  std::size_t max_landmarks_per_agent = 2000;  ///< map shows at most this many ellipses
};

struct AgentSummary {
  std::string name;
  std::string role;
  std::string mode;
  bool has_ate = false;
  double ate_m = 0.0;        ///< RMSE, no alignment
  bool has_sim3 = false;     ///< false where the Sim(3) alignment is degenerate (a straight path)
  double ate_sim3_m = 0.0;   ///< RMSE after Sim(3)
  double scale_error = 0.0;  ///< |s − 1|
  bool has_depth = false;
  double mean_depth_error_m = 0.0;
};

/// A robot run with cooperation and its solo twin on the same frames.
struct ComparisonSummary {
  int robot_id = 0;
  std::size_t paired_landmarks = 0;        ///< born in the same frame at the same pixel in both runs
  double coop_paired_depth_error_m = 0.0;  ///< mean |d − d_gt| over those pairs (when paired_landmarks > 0)
  double solo_paired_depth_error_m = 0.0;
  /// (age, pairs, coop, solo) mean depth errors at fixed ages (eval::compare_cooperation).
  struct AtAge {
    int age = 0;
    std::size_t pairs = 0;
    double coop_m = 0.0, solo_m = 0.0;
  };
  std::vector<AtAge> at_age;
  std::size_t final_map_pairs = 0;
  double coop_final_map_m = 0.0, solo_final_map_m = 0.0;
  double coop_frames_to_5pct = 0.0, solo_frames_to_5pct = 0.0;  ///< +∞: never (median)
  double coop_ate_m = -1.0, solo_ate_m = -1.0;                  ///< no alignment; < 0: unknown
  double coop_length_ratio = -1.0, solo_length_ratio = -1.0;    ///< < 0: unknown
  std::size_t coop_landmarks = 0, with_coop_update = 0, with_reverted_update = 0;
  long long updates_applied = 0, updates_reverted = 0, updates_refused = 0, corrupted_matches = 0;
};

struct RunSummary {
  std::filesystem::path report_json;
  std::filesystem::path report_html;
  std::vector<AgentSummary> agents;
  std::vector<ComparisonSummary> comparisons;
  std::vector<std::string> problems;  ///< "file[:line]: reason"
  std::vector<std::string> errors;    ///< the problems that lose results (see report.proto Problem.error)
  /// A few human-readable lines (per-agent ATE, problem count) for a console.
  std::string text() const;
};

/// Evaluates RUN_DIR; writes report.json and report.html into out_dir (RUN_DIR when empty,
/// created if needed). Throws ConfigError if run_dir has no run.json, std::runtime_error if
/// the outputs cannot be written.
RunSummary evaluate_run(const std::filesystem::path& run_dir, const std::filesystem::path& out_dir = {},
                        const EvalOptions& options = {});

}  // namespace parallax::report
