#pragma once
/// Options of the inverse-depth EKF. Defaults follow Civera's EKF monoSLAM code (per-frame
/// noise at 30 Hz) where it has one; every field is configurable from proto text
/// (idl/ekf.proto, common/config/ekf ekf_config.hpp; tests/config checks the schema's defaults
/// against these).
#include <cstdint>
#include <string>

namespace parallax::ekf {

struct EkfOptions {
  // --- motion model (constant velocity) -----------------------------------------------------
  /// Std of the linear / angular velocity change per frame, in m/frame² and rad/frame² at the
  /// nominal frame rate (Civera: 0.007). In SI: σ_a = sigma_a_per_frame · frame_rate_hz².
  double sigma_a_per_frame = 0.007;
  double sigma_alpha_per_frame = 0.007;
  double frame_rate_hz = 30.0;
  /// Initial std of v (m/s) and ω (rad/s): Civera's 0.025 per frame at 30 Hz.
  double init_sigma_v = 0.75;
  double init_sigma_w = 0.75;

  // --- measurements -------------------------------------------------------------------------
  double pixel_sigma = 1.0;  ///< measurement noise (px)
  int patch_size = 11;       ///< odd
  double ncc_threshold = 0.8;
  double search_chi2 = 5.99;        ///< active-search gate (95 %, 2 dof)
  int max_search_half_extent = 40;  ///< px; clips very large ellipses
  bool warp_patches = true;         ///< predict the patch appearance (plane ⟂ the init ray)

  // --- 1-point RANSAC (Civera et al. JFR 2010) ----------------------------------------------
  double ransac_p = 0.99;
  double ransac_threshold_px = 1.5;  ///< low-innovation inlier threshold ≈ pixel noise
  int ransac_max_hypotheses = 1000;
  double rescue_chi2 = 5.99;  ///< high-innovation inlier rescue gate
  std::uint64_t seed = 1;     ///< RANSAC random generator

  // --- map management -----------------------------------------------------------------------
  int min_features_in_view = 25;
  /// Cap on the features in the state (0: none). Beyond it, the features not seen for the
  /// longest time are removed (bounded cost per frame; known target points are kept).
  int max_features_in_state = 100;
  int max_new_per_frame = 25;
  int delete_min_predicted = 5;  ///< delete a feature found in < delete_min_ratio of > N searches
  double delete_min_ratio = 0.5;
  double corner_quality = 0.01;
  /// New corners are searched in the emptiest cells of a corner_grid × corner_grid grid
  /// (1: the whole image at once), at most 2 per cell per frame. Spreading the features over
  /// the image is what holds the scale without a target: office.pbtxt, 5 seeds, Sim(3) RMSE
  /// 1.6–3.9 % with 1 cell, 0.13–0.25 % with 2×2, 0.13–0.29 % with 3×3, 0.18–0.35 % with 4×4;
  /// with the known target 0.08–0.13 % (1 cell) and 0.02–0.12 % (3×3). README "EKF".
  int corner_grid = 3;
  /// Absolute corner strength for a new feature: min eigenvalue of the patch's mean structure
  /// tensor, (gray levels/px)² (image noise σ = 2 gives ≈ 2; textured corners give hundreds).
  double min_corner_eigen = 25.0;
  double corner_min_distance = 12.0;
  int image_border = 12;  ///< px kept free at the image edge for new features

  // --- initialisation -----------------------------------------------------------------------
  /// Undelayed inverse depth: ρ0 and σ_ρ (1/m). Civera's code: 1, 1. For indoor scenes
  /// 1–6 m we use ρ0 = 0.5, σ_ρ = 0.5 (2 m; 95 % interval depth ∈ [0.5 m, ∞) for ρ ≤ 2):
  /// tests/ekf (office.pbtxt) gives 0.02–0.12 % RMSE with it and the known target. Without a
  /// target this prior (with the velocity prior) sets the scale in the first frames: the
  /// whole-run Sim(3) scale is 0.81–0.98 on seeds 1–5, RMSE 0.13–0.29 % (README "EKF").
  double init_rho = 0.5;
  double init_sigma_rho = 0.5;
  double linearity_threshold = 0.1;  ///< convert inverse depth → XYZ when L < this
  double known_point_sigma = 1e-4;   ///< m, known starting target points

  // --- bookkeeping / cooperative ------------------------------------------------------------
  double converged_sigma_ratio = 0.1;  ///< depth σ/depth under this: converged
  double keyframe_sigma_ratio = 0.1;   ///< keyframes carry features with σ_ρ/ρ above this
  /// At most this many Gauss-Newton iterations of a cooperative update (it stops when
  /// converged): a fresh far feature's ρ moves by a factor of ~8 and needs up to ~10.
  int coop_iterations = 20;
  double coop_gate_chi2 = 5.99;
  /// Probation of a cooperative update (docs/method.md, "Cooperation that never hurts"): a
  /// feature's cooperative depth is a hypothesis until the robot's own frames can judge it.
  /// Every frame in which the feature is searched, the update's delayed χ²
  /// (ekf::second_view_delayed_chi2: the measurement against the feature's estimate without
  /// it) is tested against coop_probation_chi2 (χ²(2) at 99.9 %), and the frames in which the
  /// robot's own measurement does not agree are counted (not found in the now narrow search
  /// ellipse, or rejected by RANSAC and the χ² rescue). The update is reverted — its
  /// information removed (StateHelper::remove_feature_measurement), the feature goes on on its
  /// own evidence — when the χ² fails, or when coop_probation_misses frames (and more than a
  /// third of those searched) disagreed. It is confirmed once the robot alone predicts the
  /// measurement within coop_probation_teeth times its noise (the test has teeth) and passes
  /// it, and at the latest after coop_probation_frames searched frames (0: no probation).
  int coop_probation_frames = 300;
  int coop_probation_misses = 3;
  double coop_probation_chi2 = 13.82;
  double coop_probation_teeth = 3.0;
  /// A feature reverted this many times gets no more cooperative updates.
  int coop_max_reverts = 1;
  /// When > 0, a cooperative update is applied only where it tells the robot much more than
  /// it knows: the robot's own prediction of the measurement must be at least this many times
  /// as uncertain as the measurement (√(trace(H P Hᵀ) / trace(R))). Off by default: 2.0 gave
  /// no scenario a better map and cost the corridor a third of its updates (docs/results.md).
  double coop_min_gain = 0.0;

  /// Empty when valid; else one sentence naming the field.
  std::string validate() const;
};

}  // namespace parallax::ekf
