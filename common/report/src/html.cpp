#include <cmath>
#include <map>
#include <set>

#include "page.hpp"

#include "parallax/base/printf.hpp"

namespace parallax::report {
namespace {

const char* kStyle = R"css(
body { font-family: -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 24px 32px; color: #222; max-width: 1400px; }
h1 { font-size: 24px; margin-bottom: 4px; } h2 { font-size: 19px; margin-top: 32px; border-bottom: 1px solid #ddd; padding-bottom: 4px; }
.meta { color: #555; font-size: 13px; } .meta code { background: #f4f4f4; padding: 1px 4px; }
table { border-collapse: collapse; font-size: 13px; margin: 8px 0; }
th, td { border: 1px solid #ddd; padding: 4px 8px; text-align: right; white-space: nowrap; }
th { background: #f3f5f8; white-space: normal; vertical-align: bottom; max-width: 110px; }
.scroll { overflow-x: auto; } td.l, th.l { text-align: left; }
tr.solo td { background: #fafafa; color: #444; }
.problems { border: 2px solid #d9534f; background: #fdf3f2; padding: 8px 14px; border-radius: 4px; }
.problems td { text-align: left; white-space: normal; }
.ok { border: 1px solid #5cb85c; background: #f2faf2; padding: 6px 14px; border-radius: 4px; }
.verdict { font-size: 15px; margin: 4px 0; } .better { color: #2a7a2a; font-weight: bold; } .worse { color: #b52b27; font-weight: bold; }
figure { margin: 18px 0; } figcaption { color: #555; font-size: 13px; }
svg.plot { border: 1px solid #eee; background: #fcfcfc; max-width: 100%; height: auto; }
.legend-item.off { opacity: 0.35; }
img.match { max-width: 100%; border: 1px solid #ccc; }
.defs { font-size: 13px; color: #444; } .defs li { margin: 3px 0; }
)css";

// Legend clicks toggle series; on load the script records the series of every plot in
// #report-status (what the browser test reads), then marks the page ready.
const char* kScript = R"js(
(function () {
  'use strict';
  document.querySelectorAll('svg.plot .legend-item').forEach(function (item) {
    item.addEventListener('click', function () {
      var target = document.getElementById(item.getAttribute('data-target'));
      if (!target) { return; }
      var hidden = target.style.display === 'none';
      target.style.display = hidden ? '' : 'none';
      item.classList.toggle('off', !hidden);
    });
  });
  var counts = {};
  document.querySelectorAll('svg.plot').forEach(function (svg) {
    counts[svg.id] = svg.querySelectorAll('g.series').length;
  });
  var status = document.getElementById('report-status');
  status.setAttribute('data-series', JSON.stringify(counts));
  status.setAttribute('data-ready', '1');
})();
)js";

std::string num(double v, const char* f = "%.3f") {
  return std::isfinite(v) ? printf_string(f, v) : "—";
}

std::string td(const std::string& s, bool left = false) {
  return std::string(left ? "<td class=\"l\">" : "<td>") + s + "</td>";
}

std::string rate(double bps) {
  if (!std::isfinite(bps)) return "—";
  if (bps >= 1e6) return num(bps / 1e6, "%.2f") + " MB/s";
  if (bps >= 1e3) return num(bps / 1e3, "%.1f") + " kB/s";
  return num(bps, "%.0f") + " B/s";
}

const proto::TrajectoryError* ate(const proto::Agent& a, const std::string& al) {
  for (const auto& t : a.ate()) {
    if (t.alignment() == al) return &t;
  }
  return nullptr;
}

std::string ate_cell(const proto::Agent& a, const std::string& al) {
  const auto* t = ate(a, al);
  if (!t) return "—";
  if (!t->valid()) return "<span title=\"" + escape(t->reason()) + "\">n/a</span>";
  return num(t->translation_m().rmse());
}

std::string stats_cell(const proto::Stats& s, const char* f = "%.3f") {
  return s.count() == 0 ? "—" : num(s.mean(), f);
}

std::string verdict(const std::string& what, double coop, double solo, const char* unit) {
  std::string s = what + ": cooperative " + num(coop) + " " + unit + " vs solo " + num(solo) + " " + unit;
  if (std::isfinite(coop) && std::isfinite(solo) && solo > 0.0) {
    const double change = (coop - solo) / solo * 100.0;
    s += change <= 0.0 ? " <span class=\"better\">(" + num(-change, "%.0f") + " % lower)</span>"
                       : " <span class=\"worse\">(" + num(change, "%.0f") + " % higher)</span>";
  }
  return s;
}

}  // namespace

std::string base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string render_html(const Page& page) {
  const proto::Report& r = page.report;
  std::string h;
  h.reserve(1 << 20);
  const std::string title = "Parallax run report" + (r.scenario().empty() ? std::string() : " — " + r.scenario());
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + escape(title) +
       "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  h += "<h1>" + escape(title) + "</h1>\n<p class=\"meta\">run <code>" + escape(r.run_dir()) + "</code> · started " +
       escape(r.started().empty() ? "?" : r.started()) + " · finished " +
       escape(r.finished().empty() ? "?" : r.finished()) + " · evaluated " + escape(r.generated()) +
       (r.solo() ? " · with solo baselines" : "") + "</p>\n";

  // Verdict: did cooperation help?
  if (r.comparisons_size() > 0) {
    h += "<h2>Did cooperation help?</h2>\n";
    for (const auto& c : r.comparisons()) {
      const double nan = std::nan("");
      h += "<p class=\"verdict\"><b>robot-" + std::to_string(c.robot_id()) + "</b> — " +
           verdict("trajectory error (no alignment)", c.has_coop_ate_m() ? c.coop_ate_m() : nan,
                   c.has_solo_ate_m() ? c.solo_ate_m() : nan, "m") +
           "; " +
           verdict("scale error", c.has_coop_scale_error() ? c.coop_scale_error() : nan,
                   c.has_solo_scale_error() ? c.solo_scale_error() : nan, "") +
           "; " +
           verdict("mean landmark depth error", c.has_coop_depth_error_m() ? c.coop_depth_error_m() : nan,
                   c.has_solo_depth_error_m() ? c.solo_depth_error_m() : nan, "m") +
           "; " +
           verdict("the same over the " + std::to_string(c.paired_landmarks()) + " landmarks both runs created",
                   c.has_coop_paired_depth_error_m() ? c.coop_paired_depth_error_m() : nan,
                   c.has_solo_paired_depth_error_m() ? c.solo_paired_depth_error_m() : nan, "m") +
           "</p>\n";
      // The paired landmarks by age, on the final map, and how fast they converge.
      h += "<table class=\"coop\" id=\"coop-robot-" + std::to_string(c.robot_id()) +
           "\"><tr><th class=\"l\">paired landmarks</th><th>pairs</th><th>cooperative [m]</th><th>solo [m]</th></tr>\n";
      for (const auto& e : c.paired_at_age()) {
        h += "<tr>" + td("depth error at age " + std::to_string(e.age()) + " frames", true) +
             td(std::to_string(e.pairs())) + td(e.has_coop_m() ? num(e.coop_m()) : "—") +
             td(e.has_solo_m() ? num(e.solo_m()) : "—") + "</tr>\n";
      }
      h += "<tr>" + td("depth error on the final map", true) + td(std::to_string(c.final_map_pairs())) +
           td(c.has_coop_final_map_depth_error_m() ? num(c.coop_final_map_depth_error_m()) : "—") +
           td(c.has_solo_final_map_depth_error_m() ? num(c.solo_final_map_depth_error_m()) : "—") + "</tr>\n";
      h += "<tr>" + td("frames until depth σ < 5 % of depth (median)", true) +
           td(std::to_string(c.paired_landmarks())) +
           td(c.has_coop_frames_to_5pct() ? num(c.coop_frames_to_5pct(), "%.0f") : "never") +
           td(c.has_solo_frames_to_5pct() ? num(c.solo_frames_to_5pct(), "%.0f") : "never") + "</tr>\n";
      h += "<tr>" + td("path length / true path length", true) + td("") +
           td(c.has_coop_length_ratio() ? num(c.coop_length_ratio(), "%.3f") : "—") +
           td(c.has_solo_length_ratio() ? num(c.solo_length_ratio(), "%.3f") : "—") + "</tr>\n</table>\n";
      h += "<p class=\"meta\">cooperative updates: " + std::to_string(c.coop_updates_applied()) + " applied to " +
           std::to_string(c.landmarks_with_coop_update()) + " of " + std::to_string(c.coop_landmarks()) +
           " landmarks; " + std::to_string(c.coop_updates_reverted()) + " reverted by the probation, " +
           std::to_string(c.coop_updates_refused()) + " refused" +
           (c.corrupted_matches() > 0
                ? "; " + std::to_string(c.corrupted_matches()) + " matches corrupted by fault injection"
                : std::string()) +
           "</p>\n";
    }
  }

  // Problems.
  h += "<h2 id=\"problems\">Problems</h2>\n";
  if (r.problems_size() == 0) {
    h += "<p class=\"ok\">Every expected file was present and well-formed.</p>\n";
  } else {
    int errors = 0;
    for (const auto& p : r.problems()) errors += p.error();
    h += "<div class=\"problems\"><p><b>" + std::to_string(r.problems_size()) + " problem(s), " +
         std::to_string(errors) +
         " of them errors</b> (results lost: a file missing, unreadable or cut, an agent failed) — the rest of the run "
         "is evaluated and drawn below.</p>\n<table id=\"problem-table\"><tr><th class=\"l\">file</th><th>line</th><th "
         "class=\"l\">kind</th><th class=\"l\">reason</th></tr>\n";
    for (const auto& p : r.problems()) {
      h += "<tr>" + td("<code>" + escape(p.file()) + "</code>", true) +
           td(p.has_line() ? std::to_string(p.line()) : "") + td(p.error() ? "error" : "note", true) +
           td(escape(p.reason()), true) + "</tr>\n";
    }
    h += "</table></div>\n";
  }

  // Per-agent table.
  h += "<h2>Agents</h2>\n<div class=\"scroll\"><table id=\"agent-table\">\n<tr><th class=\"l\">agent</th><th "
       "class=\"l\">mode</th><th>frames</th>"
       "<th>ATE [m]</th><th>ATE SE(3) [m]</th><th>ATE Sim(3) [m]</th><th>scale error</th><th>RPE [m]</th>"
       "<th>landmarks (truth)</th><th>mean position error [m]</th><th>mean depth error [m]</th><th>scaled depth error "
       "[m]</th>"
       "<th>converged / created</th><th>median frames to converge</th><th>coop updates applied</th>"
       "<th>sent</th><th>received</th></tr>\n";
  for (const auto& a : r.agents()) {
    const std::string cls = a.mode() == "solo" ? " class=\"solo\"" : "";
    h += "<tr" + cls + ">" + td(escape(a.name()), true) + td(escape(a.role() == "robot" ? a.mode() : a.role()), true);
    h += td(a.has_frames() ? std::to_string(a.frames()) : "—");
    h += td(ate_cell(a, "none")) + td(ate_cell(a, "se3")) + td(ate_cell(a, "sim3"));
    const auto* s3 = ate(a, "sim3");
    h += td(s3 && s3->valid() ? num(s3->scale_error()) : "—");
    h += td(a.has_rpe() && a.rpe().valid() ? num(a.rpe().translation_m().rmse()) : "—");
    if (a.has_landmarks()) {
      const auto& l = a.landmarks();
      h += td(std::to_string(l.landmarks_in_map()) + " (" + std::to_string(l.map_with_truth()) + ")");
      h += td(stats_cell(l.position_error_m())) + td(stats_cell(l.depth_error_m())) +
           td(stats_cell(l.depth_error_scaled_m()));
      h += td(l.has_landmarks_created() ? std::to_string(l.converged()) + " / " + std::to_string(l.landmarks_created())
                                        : "—");
      h += td(l.frames_to_converge().count() ? num(l.frames_to_converge().median(), "%.0f") : "—");
    } else {
      for (int k = 0; k < 6; ++k) h += td("—");
    }
    std::string coop = a.has_updates_applied() ? std::to_string(a.updates_applied()) : "—";
    if (a.has_frames_with_coop_update()) coop += " (" + std::to_string(a.frames_with_coop_update()) + " frames)";
    h += td(a.role() == "robot" ? coop : "—");
    h += td(a.has_bytes_per_s_sent() ? rate(a.bytes_per_s_sent()) : "—") +
         td(a.has_bytes_per_s_received() ? rate(a.bytes_per_s_received()) : "—") + "</tr>\n";
  }
  h += "</table></div>\n<p class=\"meta\">ATE = RMSE of the position error over timestamp-associated poses; RPE over " +
       std::string(
           "segments of the RPE delta (see report.json rpe.delta/unit), Sim(3)-aligned. Depth errors along the "
           "birth ray at the end of the run; scaled = after the Sim(3) scale. Humans: ATE of the reported pose.") +
       "</p>\n";

  // Plots.
  for (const auto& p : page.plots) {
    h += "<figure>\n" + render_svg(p.options, p.series);
    if (!p.caption.empty()) h += "<figcaption>" + escape(p.caption) + "</figcaption>\n";
    h += "</figure>\n";
  }

  // Matches.
  h += "<h2>Cooperative matches</h2>\n";
  if (!r.has_matches()) {
    h += "<p>No matches evaluated (initializer/matches.csv absent).</p>\n";
  } else {
    std::set<std::string> statuses;
    for (const auto& [k, v] : r.matches().all().by_status()) statuses.insert(k);
    h += "<table id=\"match-table\"><tr><th "
         "class=\"l\">robot</th><th>rows</th><th>accepted</th><th>judged</th><th>correct</th>"
         "<th>possible</th><th>precision</th><th>recall</th>";
    for (const auto& s : statuses) h += "<th>" + escape(s) + "</th>";
    h += "</tr>\n";
    auto row = [&](const proto::MatchQuality& q, const std::string& name) {
      h += "<tr>" + td(name, true) + td(std::to_string(q.rows())) + td(std::to_string(q.accepted())) +
           td(std::to_string(q.judged())) + td(std::to_string(q.correct())) + td(std::to_string(q.possible())) +
           td(q.judged() ? num(q.precision(), "%.3f") : "—") + td(q.possible() ? num(q.recall(), "%.3f") : "—");
      for (const auto& s : statuses) {
        const auto it = q.by_status().find(s);
        h += td(it == q.by_status().end() ? "0" : std::to_string(it->second));
      }
      h += "</tr>\n";
    };
    for (const auto& q : r.matches().per_robot()) row(q, "robot-" + std::to_string(q.robot_id()));
    row(r.matches().all(), "all");
    const auto& a = r.matches().all();
    h += "</table>\n<p class=\"meta\">Correct: " +
         (a.criterion() == "pixel" ? "matched pixel within " + num(a.tolerance(), "%.1f") +
                                         " px of the true point projected with the human's true pose"
                                   : "triangulated point within " + num(a.tolerance(), "%.2f") +
                                         " m of the true point (3-D criterion: the human camera or its true pose was "
                                         "unavailable)") +
         ". Precision = correct / accepted with truth; recall = correct / rows where a correct match existed.</p>\n";
  }
  if (!page.match_png.empty()) {
    h += "<figure><img class=\"match\" alt=\"robot and human keyframes with the common region, search segments and "
         "matches\" src=\"data:image/png;base64," +
         base64(page.match_png) +
         "\"><figcaption>One robot keyframe (left) and the human keyframe (right): common region outline, search "
         "segments and matches (the drawing of <code>parallax match --draw</code>).</figcaption></figure>\n";
  }

  // Latency and bandwidth.
  h += "<h2>Latency and bandwidth</h2>\n<table id=\"network-table\"><tr><th class=\"l\">agent</th><th>latency median "
       "[ms]</th><th>p90</th><th>p99</th><th>max</th><th>frame time median [ms]</th><th>p99</th><th "
       "class=\"l\">topic</th>"
       "<th>sent</th><th>received</th></tr>\n";
  for (const auto& a : r.agents()) {
    const int n = std::max(1, a.bandwidth_size());
    for (int k = 0; k < n; ++k) {
      h += "<tr>";
      if (k == 0) {
        const std::string rs = " rowspan=\"" + std::to_string(n) + "\"";
        auto cell = [&](const std::string& s, bool left = false) {
          h += std::string("<td") + rs + (left ? " class=\"l\"" : "") + ">" + s + "</td>";
        };
        const auto& l = a.latency_ms();
        cell(escape(a.name()), true);
        cell(l.count() ? num(l.median(), "%.2f") : "—");
        cell(l.count() ? num(l.p90(), "%.2f") : "—");
        cell(l.count() ? num(l.p99(), "%.2f") : "—");
        cell(l.count() ? num(l.max(), "%.2f") : "—");
        const auto& f = a.frame_time_ms();
        cell(f.count() ? num(f.median(), "%.2f") : "—");
        cell(f.count() ? num(f.p99(), "%.2f") : "—");
      }
      if (a.bandwidth_size() > 0) {
        const auto& b = a.bandwidth(k);
        h += td(escape(b.topic()), true) + td(rate(b.bytes_per_s_sent())) + td(rate(b.bytes_per_s_received()));
      } else {
        h += td("—", true) + td("—") + td("—");
      }
      h += "</tr>\n";
    }
  }
  h += "</table>\n";

  h += R"(<h2>Definitions</h2>
<ul class="defs">
<li>Trajectories are TUM files (T_w_c); estimate and truth are associated by timestamp as evo does (closest stamp within 10 ms; one-to-one here).</li>
<li>Alignments: <i>none</i> (as estimated), <i>SE(3)</i> and <i>Sim(3)</i> (Umeyama on associated positions, evo <code>-a</code> / <code>-as</code>), <i>origin</i> (first poses coincide, evo <code>--align_origin</code>). Scale error = |s − 1| of the Sim(3) alignment.</li>
<li>Landmark uncertainty ellipses: 95 % region of the position covariance projected on the map plane (χ²₂ = 5.99).</li>
<li>Frames to converge: frames from a landmark's birth until its depth σ / depth falls below the EKF's threshold.</li>
<li>All definitions in full: <code>common/eval/README.md</code>.</li>
</ul>
<div id="report-status" data-ready="0" hidden></div>
<script>)";
  h += kScript;
  h += "</script>\n</body>\n</html>\n";
  return h;
}

}  // namespace parallax::report
