#pragma once
/// A run folder read into memory (internal to parallax::report). Everything optional is
/// optional because a run can be incomplete; what could not be read is in `problems`.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "parallax/eval/map_metrics.hpp"
#include "parallax/eval/match_metrics.hpp"
#include "parallax/eval/trajectory.hpp"
#include "parallax/geometry/camera.hpp"

namespace parallax::report {

struct Problem {
  std::string file;  ///< relative to the run folder
  std::string reason;
  std::size_t line = 0;
  /// Results are lost: a required file missing, a file unreadable, rows rejected or cut, an
  /// agent that failed. Otherwise a note (something not judged, a fallback criterion).
  bool error = false;
};

class ProblemList {
 public:
  /// A note (see Problem::error).
  void add(std::string file, std::string reason, std::size_t line = 0) {
    items_.push_back({std::move(file), std::move(reason), line, false});
  }
  void add_error(std::string file, std::string reason, std::size_t line = 0) {
    items_.push_back({std::move(file), std::move(reason), line, true});
  }
  /// Rejected rows of one file: the first `max_listed` individually, then a count.
  void add_rows(const std::string& file, const std::vector<eval::RowProblem>& rows, std::size_t max_listed = 5);
  const std::vector<Problem>& items() const { return items_; }

 private:
  std::vector<Problem> items_;
};

struct AgentEntry {
  std::string name;
  std::string role;  ///< robot, human, initializer
  int id = 0;
  std::string mode;  ///< coop, solo (robots)
  std::string dir;   ///< relative to the run folder
  std::optional<int> exit_code;
};

struct AgentMetrics {
  bool present = false;
  std::optional<std::uint64_t> frames, keyframes_sent, updates_applied, updates_ignored, messages_rejected;
  std::optional<double> duration_s;
  std::map<std::string, std::uint64_t> bytes_sent, bytes_received;
  std::vector<double> latency_ms;
  nlohmann::json json;  ///< the whole file (counters the report reads by name, value() with a default)
};

struct FrameLog {
  bool present = false;
  std::size_t frames = 0;
  std::size_t coop_frames = 0;  ///< rows with coop_applied > 0
  std::vector<double> time_ms;
};

struct AgentData {
  AgentEntry entry;
  std::optional<eval::Trajectory> estimate;
  std::optional<eval::Trajectory> truth;
  std::optional<eval::MapFile> map;
  std::optional<eval::LandmarkFile> landmarks;
  std::optional<eval::ConvergenceFile> convergence;
  /// robot keyframe_truth.csv: (keyframe seq, feature id) → true point of its pixel then.
  std::map<std::pair<long long, FeatureId>, Vec3> keyframe_truth;
  AgentMetrics metrics;
  FrameLog frames;
  // Humans (second cameras).
  std::map<KeyframeSeq, TimestampNs> keyframes;
  std::optional<geometry::CameraIntrinsics> camera;
};

struct RunData {
  std::filesystem::path dir;
  std::string scenario, started, finished;
  bool solo = false;
  std::vector<AgentData> agents;
  std::optional<eval::MatchFile> matches;
  std::string match_png;  ///< raw bytes of match.png, empty if absent
  ProblemList problems;
};

/// Throws ConfigError if `run_dir` has no run.json (not a run folder).
RunData load_run(const std::filesystem::path& run_dir);

}  // namespace parallax::report
