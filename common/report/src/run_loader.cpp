#include <algorithm>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "run_data.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/camera_file.hpp"

namespace parallax::report {
namespace fs = std::filesystem;
using nlohmann::json;

void ProblemList::add_rows(const std::string& file, const std::vector<eval::RowProblem>& rows, std::size_t max_listed) {
  for (std::size_t i = 0; i < rows.size() && i < max_listed; ++i)
    add_error(file, "row rejected: " + rows[i].reason, rows[i].line);
  if (rows.size() > max_listed) {
    add_error(file, std::to_string(rows.size() - max_listed) + " more rows rejected (" + std::to_string(rows.size()) +
                        " in total)");
  }
}

namespace {

class Loader {
 public:
  explicit Loader(RunData& run) : run_(run) {}

  std::string rel(const fs::path& p) const { return fs::relative(p, run_.dir).generic_string(); }

  /// Strips the run folder from messages so problems name files relative to it.
  std::string clean(std::string msg) const {
    for (const std::string& prefix : {run_.dir.string() + "/", run_.dir.string()}) {
      for (std::size_t pos; !prefix.empty() && (pos = msg.find(prefix)) != std::string::npos;)
        msg.erase(pos, prefix.size());
    }
    return msg;
  }

  enum class Need { kRequired, kOptional };
  /// Runs `f` if `path` exists; a missing file or any exception becomes a problem: an error,
  /// except an optional file's absence (a note).
  template <class F>
  bool load(const fs::path& path, const std::string& why_needed, F&& f, Need need = Need::kRequired) {
    if (!fs::exists(path)) {
      std::string reason = "missing" + (why_needed.empty() ? std::string() : " (" + why_needed + ")");
      if (need == Need::kRequired) {
        run_.problems.add_error(rel(path), std::move(reason));
      } else {
        run_.problems.add(rel(path), std::move(reason));
      }
      return false;
    }
    try {
      f(path.string());
      return true;
    } catch (const std::exception& e) {
      std::string msg = clean(e.what());
      // ConfigError messages start with the file name; keep only the reason.
      const std::string r = rel(path);
      if (msg.rfind(r + ": ", 0) == 0) msg = msg.substr(r.size() + 2);
      run_.problems.add_error(r, msg);
      return false;
    }
  }

  void parse_run_json(const fs::path& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    json j;
    try {
      j = json::parse(ss.str());
    } catch (const json::parse_error& e) {
      run_.problems.add_error("run.json",
                              std::string("not valid JSON (") + e.what() + "); agent folders found by name");
      discover_agents();
      return;
    }
    if (!j.is_object()) {
      run_.problems.add_error("run.json", "not a JSON object; agent folders found by name");
      discover_agents();
      return;
    }
    auto str = [&](const json& o, const char* k, const std::string& ctx) -> std::string {
      if (!o.contains(k)) return {};
      if (!o[k].is_string()) {
        run_.problems.add_error("run.json", ctx + "field '" + k + "' is not a string");
        return {};
      }
      return o[k].get<std::string>();
    };
    run_.scenario = str(j, "scenario", "");
    run_.started = str(j, "started", "");
    run_.finished = str(j, "finished", "");
    if (j.contains("solo") && j["solo"].is_boolean()) run_.solo = j["solo"].get<bool>();
    if (!j.contains("agents") || !j["agents"].is_array()) {
      run_.problems.add_error("run.json", "no 'agents' array; agent folders found by name");
      discover_agents();
      return;
    }
    std::size_t k = 0;
    for (const auto& a : j["agents"]) {
      const std::string ctx = "agents[" + std::to_string(k++) + "]: ";
      if (!a.is_object()) {
        run_.problems.add_error("run.json", ctx + "not an object");
        continue;
      }
      AgentEntry e;
      e.name = str(a, "name", ctx);
      e.role = str(a, "role", ctx);
      e.mode = str(a, "mode", ctx);
      e.dir = str(a, "dir", ctx);
      if (a.contains("id") && a["id"].is_number_integer()) e.id = a["id"].get<int>();
      if (a.contains("exit_code") && a["exit_code"].is_number_integer()) e.exit_code = a["exit_code"].get<int>();
      if (e.name.empty()) e.name = e.dir;
      if (e.dir.empty()) e.dir = e.name;
      if (e.name.empty() || (e.role != "robot" && e.role != "human" && e.role != "initializer")) {
        run_.problems.add_error(
            "run.json", ctx + "needs a name/dir and role robot, human or initializer (got role '" + e.role + "')");
        continue;
      }
      if (e.role == "robot" && e.mode.empty()) e.mode = e.name.ends_with("-solo") ? "solo" : "coop";
      add_agent(std::move(e));
    }
  }

