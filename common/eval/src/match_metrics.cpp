#include "parallax/eval/match_metrics.hpp"

#include <set>

namespace parallax::eval {

MatchFile read_matches_csv(const std::string& path) {
  const CsvTable t = CsvTable::read(path, {"robot_id", "keyframe_seq", "human_id", "human_seq", "feature_id", "status",
                                           "u2", "v2", "cost", "parallax_deg", "x", "y", "z", "gt_x", "gt_y", "gt_z"});
  auto c = [&](const char* name) { return *t.column(name); };
  const auto gu = t.column("gt_u2"), gv = t.column("gt_v2");
  MatchFile out;
  out.has_pixel_truth = gu && gv;
  out.rejected = t.rejected();
  for (std::size_t r = 0; r < t.rows(); ++r) {
    RowReader row(t, r);
    MatchRow m;
    m.robot_id = static_cast<AgentId>(row.integer(c("robot_id")));
    m.keyframe_seq = row.integer(c("keyframe_seq"));
    m.human_id = static_cast<AgentId>(row.integer(c("human_id")));
    m.human_seq = row.integer(c("human_seq"));
    m.feature_id = row.integer(c("feature_id"));
    m.status = row.str(c("status"));
    m.uv2 = {row.num(c("u2")), row.num(c("v2"))};
    m.cost = row.num(c("cost"));
    m.parallax_deg = row.num(c("parallax_deg"));
    m.p_w = {row.num(c("x")), row.num(c("y")), row.num(c("z"))};
    m.p_gt = {row.num(c("gt_x")), row.num(c("gt_y")), row.num(c("gt_z"))};
    if (out.has_pixel_truth) m.gt_uv2 = {row.num(*gu), row.num(*gv)};
    if (!row.ok()) {
      out.rejected.push_back({t.line(r), row.error()});
      continue;
    }
    if (m.status.empty()) {
      out.rejected.push_back({t.line(r), "column status: empty"});
      continue;
    }
    out.rows.push_back(m);
  }
  return out;
}

MatchCounts match_precision_recall(const MatchFile& file, const MatchCriterion& criterion, AgentId robot_id) {
  static const std::set<std::string> kSearched = {"initialized", "no_match", "ambiguous", "low_parallax",
                                                  "behind_camera"};
  MatchCounts m;
  const bool pixel = file.has_pixel_truth;
  m.criterion = pixel ? "pixel" : "3d";
  m.tolerance = pixel ? criterion.max_pixel_error : criterion.max_position_error_m;
  for (const auto& row : file.rows) {
    if (robot_id >= 0 && row.robot_id != robot_id) continue;
    ++m.rows;
    ++m.by_status[row.status];
    const bool accepted = row.status == "initialized";
    bool has_truth = false, correct = false;
    if (pixel) {
      has_truth = row.gt_uv2.allFinite();
      if (has_truth) ++m.possible;
      correct = accepted && has_truth && row.uv2.allFinite() && (row.uv2 - row.gt_uv2).norm() <= criterion.max_pixel_error;
    } else {
      has_truth = row.p_gt.allFinite();
      if (has_truth && kSearched.count(row.status)) ++m.possible;
      correct = accepted && has_truth && row.p_w.allFinite() &&
                (row.p_w - row.p_gt).norm() <= criterion.max_position_error_m;
    }
    if (accepted) {
      ++m.accepted;
      if (has_truth) ++m.judged;
    }
    if (correct) ++m.correct;
  }
  m.precision = m.judged > 0 ? static_cast<double>(m.correct) / static_cast<double>(m.judged) : 0.0;
  m.recall = m.possible > 0 ? static_cast<double>(m.correct) / static_cast<double>(m.possible) : 0.0;
  return m;
}

}  // namespace parallax::eval
