#include "parallax/report/report.hpp"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "page.hpp"
#include "run_data.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/base/printf.hpp"
#include "parallax/eval/cooperation.hpp"
#include "parallax/eval/map_metrics.hpp"
#include "parallax/eval/stats.hpp"

namespace parallax::report {
namespace fs = std::filesystem;

namespace {

constexpr double kChi2_2dof_95 = 5.991464547107979;  // 95 % of a 2-D Gaussian
const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#bcbd22"};
const char* kHumanColor = "#e377c2";
const char* kTruthColor = "#555555";

std::string color_for(int robot_id) {
  const int n = static_cast<int>(std::size(kPalette));
  return kPalette[((robot_id % n) + n) % n];
}

void set_stats(const eval::Stats& s, proto::Stats* p) {
  p->set_count(s.count);
  if (s.empty()) return;
  p->set_mean(s.mean);
  p->set_median(s.median);
  p->set_std(s.std);
  p->set_min(s.min);
  p->set_max(s.max);
  p->set_rmse(s.rmse);
  p->set_p90(s.p90);
  p->set_p99(s.p99);
}

void set_ate(const eval::AteResult& r, proto::TrajectoryError* p) {
  p->set_alignment(eval::to_string(r.alignment));
  p->set_valid(r.valid);
  p->set_pairs(r.pairs);
  if (!r.valid) {
    p->set_reason(r.reason);
    return;
  }
  set_stats(r.translation_m, p->mutable_translation_m());
  set_stats(r.rotation_deg, p->mutable_rotation_deg());
  p->set_scale(r.transform.s);
  p->set_scale_error(r.scale_error);
}

void set_matches(const eval::MatchCounts& m, proto::MatchQuality* p) {
  p->set_criterion(m.criterion);
  p->set_tolerance(m.tolerance);
  p->set_rows(m.rows);
  p->set_accepted(m.accepted);
  p->set_judged(m.judged);
  p->set_correct(m.correct);
  p->set_possible(m.possible);
  p->set_precision(m.precision);
  p->set_recall(m.recall);
  p->set_corrupted(m.corrupted);
  for (const auto& [k, v] : m.by_status) (*p->mutable_by_status())[k] = v;
}

/// The two world axes of the top-down map and its name. The synthetic world is z up
/// (common/sim/world.hpp), so x–y is preferred unless the ground-truth paths clearly vary
/// least along another axis (datasets with y or x vertical).
struct GroundPlane {
  int i = 0, j = 1;
  std::string name = "x-y";
};

GroundPlane choose_ground_plane(const RunData& run) {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  std::size_t n = 0;
  for (const auto& a : run.agents) {
    const auto& t = a.truth ? a.truth : a.estimate;
    if (!t) continue;
    for (const auto& T : t->poses) {
      lo = lo.cwiseMin(T.translation());
      hi = hi.cwiseMax(T.translation());
      ++n;
    }
  }
  GroundPlane g;
  if (n < 2) return g;
  const Vec3 ext = hi - lo;
  int vertical = 2;
  Eigen::Index k_min = 0;
  ext.minCoeff(&k_min);
  if (ext(2) > 1.5 * ext(k_min) + 1e-9) vertical = static_cast<int>(k_min);
  // Right-handed view from "above": screen x × screen y points at the viewer.
  if (vertical == 1) {
    g = {0, 2, "x-z"};  // y down (camera-style worlds): x right, z up the screen looks from −y
  } else if (vertical == 0) {
    g = {1, 2, "y-z"};
  }
  return g;
}

std::vector<Vec2> project(const std::vector<Vec3>& p, const GroundPlane& g, std::size_t max_points) {
  std::vector<Vec2> out;
  const std::size_t stride =
      std::max<std::size_t>(1, (p.size() + max_points - 1) / std::max<std::size_t>(1, max_points));
  for (std::size_t k = 0; k < p.size(); k += stride) out.emplace_back(p[k](g.i), p[k](g.j));
  if (!p.empty() && (p.size() - 1) % stride != 0) out.emplace_back(p.back()(g.i), p.back()(g.j));
  return out;
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

}  // namespace

std::string RunSummary::text() const {
  std::ostringstream o;
  for (const auto& a : agents) {
    if (a.role != "robot") continue;
    o << a.name << " (" << a.mode << "): ";
    if (a.has_ate) {
      o << "ATE " << printf_string("%.3f", a.ate_m) << " m";
      if (a.has_sim3) {
        o << ", Sim(3) " << printf_string("%.3f", a.ate_sim3_m) << " m, scale error "
          << printf_string("%.3f", a.scale_error);
      } else {
        o << ", Sim(3) degenerate";
      }
    } else {
      o << "no ATE";
    }
    if (a.has_depth) o << ", mean depth error " << printf_string("%.3f", a.mean_depth_error_m) << " m";
    o << "\n";
  }
  o << problems.size() << " problem(s)";
  if (!errors.empty()) {
    o << ", " << errors.size() << " of them errors (results lost: a file missing, unreadable or cut, an agent failed):";
    for (const auto& e : errors) o << "\n  " << e;
  } else if (!problems.empty()) {
    o << ", first: " << problems.front();
  }
  o << "\nreport: " << report_html.string() << "\n";
  return o.str();
}

RunSummary evaluate_run(const fs::path& run_dir, const fs::path& out_dir_in, const EvalOptions& options) {
  RunData run = load_run(run_dir);
  const fs::path out_dir = out_dir_in.empty() ? run.dir : out_dir_in;

  Page page;
  proto::Report& rep = page.report;
  rep.set_run_dir(run.dir.string());
  rep.set_scenario(run.scenario);
  rep.set_started(run.started);
  rep.set_finished(run.finished);
  rep.set_solo(run.solo);
  rep.set_generated(iso_now());
  const GroundPlane plane = choose_ground_plane(run);
  rep.set_ground_plane(plane.name);

  PagePlot map, err, sigma, depth;
  const std::string axes = "xyz";
  map.options = {"plot-map",
                 "Top-down map (" + plane.name + " plane)",
                 std::string(1, axes[plane.i]) + " [m]",
                 std::string(1, axes[plane.j]) + " [m]",
                 1100,
                 720,
                 true,
                 false,
                 "estimates as recorded (no alignment); ellipses: 95 % landmark position uncertainty"};
  err.options = {"plot-error",
                 "Position error over time",
                 "time since start [s]",
                 "ATE, no alignment [m]",
                 1100,
                 420,
                 false,
                 false,
                 "‖p_est − p_true‖ per associated pose"};
  sigma.options = {"plot-sigma",
                   "Depth uncertainty convergence",
                   "landmark age [frames]",
                   "median depth σ [m]",
                   1100,
                   420,
                   false,
                   true,
                   "median over landmarks alive at that age (convergence.csv)"};
  depth.options = {"plot-depth",
                   "Depth error convergence",
                   "landmark age [frames]",
                   "median |depth error| [m]",
                   1100,
                   420,
                   false,
                   true,
                   "median over landmarks alive at that age (convergence.csv)"};

  TimestampNs t0 = std::numeric_limits<TimestampNs>::max();
  for (const auto& a : run.agents) {
    for (const auto* t : {a.truth ? &*a.truth : nullptr, a.estimate ? &*a.estimate : nullptr}) {
      if (t && !t->empty()) t0 = std::min(t0, t->stamps.front());
    }
  }
  if (t0 == std::numeric_limits<TimestampNs>::max()) t0 = 0;

  RunSummary summary;
  std::set<int> truth_drawn;

  for (const auto& a : run.agents) {
    proto::Agent* pa = rep.add_agents();
    const AgentEntry& e = a.entry;
    pa->set_name(e.name);
    pa->set_role(e.role);
    pa->set_id(e.id);
    if (!e.mode.empty()) pa->set_mode(e.mode);
    pa->set_dir(e.dir);
    if (e.exit_code) pa->set_exit_code(*e.exit_code);
    AgentSummary as;
    as.name = e.name;
    as.role = e.role;
    as.mode = e.mode;

    const auto& m = a.metrics;
    if (m.frames)
      pa->set_frames(*m.frames);
    else if (a.frames.present)
      pa->set_frames(a.frames.frames);
    if (m.duration_s) pa->set_duration_s(*m.duration_s);
    if (m.keyframes_sent) pa->set_keyframes_sent(*m.keyframes_sent);
    if (m.updates_applied) pa->set_updates_applied(*m.updates_applied);
    if (m.updates_ignored) pa->set_updates_ignored(*m.updates_ignored);
    if (m.messages_rejected) pa->set_messages_rejected(*m.messages_rejected);
    if (!m.latency_ms.empty()) set_stats(eval::summarize(m.latency_ms), pa->mutable_latency_ms());
    if (a.frames.present) {
      pa->set_frames_with_coop_update(a.frames.coop_frames);
      set_stats(eval::summarize(a.frames.time_ms), pa->mutable_frame_time_ms());
    }
    if (m.present) {
      const double dur = m.duration_s.value_or(0.0);
      std::set<std::string> topics;
      for (const auto& [t, b] : m.bytes_sent) topics.insert(t);
      for (const auto& [t, b] : m.bytes_received) topics.insert(t);
      double sent = 0.0, recv = 0.0;
      for (const auto& t : topics) {
        proto::TopicBandwidth* tb = pa->add_bandwidth();
        tb->set_topic(t);
        const auto s = m.bytes_sent.count(t) ? m.bytes_sent.at(t) : 0;
        const auto r = m.bytes_received.count(t) ? m.bytes_received.at(t) : 0;
        tb->set_bytes_sent(s);
        tb->set_bytes_received(r);
        tb->set_bytes_per_s_sent(eval::topic_rates({{t, s}}, dur)[0].bytes_per_s);
        tb->set_bytes_per_s_received(eval::topic_rates({{t, r}}, dur)[0].bytes_per_s);
        sent += tb->bytes_per_s_sent();
        recv += tb->bytes_per_s_received();
      }
      if (!topics.empty()) {
        pa->set_bytes_per_s_sent(sent);
        pa->set_bytes_per_s_received(recv);
        if (!(dur > 0.0)) run.problems.add(e.dir + "/metrics.json", "no positive duration_s: byte rates are 0");
      }
    }

    const std::string color = e.role == "human" ? kHumanColor : color_for(e.id);
    const bool solo = e.mode == "solo";
    // Trajectory metrics (robots, and humans: the reported pose against the truth).
    eval::Sim3 sim3;
    double scale = 1.0;
    if (a.truth && a.estimate) {
      eval::AteResult none;
      for (auto al :
           {eval::Alignment::kNone, eval::Alignment::kSE3, eval::Alignment::kSim3, eval::Alignment::kOrigin}) {
        eval::AteOptions o;
        o.alignment = al;
        o.association = options.association;
        const eval::AteResult r = eval::compute_ate(*a.truth, *a.estimate, o);
        set_ate(r, pa->add_ate());
        if (al == eval::Alignment::kNone) none = r;
        if (al == eval::Alignment::kSim3 && r.valid) {
          sim3 = r.transform;
          scale = r.transform.s;
          as.has_sim3 = true;
          as.ate_sim3_m = r.translation_m.rmse;
          as.scale_error = r.scale_error;
        }
        // An invalid alignment (e.g. a straight-line path for Sim(3)) is a property of the data,
        // not a file problem: its reason is in report.json and on the page.
      }
      if (none.valid) {
        as.has_ate = true;
        as.ate_m = none.translation_m.rmse;
        if (e.role == "robot") {
          PlotSeries s{e.name, color, solo ? PlotSeries::Kind::kDotted : PlotSeries::Kind::kLine};
          for (std::size_t k = 0; k < none.t_s.size(); ++k)
            s.points.emplace_back(none.t_s[k] - to_seconds(t0), none.error_m[k]);
          if (s.points.size() > options.max_points_per_series) {
            std::vector<Vec2> d;
            const std::size_t stride =
                (s.points.size() + options.max_points_per_series - 1) / options.max_points_per_series;
            for (std::size_t k = 0; k < s.points.size(); k += stride) d.push_back(s.points[k]);
            s.points = std::move(d);
          }
          s.width = 1.8;
          s.tooltip = e.name + ": RMSE " + printf_string("%.3f", none.translation_m.rmse) + " m";
          err.series.push_back(std::move(s));
        }
      }
      if (e.role == "robot") {
        eval::RpeOptions ro;
        ro.delta = options.rpe_delta;
        ro.unit = options.rpe_unit;
        ro.alignment = eval::Alignment::kSim3;
        ro.association = options.association;
        const eval::RpeResult r = eval::compute_rpe(*a.truth, *a.estimate, ro);
        proto::RelativeError* pr = pa->mutable_rpe();
        pr->set_delta(ro.delta);
        pr->set_unit(ro.unit == eval::DeltaUnit::kFrames ? "frames" : "m");
        pr->set_alignment("sim3");
        pr->set_valid(r.valid);
        pr->set_pairs(r.pairs);
        if (r.valid) {
          set_stats(r.translation_m, pr->mutable_translation_m());
          set_stats(r.rotation_deg, pr->mutable_rotation_deg());
        } else {
          pr->set_reason(r.reason);
        }
      }
    }

    // Map: ground truth path (once per robot id / human), estimate, landmarks.
    if (a.truth && (e.role != "robot" || !truth_drawn.count(e.id))) {
      if (e.role == "robot") truth_drawn.insert(e.id);
      PlotSeries s{e.role == "robot" ? "robot-" + std::to_string(e.id) + " truth" : e.name + " path (truth)",
                   e.role == "robot" ? kTruthColor : kHumanColor,
                   e.role == "robot" ? PlotSeries::Kind::kDashed : PlotSeries::Kind::kLine};
      s.points = project(a.truth->positions(), plane, options.max_points_per_series);
      s.width = e.role == "robot" ? 1.3 : 2.2;
      if (e.role != "initializer") map.series.push_back(std::move(s));
    }
    if (e.role == "robot" && a.estimate) {
      PlotSeries s{e.name + " estimate", color, solo ? PlotSeries::Kind::kDotted : PlotSeries::Kind::kLine};
      s.points = project(a.estimate->positions(), plane, options.max_points_per_series);
      s.width = solo ? 2.0 : 2.2;
      map.series.push_back(std::move(s));
    }
    if (e.role == "robot" && a.map) {
      proto::LandmarkAccuracy* pl = pa->mutable_landmarks();
      const eval::PositionErrors pe = eval::landmark_position_errors(a.map->landmarks, sim3);
      pl->set_landmarks_in_map(pe.landmarks);
      pl->set_map_with_truth(pe.with_truth);
      set_stats(pe.raw_m, pl->mutable_position_error_m());
      set_stats(pe.aligned_m, pl->mutable_position_error_aligned_m());
      PlotSeries s{e.name + " landmarks", color, PlotSeries::Kind::kEllipses};
      const auto& L = a.map->landmarks;
      const std::size_t stride =
          std::max<std::size_t>(1, (L.size() + options.max_landmarks_per_agent - 1) /
                                       std::max<std::size_t>(1, options.max_landmarks_per_agent));
      for (std::size_t k = 0; k < L.size(); k += stride) {
        const Vec2 c(L[k].p_w(plane.i), L[k].p_w(plane.j));
        Mat2 C;
        C << L[k].cov(plane.i, plane.i), L[k].cov(plane.i, plane.j), L[k].cov(plane.j, plane.i),
            L[k].cov(plane.j, plane.j);
        s.points.push_back(c);
        s.ellipses.push_back(ellipse_from_covariance(c, C, std::sqrt(kChi2_2dof_95)));
      }
      s.tooltip = e.name + ": " + std::to_string(L.size()) + " landmarks" +
                  (stride > 1 ? " (every " + std::to_string(stride) + "th drawn)" : "");
      map.series.push_back(std::move(s));
    }
    if (e.role == "robot" && a.landmarks) {
      proto::LandmarkAccuracy* pl = pa->mutable_landmarks();
      const eval::DepthErrors de = eval::landmark_depth_errors(a.landmarks->landmarks, scale);
      pl->set_landmarks_created(de.created);
      pl->set_depth_with_truth(de.with_truth);
      set_stats(de.abs_m, pl->mutable_depth_error_m());
      set_stats(de.scaled_abs_m, pl->mutable_depth_error_scaled_m());
      set_stats(de.relative, pl->mutable_relative_depth_error());
      pl->set_converged(de.converged);
      set_stats(de.frames_to_converge, pl->mutable_frames_to_converge());
      pl->set_with_coop_update(de.with_coop);
      set_stats(de.frames_to_converge_coop, pl->mutable_frames_to_converge_coop());
      if (!de.abs_m.empty()) {
        as.has_depth = true;
        as.mean_depth_error_m = de.abs_m.mean;
      }
    }
    if (e.role == "robot" && a.convergence) {
      const eval::ConvergenceCurve c = eval::convergence_curve(a.convergence->samples, 3);
      PlotSeries s{e.name, color, solo ? PlotSeries::Kind::kDotted : PlotSeries::Kind::kLine};
      PlotSeries d = s;
      for (std::size_t k = 0; k < c.age.size(); ++k) {
        s.points.emplace_back(c.age[k], c.median_sigma[k]);
        d.points.emplace_back(c.age[k], c.median_abs_error[k]);
      }
      s.width = d.width = 2.0;
      sigma.series.push_back(std::move(s));
      depth.series.push_back(std::move(d));
    }
    summary.agents.push_back(as);
  }

  // Cooperative vs solo, per robot id.
  std::map<std::pair<int, bool>, const AgentData*> robot_of;  // (id, solo) → its run data
  for (const auto& a : run.agents) {
    if (a.entry.role == "robot") robot_of[{a.entry.id, a.entry.mode == "solo"}] = &a;
  }
  // Path length of the estimate over that of the truth, over the associated poses.
  auto length_ratio = [&](const AgentData& a) -> std::optional<double> {
    if (!a.estimate || !a.truth) return std::nullopt;
    const eval::Association as = eval::associate(*a.estimate, *a.truth, options.association);
    if (as.size() < 2) return std::nullopt;
    double le = 0, lt = 0;
    for (std::size_t k = 1; k < as.size(); ++k) {
      le += (a.estimate->poses[as.est[k]].translation() - a.estimate->poses[as.est[k - 1]].translation()).norm();
      lt += (a.truth->poses[as.ref[k]].translation() - a.truth->poses[as.ref[k - 1]].translation()).norm();
    }
    if (!(lt > 1e-9)) return std::nullopt;
    return le / lt;
  };
  std::map<AgentId, long long> corrupted_of;
  if (run.matches) {
    for (const auto& r : run.matches->rows) corrupted_of[r.robot_id] += r.corrupted ? 1 : 0;
  }
  std::map<int, std::pair<const proto::Agent*, const proto::Agent*>> pairs;
  for (const auto& a : rep.agents()) {
    if (a.role() != "robot") continue;
    auto& p = pairs[a.id()];
    (a.mode() == "solo" ? p.second : p.first) = &a;
  }
  auto ate_of = [](const proto::Agent& a, const std::string& al) -> std::optional<const proto::TrajectoryError*> {
    for (const auto& t : a.ate()) {
      if (t.alignment() == al && t.valid()) return &t;
    }
    return std::nullopt;
  };
  for (const auto& [id, p] : pairs) {
    if (!p.first || !p.second) continue;
    proto::Comparison* c = rep.add_comparisons();
    c->set_robot_id(id);
    if (auto t = ate_of(*p.first, "none")) c->set_coop_ate_m((*t)->translation_m().rmse());
    if (auto t = ate_of(*p.second, "none")) c->set_solo_ate_m((*t)->translation_m().rmse());
    if (auto t = ate_of(*p.first, "sim3")) {
      c->set_coop_ate_sim3_m((*t)->translation_m().rmse());
      c->set_coop_scale_error((*t)->scale_error());
    }
    if (auto t = ate_of(*p.second, "sim3")) {
      c->set_solo_ate_sim3_m((*t)->translation_m().rmse());
      c->set_solo_scale_error((*t)->scale_error());
    }
    if (p.first->landmarks().depth_error_m().count() > 0)
      c->set_coop_depth_error_m(p.first->landmarks().depth_error_m().mean());
    if (p.second->landmarks().depth_error_m().count() > 0)
      c->set_solo_depth_error_m(p.second->landmarks().depth_error_m().mean());
    const auto rc = robot_of.find({id, false}), rs = robot_of.find({id, true});
    if (rc == robot_of.end() || rs == robot_of.end()) continue;
    const AgentData& ac = *rc->second;
    const AgentData& as = *rs->second;
    ComparisonSummary cs;
    cs.robot_id = id;
    if (c->has_coop_ate_m()) cs.coop_ate_m = c->coop_ate_m();
    if (c->has_solo_ate_m()) cs.solo_ate_m = c->solo_ate_m();
    if (auto r = length_ratio(ac)) c->set_coop_length_ratio(*r), cs.coop_length_ratio = *r;
    if (auto r = length_ratio(as)) c->set_solo_length_ratio(*r), cs.solo_length_ratio = *r;
    auto counter = [&](const char* k) {
      const auto& j = ac.metrics.json;
      return j.is_object() && j.contains(k) && j[k].is_number_integer() ? j[k].get<long long>() : 0LL;
    };
    cs.updates_applied = counter("coop_features_applied");
    cs.updates_reverted = counter("coop_reverted");
    cs.updates_refused = counter("coop_gated") + counter("coop_refused") + counter("coop_on_probation_skipped") +
                         counter("coop_little_gain");
    cs.corrupted_matches = corrupted_of[id];
    c->set_coop_updates_applied(static_cast<std::uint64_t>(cs.updates_applied));
    c->set_coop_updates_reverted(static_cast<std::uint64_t>(cs.updates_reverted));
    c->set_coop_updates_refused(static_cast<std::uint64_t>(cs.updates_refused));
    c->set_corrupted_matches(static_cast<std::uint64_t>(cs.corrupted_matches));
    if (ac.landmarks && as.landmarks) {
      static const std::vector<eval::ConvergenceSample> kNone;
      const eval::CooperationComparison cc =
          eval::compare_cooperation(ac.landmarks->landmarks, ac.convergence ? ac.convergence->samples : kNone,
                                    as.landmarks->landmarks, as.convergence ? as.convergence->samples : kNone);
      c->set_paired_landmarks(static_cast<std::int32_t>(cc.all.pairs));
      cs.paired_landmarks = cc.all.pairs;
      if (cc.all.pairs > 0) {
        c->set_coop_paired_depth_error_m(cc.all.a_mean_m);
        c->set_solo_paired_depth_error_m(cc.all.b_mean_m);
        cs.coop_paired_depth_error_m = cc.all.a_mean_m;
        cs.solo_paired_depth_error_m = cc.all.b_mean_m;
      }
      for (const auto& e : cc.at_age) {
        proto::AgeDepthError* pe = c->add_paired_at_age();
        pe->set_age(e.age);
        pe->set_pairs(static_cast<std::int32_t>(e.pairs));
        if (e.pairs > 0) pe->set_coop_m(e.coop_m), pe->set_solo_m(e.solo_m);
        cs.at_age.push_back({e.age, e.pairs, e.coop_m, e.solo_m});
      }
      c->set_final_map_pairs(static_cast<std::int32_t>(cc.final_map.pairs));
      cs.final_map_pairs = cc.final_map.pairs;
      if (cc.final_map.pairs > 0) {
        c->set_coop_final_map_depth_error_m(cc.final_map.a_mean_m);
        c->set_solo_final_map_depth_error_m(cc.final_map.b_mean_m);
        cs.coop_final_map_m = cc.final_map.a_mean_m;
        cs.solo_final_map_m = cc.final_map.b_mean_m;
      }
      if (std::isfinite(cc.coop_frames_to_5pct)) c->set_coop_frames_to_5pct(cc.coop_frames_to_5pct);
      if (std::isfinite(cc.solo_frames_to_5pct)) c->set_solo_frames_to_5pct(cc.solo_frames_to_5pct);
      cs.coop_frames_to_5pct = cc.coop_frames_to_5pct;
      cs.solo_frames_to_5pct = cc.solo_frames_to_5pct;
      c->set_coop_landmarks(cc.coop_landmarks);
      c->set_landmarks_with_coop_update(cc.with_coop_update);
      c->set_landmarks_with_reverted_update(cc.with_reverted_update);
      cs.coop_landmarks = cc.coop_landmarks;
      cs.with_coop_update = cc.with_coop_update;
      cs.with_reverted_update = cc.with_reverted_update;
    }
    summary.comparisons.push_back(cs);
  }

  // Matches: join ground truth, then precision/recall overall and per robot.
  if (run.matches) {
    eval::MatchTruth truth;
    for (const auto& a : run.agents) {
      if (a.entry.role == "robot" && a.entry.mode != "solo" && a.landmarks) {
        for (const auto& l : a.landmarks->landmarks) {
          if (l.p_gt.allFinite()) truth.points[{a.entry.id, l.id}] = l.p_gt;
        }
        for (const auto& [k, p] : a.keyframe_truth) truth.keyframe_points[{a.entry.id, k.first, k.second}] = p;
      }
      if (a.entry.role == "human") {
        if (a.camera) truth.second_cameras[a.entry.id] = *a.camera;
        if (a.truth) {
          for (const auto& [seq, stamp] : a.keyframes) {
            eval::Trajectory one;
            one.push_back(stamp, geometry::SE3());
            const eval::Association as = eval::associate(one, *a.truth, options.association);
            if (as.size() == 1) truth.second_poses[{a.entry.id, seq}] = a.truth->poses[as.est[0]];
          }
        }
      }
    }
    const eval::JoinReport jr = eval::join_match_truth(*run.matches, truth);
    if (jr.missing_point > 0) {
      run.problems.add("initializer/matches.csv",
                       std::to_string(jr.missing_point) +
                           " rows without a true 3-D point (feature not in robot-<id>/landmarks.csv "
                           "gt_x,gt_y,gt_z): not judged");
    }
    if (!run.matches->has_pixel_truth && !run.matches->rows.empty()) {
      run.problems.add("initializer/matches.csv",
                       "true pixel unavailable (" + std::to_string(jr.missing_camera) +
                           " rows without the human's camera.pbtxt, " + std::to_string(jr.missing_pose) +
                           " without a true human pose at the keyframe): 3-D criterion used");
    }
    proto::Matches* pm = rep.mutable_matches();
    set_matches(eval::match_precision_recall(*run.matches, options.match_criterion), pm->mutable_all());
    std::set<AgentId> robots;
    for (const auto& r : run.matches->rows) robots.insert(r.robot_id);
    for (AgentId id : robots) {
      proto::MatchQuality* q = pm->add_per_robot();
      set_matches(eval::match_precision_recall(*run.matches, options.match_criterion, id), q);
      q->set_robot_id(id);
    }
  }

  for (const auto& p : run.problems.items()) {
    proto::Problem* pp = rep.add_problems();
    pp->set_file(p.file);
    pp->set_reason(p.reason);
    if (p.line) pp->set_line(p.line);
    pp->set_error(p.error);
    summary.problems.push_back(p.file + (p.line ? ":" + std::to_string(p.line) : "") + ": " + p.reason);
    if (p.error) summary.errors.push_back(summary.problems.back());
  }
  page.match_png = run.match_png;
  rep.set_match_image(!run.match_png.empty());
  map.caption = "Dashed grey: true robot paths; solid: cooperative estimates; dotted: solo estimates; pink: humans.";
  page.plots = {std::move(map), std::move(err), std::move(sigma), std::move(depth)};

  // Outputs.
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(out_dir.string() + ": cannot create folder: " + ec.message());
  std::string json;
  google::protobuf::util::JsonPrintOptions jo;
  jo.add_whitespace = true;
  jo.preserve_proto_field_names = true;
  const auto status = google::protobuf::util::MessageToJsonString(rep, &json, jo);
  if (!status.ok()) throw std::runtime_error("report.json: " + status.ToString());
  summary.report_json = out_dir / "report.json";
  summary.report_html = out_dir / "report.html";
  write_file_atomic(summary.report_json, json);
  write_file_atomic(summary.report_html, render_html(page));
  log().info("eval: {} agents, {} problems → {}", rep.agents_size(), rep.problems_size(), summary.report_html.string());
  return summary;
}

}  // namespace parallax::report