  void discover_agents() {
    static const std::regex robot(R"(robot-(\d+)(-solo)?)"), human(R"(human-(\d+))");
    std::vector<std::string> names;
    for (const auto& d : fs::directory_iterator(run_.dir)) {
      if (d.is_directory()) names.push_back(d.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    for (const auto& n : names) {
      std::smatch m;
      AgentEntry e;
      e.name = e.dir = n;
      if (std::regex_match(n, m, robot)) {
        e.role = "robot";
        e.id = std::stoi(m[1]);
        e.mode = m[2].matched ? "solo" : "coop";
      } else if (std::regex_match(n, m, human)) {
        e.role = "human";
        e.id = std::stoi(m[1]);
      } else if (n == "initializer") {
        e.role = "initializer";
      } else {
        continue;
      }
      add_agent(std::move(e));
    }
  }

  void add_agent(AgentEntry e) {
    AgentData a;
    a.entry = std::move(e);
    run_.agents.push_back(std::move(a));
  }

  void load_metrics(AgentData& a, const fs::path& path) {
    load(path, "counters, bytes and latency", [&](const std::string& p) {
      std::ifstream in(p);
      std::stringstream ss;
      ss << in.rdbuf();
      json j;
      try {
        j = json::parse(ss.str());
      } catch (const json::parse_error& e) {
        throw std::runtime_error(std::string("not valid JSON (truncated?): ") + e.what());
      }
      if (!j.is_object()) throw std::runtime_error("not a JSON object");
      AgentMetrics& m = a.metrics;
      m.present = true;
      m.json = j;
      const std::string r = rel(path);
      auto u64 = [&](const char* k, std::optional<std::uint64_t>& out) {
        if (!j.contains(k)) return;
        if (j[k].is_number_unsigned() || (j[k].is_number_integer() && j[k].get<long long>() >= 0)) {
          out = j[k].get<std::uint64_t>();
        } else {
          run_.problems.add_error(r, std::string("field '") + k + "' is not a non-negative integer");
        }
      };
      u64("frames", m.frames);
      u64("keyframes_sent", m.keyframes_sent);
      u64("updates_applied", m.updates_applied);
      u64("updates_ignored", m.updates_ignored);
      u64("messages_rejected", m.messages_rejected);
      if (j.contains("duration_s")) {
        if (j["duration_s"].is_number()) {
          m.duration_s = j["duration_s"].get<double>();
        } else {
          run_.problems.add_error(r, "field 'duration_s' is not a number");
        }
      }
      auto bytes = [&](const char* k, std::map<std::string, std::uint64_t>& out) {
        if (!j.contains(k)) return;
        if (!j[k].is_object()) {
          run_.problems.add_error(r, std::string("field '") + k + "' is not an object of topic: bytes");
          return;
        }
        for (const auto& [topic, v] : j[k].items()) {
          if (v.is_number_integer() && v.get<long long>() >= 0) {
            out[topic] = v.get<std::uint64_t>();
          } else {
            run_.problems.add_error(r, std::string("field '") + k + "." + topic + "' is not a byte count");
          }
        }
      };
      bytes("bytes_sent", m.bytes_sent);
      bytes("bytes_received", m.bytes_received);
      if (j.contains("latency_ms")) {
        if (!j["latency_ms"].is_array()) {
          run_.problems.add_error(r, "field 'latency_ms' is not an array");
        } else {
          std::size_t bad = 0;
          for (const auto& v : j["latency_ms"]) {
            if (v.is_number()) {
              m.latency_ms.push_back(v.get<double>());
            } else {
              ++bad;
            }
          }
          if (bad) run_.problems.add_error(r, "latency_ms: " + std::to_string(bad) + " entries are not numbers");
        }
      }
    });
  }

  void load_frames(AgentData& a, const fs::path& path) {
    load(path, "per-frame timing and cooperative updates", [&](const std::string& p) {
      const eval::CsvTable t = eval::CsvTable::read(p, {"frame", "coop_applied", "time_ms"});
      run_.problems.add_rows(rel(path), t.rejected());
      const std::size_t cc = *t.column("coop_applied"), ct = *t.column("time_ms");
      a.frames.present = true;
      std::vector<eval::RowProblem> bad;
      for (std::size_t r = 0; r < t.rows(); ++r) {
        eval::RowReader row(t, r);
        const double coop = row.num(cc), ms = row.num(ct);
        if (!row.ok()) {
          bad.push_back({t.line(r), row.error()});
          continue;
        }
        ++a.frames.frames;
        if (coop > 0) ++a.frames.coop_frames;
        a.frames.time_ms.push_back(ms);
      }
      run_.problems.add_rows(rel(path), bad);
    });
  }

  void load_trajectory(const fs::path& path, std::optional<eval::Trajectory>& out, const std::string& why,
                       Need need = Need::kRequired) {
    load(
        path, why,
        [&](const std::string& p) {
          eval::TumFile f = eval::read_tum(p);
          run_.problems.add_rows(rel(path), f.rejected);
          if (f.trajectory.empty()) throw std::runtime_error("no valid poses");
          out = std::move(f.trajectory);
        },
        need);
  }

  void load_agent(AgentData& a) {
    const fs::path d = run_.dir / a.entry.dir;
    if (a.entry.exit_code && *a.entry.exit_code != 0) {
      run_.problems.add_error(a.entry.dir, "process exited with code " + std::to_string(*a.entry.exit_code));
    }
    if (!fs::is_directory(d)) {
      run_.problems.add_error(a.entry.dir, "agent folder missing");
      return;
    }
    const std::string& role = a.entry.role;
    load_metrics(a, d / "metrics.json");
    if (role == "robot") {
      load_trajectory(d / "trajectory.txt", a.estimate, "no estimated trajectory");
      load_trajectory(d / "groundtruth.txt", a.truth, "no ground truth: ATE/RPE not computed", Need::kOptional);
      load(d / "map.csv", "final landmarks", [&](const std::string& p) {
        a.map = eval::read_map_csv(p);
        run_.problems.add_rows(rel(d / "map.csv"), a.map->rejected);
      });
      load(d / "landmarks.csv", "depth errors and convergence", [&](const std::string& p) {
        a.landmarks = eval::read_landmarks_csv(p);
        run_.problems.add_rows(rel(d / "landmarks.csv"), a.landmarks->rejected);
      });
      load(d / "convergence.csv", "depth-sigma convergence plot", [&](const std::string& p) {
        a.convergence = eval::read_convergence_csv(p);
        run_.problems.add_rows(rel(d / "convergence.csv"), a.convergence->rejected);
      });
      load_frames(a, d / "frames.csv");
      // Optional (cooperative runs with ground truth): the true point of each keyframe pixel.
      if (fs::exists(d / "keyframe_truth.csv")) {
        load(d / "keyframe_truth.csv", "", [&](const std::string& p) {
          const eval::CsvTable t = eval::CsvTable::read(p, {"keyframe_seq", "feature_id", "gt_x", "gt_y", "gt_z"});
          run_.problems.add_rows(rel(d / "keyframe_truth.csv"), t.rejected());
          std::vector<eval::RowProblem> bad;
          for (std::size_t r = 0; r < t.rows(); ++r) {
            eval::RowReader row(t, r);
            const long long seq = row.integer(*t.column("keyframe_seq"));
            const FeatureId id = row.integer(*t.column("feature_id"));
            const Vec3 p_gt(row.num(*t.column("gt_x")), row.num(*t.column("gt_y")), row.num(*t.column("gt_z")));
            if (!row.ok()) {
              bad.push_back({t.line(r), row.error()});
              continue;
            }
            if (p_gt.allFinite()) a.keyframe_truth[{seq, id}] = p_gt;
          }
          run_.problems.add_rows(rel(d / "keyframe_truth.csv"), bad);
        });
      }
    } else if (role == "human") {
      load_trajectory(d / "groundtruth.txt", a.truth, "the human's true path", Need::kOptional);
      load_trajectory(d / "trajectory.txt", a.estimate, "the pose the human reported");
      load(d / "keyframes.csv", "human keyframe stamps for the match ground truth", [&](const std::string& p) {
        const eval::CsvTable t = eval::CsvTable::read(p, {"seq", "stamp"});
        run_.problems.add_rows(rel(d / "keyframes.csv"), t.rejected());
        std::vector<eval::RowProblem> bad;
        for (std::size_t r = 0; r < t.rows(); ++r) {
          const auto seq = eval::parse_int(t.text(r, *t.column("seq")));
          const auto stamp = eval::parse_seconds(t.text(r, *t.column("stamp")));
          if (!seq || !stamp) {
            bad.push_back({t.line(r), "seq or stamp is not a number"});
            continue;
          }
          a.keyframes[*seq] = *stamp;
        }
        run_.problems.add_rows(rel(d / "keyframes.csv"), bad);
      });
      load(
          d / "camera.pbtxt", "human camera intrinsics: matches judged by the 3-D criterion",
          [&](const std::string& p) { a.camera = config::load_camera_file(p).intrinsics; }, Need::kOptional);
    } else if (role == "initializer") {
      load(d / "matches.csv", "match precision/recall", [&](const std::string& p) {
        run_.matches = eval::read_matches_csv(p);
        run_.problems.add_rows(rel(d / "matches.csv"), run_.matches->rejected);
      });
    }
  }

 private:
  RunData& run_;
};

}  // namespace

RunData load_run(const fs::path& run_dir) {
  if (!fs::is_directory(run_dir)) throw ConfigError(run_dir.string(), "not a folder");
  const fs::path run_json = run_dir / "run.json";
  if (!fs::exists(run_json)) {
    throw ConfigError(run_dir.string(), "not a run folder (no run.json; expected the output of `parallax run`)");
  }
  RunData run;
  run.dir = fs::weakly_canonical(run_dir);
  Loader loader(run);
  loader.parse_run_json(run.dir / "run.json");
  if (run.agents.empty()) run.problems.add_error("run.json", "lists no agents");
  for (auto& a : run.agents) loader.load_agent(a);
  // The match picture: RUN_DIR/match.png if the user put one there, else the one the
  // initializer drew (initializer folder), the first initializer's when there are several.
  std::vector<fs::path> pngs{run.dir / "match.png"};
  for (const auto& a : run.agents) {
    if (a.entry.role == "initializer") pngs.push_back(run.dir / a.entry.dir / "match.png");
  }
  for (const fs::path& png : pngs) {
    if (!fs::exists(png)) continue;
    std::ifstream in(png, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    static const std::string kSignature = "\x89PNG\r\n\x1a\n";
    const std::string bytes = ss.str();
    if (bytes.compare(0, kSignature.size(), kSignature) != 0) {
      run.problems.add(fs::relative(png, run.dir).string(), "not a PNG file; not embedded");
      continue;
    }
    run.match_png = bytes;
    break;
  }
  return run;
}

}  // namespace parallax::report
