#pragma once
/// Precision and recall of the cooperative initializer's matches (initializer/matches.csv).
///
/// A match is *accepted* when status = "initialized". Whether it is *correct*:
///  * pixel criterion (used when matches.csv has the `gt_u2,gt_v2` columns: the true 3-D
///    point projected with the second camera's true pose): ‖(u2, v2) − (gt_u2, gt_v2)‖ ≤
///    max_pixel_error (2 px);
///  * otherwise 3-D criterion: ‖(x, y, z) − (gt_x, gt_y, gt_z)‖ ≤ max_position_error_m. This is
///    weaker (triangulation noise grows with depth), hence the pixel criterion is preferred.
/// precision = correct / accepted-with-truth.
/// recall = correct / possible, where *possible* counts the rows for which a correct match
/// existed: pixel criterion — gt_u2, gt_v2 finite (the truth is visible in the second image);
/// 3-D criterion — rows with finite ground truth whose feature was searched (status
/// initialized, no_match, ambiguous, low_parallax or behind_camera).
#include <map>
#include <limits>
#include <string>
#include <vector>

#include "parallax/eval/csv.hpp"
#include "parallax/geometry/types.hpp"

namespace parallax::eval {

struct MatchRow {
  AgentId robot_id = 0;
  long long keyframe_seq = 0;
  AgentId human_id = 0;
  long long human_seq = 0;
  FeatureId feature_id = 0;
  std::string status;
  Vec2 uv2 = Vec2::Zero();
  double cost = 0.0;
  double parallax_deg = 0.0;
  Vec3 p_w = Vec3::Zero();
  Vec3 p_gt = Vec3::Zero();
  Vec2 gt_uv2 = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());  ///< nan if absent
};

struct MatchFile {
  std::vector<MatchRow> rows;
  bool has_pixel_truth = false;  ///< gt_u2, gt_v2 columns present
  std::vector<RowProblem> rejected;
};
MatchFile read_matches_csv(const std::string& path);

struct MatchCriterion {
  double max_pixel_error = 2.0;
  double max_position_error_m = 0.10;
};

struct MatchCounts {
  std::string criterion;  ///< "pixel" or "3d"
  double tolerance = 0.0; ///< px or m
  std::size_t rows = 0;
  std::size_t accepted = 0;
  std::size_t judged = 0;    ///< accepted rows with ground truth
  std::size_t correct = 0;
  std::size_t possible = 0;
  double precision = 0.0;    ///< correct / judged (0 if none)
  double recall = 0.0;       ///< correct / possible (0 if none)
  std::map<std::string, std::size_t> by_status;
};

/// Over all rows, or only those of `robot_id` when it is ≥ 0.
MatchCounts match_precision_recall(const MatchFile& file, const MatchCriterion& criterion = {}, AgentId robot_id = -1);

}  // namespace parallax::eval
