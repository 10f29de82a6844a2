#pragma once
/// Absolute trajectory error (ATE), relative pose error (RPE) and scale error, as evo's
/// `evo_ape tum` / `evo_rpe tum` compute them (translation part in metres, rotation angle in
/// degrees), on timestamp-associated pose pairs (see trajectory.hpp).
///
/// ATE_i = ‖p_gt,i − S(p_est,i)‖ with S the chosen alignment (alignment.hpp); the rotation
/// error is the angle of R_gt,iᵀ·R·R_est,i. Statistics over all associated pairs.
/// Scale error = |s − 1| with s from the Sim(3) alignment (0 for the others).
///
/// RPE over pairs (i, j): E = (Q_i⁻¹Q_j)⁻¹ (P_i⁻¹P_j) with Q the ground truth and P the aligned
/// estimate (Sturm et al., IROS 2012 "A benchmark for the evaluation of RGB-D SLAM systems",
/// evo `RPE.rpe_base`); translation error ‖trans(E)‖, rotation error angle(rot(E)).
/// Pairs are consecutive, non-overlapping: with a delta in frames (i, i+Δ), (i+Δ, i+2Δ) …
/// (evo's default); with a delta in metres, starting at pair index 0, j is the first index
/// whose ground-truth path length from i reaches Δ, and the next pair starts at j.
/// Differences from evo: evo measures the path on the estimate (unless
/// `--pairs_from_reference`) and its first metre-segment starts where the path first
/// reaches Δ; here the path is always measured on the ground truth (independent of the
/// estimate's scale) and the first segment starts at the first pose.
/// The estimate is aligned before RPE (evo does so when `-a`/`-as` is given); with Sim(3)
/// alignment the relative translations are scale-corrected.
#include <string>
#include <vector>

#include "parallax/eval/alignment.hpp"
#include "parallax/eval/stats.hpp"
#include "parallax/eval/trajectory.hpp"

namespace parallax::eval {

struct AteOptions {
  Alignment alignment = Alignment::kSim3;
  AssociationOptions association;
  int n_to_align = -1;  ///< align on the first n pairs only (evo --n_to_align); -1: all
};

struct AteResult {
  bool valid = false;
  std::string reason;  ///< why not valid ("no associated poses", "alignment degenerate", …)
  Alignment alignment = Alignment::kNone;
  Sim3 transform;  ///< S applied to the estimate
  std::size_t pairs = 0;
  Stats translation_m;
  Stats rotation_deg;
  double scale_error = 0.0;  ///< |s − 1|
  // Per associated pair, in time order (for plots).
  std::vector<double> t_s;      ///< ground-truth stamp, seconds
  std::vector<double> error_m;  ///< translation error
  std::vector<Vec3> gt_positions;
  std::vector<Vec3> est_aligned;  ///< S(p_est)
};

AteResult compute_ate(const Trajectory& gt, const Trajectory& est, const AteOptions& options = {});

enum class DeltaUnit { kFrames, kMetres };

struct RpeOptions {
  double delta = 1.0;
  DeltaUnit unit = DeltaUnit::kFrames;
  Alignment alignment = Alignment::kSim3;
  AssociationOptions association;
};

struct RpeResult {
  bool valid = false;
  std::string reason;
  std::size_t pairs = 0;  ///< number of (i, j) segments
  Stats translation_m;
  Stats rotation_deg;
};

RpeResult compute_rpe(const Trajectory& gt, const Trajectory& est, const RpeOptions& options = {});

}  // namespace parallax::eval
