#include "parallax/eval/match_metrics.hpp"

#include <limits>
#include <set>

namespace parallax::eval {

MatchFile read_matches_csv(const std::string& path) {
  const CsvTable t = CsvTable::read(path, {"robot_id", "keyframe_seq", "human_id", "human_seq", "feature_id", "status",
                                           "u2", "v2", "cost", "parallax_deg", "x", "y", "z"});
  auto c = [&](const char* name) { return *t.column(name); };
  const auto gu = t.column("gt_u2"), gv = t.column("gt_v2");
  const auto gx = t.column("gt_x"), gy = t.column("gt_y"), gz = t.column("gt_z");
  const auto corrupted = t.column("corrupted");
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
    m.p_gt = {row.num_or_nan(gx), row.num_or_nan(gy), row.num_or_nan(gz)};
    if (out.has_pixel_truth) m.gt_uv2 = {row.num(*gu), row.num(*gv)};
    if (corrupted) m.corrupted = row.integer(*corrupted) != 0;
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

JoinReport join_match_truth(MatchFile& file, const MatchTruth& truth) {
  JoinReport rep;
  std::map<AgentId, geometry::Camera> cameras;
  for (const auto& [id, k] : truth.second_cameras) cameras.emplace(id, geometry::Camera(k));
  bool all_pixels = true;
  for (auto& row : file.rows) {
    if (!row.p_gt.allFinite()) {
      const auto kt = truth.keyframe_points.find({row.robot_id, row.keyframe_seq, row.feature_id});
      if (kt != truth.keyframe_points.end()) {
        row.p_gt = kt->second;
      } else if (const auto it = truth.points.find({row.robot_id, row.feature_id}); it != truth.points.end()) {
        row.p_gt = it->second;
      }
    }
    if (!row.p_gt.allFinite()) {
      ++rep.missing_point;
      continue;
    }
    if (file.has_pixel_truth) continue;  // the file carried its own gt_u2, gt_v2
    if (row.human_id < 0) {              // no second view was tried for this feature: nothing to match
      row.gt_uv2 = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    const auto pose = truth.second_poses.find({row.human_id, row.human_seq});
    const auto cam = cameras.find(row.human_id);
    if (pose == truth.second_poses.end()) ++rep.missing_pose;
    if (cam == cameras.end()) ++rep.missing_camera;
    if (pose == truth.second_poses.end() || cam == cameras.end()) {
      all_pixels = false;
      continue;
    }
    Vec2 uv;
    const Vec3 p_c = pose->second.inverse() * row.p_gt;
    if (cam->second.project(p_c, uv) && cam->second.in_image(uv)) {
      row.gt_uv2 = uv;
    } else {
      row.gt_uv2 = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  if (!file.has_pixel_truth) file.has_pixel_truth = all_pixels && !file.rows.empty();
  return rep;
}

MatchCounts match_precision_recall(const MatchFile& file, const MatchCriterion& criterion, AgentId robot_id) {
  static const std::set<std::string> kSearched = {"initialized",  "no_match",      "ambiguous",
                                                  "low_parallax", "behind_camera", "unverified"};
  MatchCounts m;
  const bool pixel = file.has_pixel_truth;
  m.criterion = pixel ? "pixel" : "3d";
  m.tolerance = pixel ? criterion.max_pixel_error : criterion.max_position_error_m;
  for (const auto& row : file.rows) {
    if (robot_id >= 0 && row.robot_id != robot_id) continue;
    ++m.by_status[row.status];
    // Anchors are converged map features sent for the view alignment, not candidates to
    // initialize: counted by status only.
    if (row.status == "anchor") continue;
    if (row.corrupted) {
      ++m.corrupted;
      continue;
    }
    ++m.rows;
    const bool accepted = row.status == "initialized";
    bool has_truth = false, correct = false;
    if (pixel) {
      has_truth = row.gt_uv2.allFinite();
      if (has_truth) ++m.possible;
      correct =
          accepted && has_truth && row.uv2.allFinite() && (row.uv2 - row.gt_uv2).norm() <= criterion.max_pixel_error;
    } else {
      has_truth = row.p_gt.allFinite();
      if (has_truth && kSearched.count(row.status)) ++m.possible;
      correct =
          accepted && has_truth && row.p_w.allFinite() && (row.p_w - row.p_gt).norm() <= criterion.max_position_error_m;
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
