#pragma once
/// The life of every landmark a filter created, for evaluation (landmarks.csv,
/// convergence.csv, docs/run_folder.md): an observer of MonoSlam that reads its events and
/// state after each frame (and after cooperative updates), so the filter itself keeps no
/// bookkeeping. Depth is measured along the birth ray from the birth anchor (the camera centre
/// when the feature was created).
#include <optional>
#include <vector>

#include "parallax/slam/mono_slam.hpp"

namespace parallax::slam {

struct LandmarkRecord {
  FeatureId id = 0;
  bool known = false;  ///< a starting-target point
  std::int64_t birth_frame = 0;
  Vec2 birth_uv = Vec2::Zero();
  Vec3 anchor_w = Vec3::Zero();  ///< camera centre at birth (estimate)
  Vec3 ray_w = Vec3::UnitZ();    ///< unit birth ray (estimate)
  std::int64_t deleted_frame = -1;
  std::int64_t converged_frame = -1;
  std::int64_t coop_frame = -1;  ///< first cooperative update
  int coop_updates = 0;
  int coop_reverts = 0;  ///< cooperative updates whose probation failed
  double depth = 0.0;    ///< latest depth along the birth ray from the anchor
  double depth_sigma = 0.0;
  std::optional<double> gt_depth;  ///< exact depth along the birth ray, when known
  /// (depth, depth σ) for the first history_frames frames of life (index = age).
  std::vector<std::pair<double, double>> history;
};

class LandmarkLedger {
 public:
  explicit LandmarkLedger(double converged_sigma_ratio, int history_frames = 100)
      : converged_ratio_(converged_sigma_ratio), history_frames_(history_frames) {}

  /// After every accepted MonoSlam::process_frame: births, deletions and cooperative events,
  /// then the depth and σ of every feature in the state (and its history entry).
  void on_frame(const MonoSlam& slam);
  /// After MonoSlam::apply_cooperative (and before writing the files at the end of a run):
  /// the cooperative events not seen yet, and the depths they changed.
  void on_cooperative(const MonoSlam& slam);
  /// The exact depth along the birth ray of a landmark (ground truth, evaluation only).
  void set_ground_truth_depth(FeatureId id, double depth);

  const std::vector<LandmarkRecord>& records() const { return records_; }  ///< indexed by id

 private:
  void take(const SlamEvents& events, std::int64_t frame, const State* state);
  void refresh(const MonoSlam& slam, bool history);

  double converged_ratio_;
  int history_frames_;
  std::vector<LandmarkRecord> records_;
  std::uint64_t last_coop_seq_ = 0;
};

}  // namespace parallax::slam
