#pragma once
/// Did cooperation help a robot? The comparison of a cooperative run and its solo twin on the
/// same frames (docs/method.md, "Cooperation that never hurts"; common/eval/README.md). A
/// landmark of one run and one of the other are the same landmark when they were born in the
/// same frame at the same pixel (eval::paired_depth_errors); only such pairs are compared.
///  * depth error at fixed ages: mean |d − d_gt| of the pairs alive at that age in both runs
///    (convergence.csv);
///  * on the final map: the pairs alive at the end of both runs (landmarks.csv, deleted_frame
///    nan), latest depth;
///  * frames until a landmark's depth σ falls below 5 % of its depth: per run, the median over
///    the pairs (+∞ for a landmark that never gets there within its recorded history; the
///    median is +∞ when more than half never do);
///  * the fraction of the cooperative run's landmarks that received a cooperative update, and
///    of those, the fraction whose update was reverted by the probation.
#include <limits>
#include <vector>

#include "parallax/eval/map_metrics.hpp"

namespace parallax::eval {

struct AgeDepthError {
  int age = 0;
  std::size_t pairs = 0;
  double coop_m = std::numeric_limits<double>::quiet_NaN();
  double solo_m = std::numeric_limits<double>::quiet_NaN();
};

struct CooperationComparison {
  PairedDepthErrors all;                                                  ///< latest depth of every pair
  std::vector<AgeDepthError> at_age;                                      ///< one per requested age
  PairedDepthErrors final_map;                                            ///< pairs alive at the end of both runs
  double coop_frames_to_5pct = std::numeric_limits<double>::quiet_NaN();  ///< median over pairs
  double solo_frames_to_5pct = std::numeric_limits<double>::quiet_NaN();
  std::size_t coop_landmarks = 0;        ///< created by the cooperative run
  std::size_t with_coop_update = 0;      ///< … with a cooperative update (coop_frame finite)
  std::size_t with_reverted_update = 0;  ///< … whose update was reverted (coop_reverts > 0)
};

CooperationComparison compare_cooperation(const std::vector<LandmarkRecord>& coop,
                                          const std::vector<ConvergenceSample>& coop_convergence,
                                          const std::vector<LandmarkRecord>& solo,
                                          const std::vector<ConvergenceSample>& solo_convergence,
                                          const std::vector<int>& ages = {5, 10, 20, 40});

}  // namespace parallax::eval
