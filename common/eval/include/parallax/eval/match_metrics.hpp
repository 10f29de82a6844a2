#pragma once
/// Precision and recall of the cooperative initializer's matches (initializer/matches.csv).
///
/// Ground truth is joined in by `join_match_truth` (docs/run_folder.md): the true 3-D point of
/// each feature from robot-<id>/landmarks.csv (gt_x, gt_y, gt_z), and — when the second
/// camera's intrinsics and true pose at the keyframe are known — its true pixel in the second
/// image. (matches.csv may also carry gt_x,gt_y,gt_z and gt_u2,gt_v2 columns itself.)
///
/// A match is *accepted* when status = "initialized". Whether it is *correct*:
///  * pixel criterion (used when every row has a known true pixel or is known not to be
///    visible): ‖(u2, v2) − (gt_u2, gt_v2)‖ ≤ max_pixel_error (2 px). Visibility is geometric
///    (in front of the camera and inside the image); occlusion is not modelled;
///  * otherwise 3-D criterion: ‖(x, y, z) − (gt_x, gt_y, gt_z)‖ ≤ max_position_error_m. This is
///    weaker (triangulation noise grows with depth), hence the pixel criterion is preferred.
/// precision = correct / accepted-with-truth.
/// recall = correct / possible, where *possible* counts the rows for which a correct match
/// existed: pixel criterion — gt_u2, gt_v2 finite (the truth is visible in the second image);
/// 3-D criterion — rows with finite ground truth whose feature was searched (status
/// initialized, no_match, ambiguous, low_parallax or behind_camera). Rows with status
/// `anchor` (converged features sent for the view alignment only) count in by_status only.
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "parallax/eval/csv.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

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
  Vec3 p_gt = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  Vec2 gt_uv2 = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());  ///< nan: not visible / unknown
  bool corrupted = false;  ///< replaced by the initializer's fault injection (optional column)
};

struct MatchFile {
  std::vector<MatchRow> rows;
  bool has_pixel_truth = false;  ///< gt_uv2 is known for every row (nan = truth not visible)
  std::vector<RowProblem> rejected;
};
/// Required columns robot_id … z; optional gt_x,gt_y,gt_z, gt_u2,gt_v2 and corrupted (0/1).
MatchFile read_matches_csv(const std::string& path);

/// Ground truth to join into a match file.
struct MatchTruth {
  /// True 3-D point per (robot id, feature id): the landmark's birth point.
  std::map<std::pair<AgentId, FeatureId>, Vec3> points;
  /// True 3-D point of the feature's pixel in one keyframe (robot id, keyframe seq, feature
  /// id), robot-<id>/keyframe_truth.csv; preferred over `points` (a tracked patch can drift
  /// from its birth point).
  std::map<std::tuple<AgentId, long long, FeatureId>, Vec3> keyframe_points;
  /// True T_w_c of the second camera per (agent id, keyframe seq).
  std::map<std::pair<AgentId, KeyframeSeq>, geometry::SE3> second_poses;
  /// Intrinsics of each second camera.
  std::map<AgentId, geometry::CameraIntrinsics> second_cameras;
};

/// Fills p_gt from truth.points (where the file had none) and gt_uv2 by projecting p_gt with
/// the second camera's true pose and intrinsics (nan when behind it or outside the image).
/// has_pixel_truth becomes true when every row with a known point also had its camera and
/// pose. Returns the number of rows whose truth could not be joined, with why (first few).
struct JoinReport {
  std::size_t missing_point = 0;
  std::size_t missing_pose = 0;
  std::size_t missing_camera = 0;
};
JoinReport join_match_truth(MatchFile& file, const MatchTruth& truth);

struct MatchCriterion {
  double max_pixel_error = 2.0;
  double max_position_error_m = 0.10;
};

struct MatchCounts {
  std::string criterion;   ///< "pixel" or "3d"
  double tolerance = 0.0;  ///< px or m
  std::size_t rows = 0;
  std::size_t accepted = 0;
  std::size_t judged = 0;  ///< accepted rows with ground truth
  std::size_t correct = 0;
  std::size_t possible = 0;
  double precision = 0.0;     ///< correct / judged (0 if none)
  double recall = 0.0;        ///< correct / possible (0 if none)
  std::size_t corrupted = 0;  ///< rows fault injection replaced: not the matcher's, left out of the above
  std::map<std::string, std::size_t> by_status;
};

/// Over all rows, or only those of `robot_id` when it is ≥ 0.
MatchCounts match_precision_recall(const MatchFile& file, const MatchCriterion& criterion = {}, AgentId robot_id = -1);

}  // namespace parallax::eval
