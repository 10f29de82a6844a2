#pragma once
/// Landmark accuracy and depth-uncertainty convergence, from a SLAM output folder's
/// map.csv, landmarks.csv and convergence.csv (formats in docs/run_folder.md).
///
///  * Position error: ‖p − p_gt‖ for map landmarks with ground truth, raw (in the frame the
///    robot estimated) and after the trajectory's alignment S (p ↦ S(p), alignment.hpp).
///  * Depth error along the birth ray: |d − d_gt| (raw) and |s·d − d_gt| (scale-corrected
///    with the Sim(3) scale s of the trajectory, which is what a monocular robot without
///    cooperation can be fairly judged on), and the relative error |d − d_gt| / d_gt.
///  * Convergence: frames_to_converge (nan = never) over created landmarks; the curve gives,
///    for each age (frames since birth), the median depth σ, the median |depth error| and
///    the number of landmarks still alive at that age.
#include <limits>
#include <string>
#include <vector>

#include "parallax/eval/alignment.hpp"
#include "parallax/eval/csv.hpp"
#include "parallax/eval/stats.hpp"
#include "parallax/geometry/types.hpp"

namespace parallax::eval {

struct MapLandmark {
  FeatureId id = 0;
  Vec3 p_w = Vec3::Zero();
  Mat3 cov = Mat3::Zero();
  std::string parametrization;
  long long birth_frame = 0;
  long long coop_updates = 0;
  Vec3 p_gt = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());  ///< nan: unknown
};

struct MapFile {
  std::vector<MapLandmark> landmarks;
  std::vector<RowProblem> rejected;
};
/// map.csv; ConfigError if missing or a column is absent; bad rows rejected with reasons
/// (non-numbers, non-finite position, covariance not symmetric positive semi-definite).
MapFile read_map_csv(const std::string& path);

struct LandmarkRecord {
  FeatureId id = 0;
  long long birth_frame = 0;
  double birth_u = 0.0, birth_v = 0.0;
  double deleted_frame = 0.0;       ///< nan while alive
  double frames_to_converge = 0.0;  ///< nan if never
  double coop_frame = 0.0;          ///< nan if no cooperative update was applied
  long long coop_reverts = 0;       ///< cooperative updates reverted by the probation (optional column)
  double depth = 0.0, depth_sigma = 0.0, gt_depth = 0.0;
  Vec3 p_gt = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());  ///< optional gt_x,gt_y,gt_z columns
};

struct LandmarkFile {
  std::vector<LandmarkRecord> landmarks;
  std::vector<RowProblem> rejected;
};
LandmarkFile read_landmarks_csv(const std::string& path);

struct ConvergenceSample {
  FeatureId id = 0;
  int age = 0;
  double depth_sigma = 0.0;
  double depth_error = 0.0;  ///< estimate − truth (sign ignored here)
};

struct ConvergenceFile {
  std::vector<ConvergenceSample> samples;
  std::vector<RowProblem> rejected;
};
ConvergenceFile read_convergence_csv(const std::string& path);

struct PositionErrors {
  std::size_t landmarks = 0;   ///< in the map
  std::size_t with_truth = 0;  ///< with finite gt_*
  Stats raw_m;                 ///< ‖p − p_gt‖
  Stats aligned_m;             ///< ‖S(p) − p_gt‖
};
PositionErrors landmark_position_errors(const std::vector<MapLandmark>& map, const Sim3& alignment);

struct DepthErrors {
  std::size_t created = 0;     ///< rows in landmarks.csv
  std::size_t with_truth = 0;  ///< finite depth and gt_depth
  Stats abs_m;                 ///< |d − d_gt|
  Stats scaled_abs_m;          ///< |s·d − d_gt|
  Stats relative;              ///< |d − d_gt| / d_gt
  std::size_t converged = 0;   ///< finite frames_to_converge
  Stats frames_to_converge;
  std::size_t with_coop = 0;      ///< finite coop_frame
  Stats frames_to_converge_coop;  ///< frames_to_converge of landmarks with a coop update
};
DepthErrors landmark_depth_errors(const std::vector<LandmarkRecord>& landmarks, double scale);

/// The paired comparison of two runs of one robot on the same frames (cooperative and solo):
/// a landmark of run a and one of run b are the same landmark when they were born in the
/// same frame at the same pixel (to 0.001 px; the twins detect the same corners until their
/// estimates diverge, and landmarks.csv writes both with the same digits). Each landmark
/// pairs at most once; only pairs with a finite depth and ground truth in both runs count.
/// The means over the pairs compare like with like, which the means over all landmarks
/// (different sets once the runs diverge) do not.
struct PairedDepthErrors {
  std::size_t pairs = 0;
  double a_mean_m = std::numeric_limits<double>::quiet_NaN();  ///< mean |d − d_gt| of run a's landmarks in pairs
  double b_mean_m = std::numeric_limits<double>::quiet_NaN();
};
PairedDepthErrors paired_depth_errors(const std::vector<LandmarkRecord>& a, const std::vector<LandmarkRecord>& b);

struct ConvergenceCurve {
  std::vector<int> age;
  std::vector<double> median_sigma;
  std::vector<double> median_abs_error;
  std::vector<std::size_t> count;
};
/// One point per age with at least `min_count` finite samples, ascending age.
ConvergenceCurve convergence_curve(const std::vector<ConvergenceSample>& samples, std::size_t min_count = 1);

}  // namespace parallax::eval
