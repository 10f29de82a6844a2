#pragma once
/// Every operation on the EKF covariance (after OpenVINS StateHelper). The state's P is touched
/// only here.
///
///  * predict: x_c ← f(x_c, Δt); P_cc ← F P_cc Fᵀ + Q; P_cf ← F P_cf (feature rows untouched, no
///    dense F P Fᵀ over the whole state).
///  * update (m stacked 2-D measurements, H sparse: camera pose columns + the measured feature's
///    columns): PHᵀ and S = H P Hᵀ + R are formed block-wise in O(n m); S = L Lᵀ (LLT, never
///    inverted); x ← x + PHᵀ S⁻¹ ν; P ← P − M Mᵀ with M = PHᵀ L⁻ᵀ (symmetric rank-m update,
///    lower triangle, ≈ n² m / 2 multiply-adds). The quaternion is renormalised afterwards with its
///    Jacobian applied to the q rows/columns.
///  * add: undelayed inverse depth (Civera T-RO 2008 §IV): y = g(r, q, uv, ρ0),
///    P_yy = G_x P_xx G_xᵀ + G_uv σ²_px G_uvᵀ + σ²_ρ e₆e₆ᵀ, P_yx = G_x P_x·; or a known XYZ point.
///  * delete: drop the feature's rows and columns (marginalisation of a Gaussian).
///  * convert: inverse depth → XYZ, P' = J P Jᵀ on the feature's rows/columns.
#include <functional>

#include "parallax/ekf/state.hpp"

namespace parallax::ekf {

class StateHelper {
 public:
  static void predict(State& s, double dt, double sigma_a, double sigma_alpha);

  /// Joint EKF update with stacked measurements. Returns false (state unchanged) if an input is
  /// non-finite or S is not positive definite.
  static bool update(State& s, const std::vector<FeatureMeasurement>& z);

  /// Innovation covariance S = H P Hᵀ + R of one measurement (O(1) in the state size).
  static Mat2 innovation_covariance(const State& s, const FeatureMeasurement& z);

  /// Mean correction δx = PHᵀ S⁻¹ ν of a single measurement (covariance not changed): the
  /// hypothesis step of 1-point RANSAC. Returns false if S is not positive definite.
  static bool single_mean_correction(const State& s, const FeatureMeasurement& z, Eigen::VectorXd& dx);

  /// Apply a mean correction to x (quaternion renormalised, covariance untouched): used to
  /// evaluate hypotheses on a copy of the mean.
  static Eigen::VectorXd corrected_mean(const State& s, const Eigen::VectorXd& dx);

  /// Undelayed inverse-depth initialisation from pixel uv. Returns the new feature index or -1.
  static int add_inverse_depth(State& s, const geometry::Camera& cam, FeatureId id, const Vec2& uv, double rho0,
                               double sigma_rho, double sigma_px);
  /// A feature with known world position and covariance (uncorrelated with the rest).
  static int add_xyz(State& s, FeatureId id, const Vec3& p_w, const Mat3& cov);

  static void remove(State& s, int feature);
  /// Replaces a feature's mean and covariance block (same parametrisation and size) and drops
  /// its correlations with the rest of the state: block-diagonal, so P stays positive
  /// semi-definite, and conservative (nothing else is claimed to be known through it). For a
  /// revert that cannot be done by removing a measurement. false (unchanged) on a size
  /// mismatch or non-finite input.
  static bool reset_feature(State& s, int feature, const Eigen::VectorXd& y, const Eigen::MatrixXd& P_yy);
  /// Same with the parametrisation given (the feature's block is replaced by one of that
  /// parametrisation's size, moved to the end of the state; its id is kept). Returns the
  /// feature's new index, or -1 (unchanged) for a size mismatch or non-finite input.
  static int reset_feature(State& s, int feature, FeatureParametrization param, const Eigen::VectorXd& y,
                           const Eigen::MatrixXd& P_yy);
  static void convert_to_xyz(State& s, int feature);

  /// Iterated EKF update of one feature with a measurement that depends only on that feature
  /// (e.g. its projection into a second camera of known pose). model(y, h, H_y) evaluates the
  /// prediction and ∂h/∂y (2×size) at y and returns false if not projectable. Gauss–Newton:
  ///   y_{i+1} = ŷ + K_i (z − h(y_i) − H_i (ŷ − y_i)),  K_i = P_·y H_iᵀ (H_i P_yy H_iᵀ + R)⁻¹,
  /// applied to the whole state through the feature's cross-covariances; P updated with the last
  /// linearisation. The χ² gate is tested at the converged linearisation: ν_iᵀ S_i⁻¹ ν_i with
  /// ν_i = z − h(y_i) − H_i(ŷ − y_i).
  struct IteratedResult {
    bool applied = false;
    bool gated_out = false;
    double chi2 = 0.0;
    int iterations = 0;
    /// The linearisation point of the update that was applied (the last iterate before the
    /// final estimate): z ≈ h(y_lin) + H (y − y_lin) is the linear measurement fused.
    Eigen::VectorXd y_lin;
    bool refused_before_commit = false;  ///< `before_commit` said no: the state is unchanged
  };
  using FeatureModel =
      std::function<bool(const Eigen::VectorXd& y, Vec2& h, Eigen::Matrix<double, 2, Eigen::Dynamic>& H_y)>;
  /// A nuisance block of the state (see add_nuisance) the measurement also depends on,
  /// linearly: z = h(y) + J n + noise(R).
  struct Nuisance {
    int offset = -1;
    Eigen::Matrix<double, 2, Eigen::Dynamic> J;
  };
  /// `before_commit` (optional) is called with y_lin after the gate and before the state is
  /// touched; false leaves the state unchanged (a caller that must be able to take the update
  /// back checks here that it can). With `nuisance`, S, the gain and the update include its
  /// block and cross-covariances.
  static IteratedResult iterated_feature_update(
      State& s, int feature, const FeatureModel& model, const Vec2& z, const Mat2& R, int max_iterations,
      double gate_chi2, const std::function<bool(const Eigen::VectorXd& y_lin)>& before_commit = {},
      const Nuisance* nuisance = nullptr);

  /// Appends a view block n ~ N(0, P_nn) (6×6), uncorrelated with the state, at the end of
  /// the state; returns its index in views(), or -1 (unchanged) if the key is taken or P_nn is
  /// not a finite 6×6 matrix. Measurements that share an error (the pose error of one second
  /// view) are fused through it one by one (iterated_feature_update with a Nuisance), which
  /// equals fusing them jointly with their full covariance; while it is in the state each of
  /// them can be taken back exactly, with what it told about n and, through n, about the others
  /// (remove_feature_measurement with the same Nuisance).
  static int add_view(State& s, std::uint64_t key, const Mat6& P_nn);
  /// The same with the block's prior n ~ N(n0, P_nn): e.g. the measurements linearised at one
  /// pose and an independent report of it at n0 from there.
  static int add_view(State& s, std::uint64_t key, const Vec6& n0, const Mat6& P_nn);
  /// Marginalises view block v out (drops its rows and columns): the correlations it gave the
  /// features stay.
  static void remove_view(State& s, int v);

  /// Removes the information of such a measurement again (a revert): the EKF update with −R,
  /// with the given Jacobian H_y (2×size of the feature's block) and innovation ν = z − h(ŷ):
  ///     S = H P_yy Hᵀ − R (negative definite while the measurement's information is in the
  ///     state), x ← x + P H_yᵀ S⁻¹ ν, P ← P − P H_yᵀ S⁻¹ H_y P (P grows).
  /// For a linear measurement of a static feature this exactly undoes its update, whatever was
  /// fused since: the measurement's factor involves only the feature, which prediction never
  /// touches. Returns false (state unchanged) if −S is not positive definite or the model fails.
  /// With `nuisance`, the measurement is z = h(y) + J n + noise(R) (n its block): S, the gain and
  /// the removal include n, so it also takes out what the measurement told about n.
  static bool remove_feature_measurement(State& s, int feature, const Eigen::Matrix<double, 2, Eigen::Dynamic>& H_y,
                                         const Vec2& nu, const Mat2& R, const Nuisance* nuisance = nullptr);
  /// χ² of the measurement against the current estimate: νᵀ (H P_yy Hᵀ + R)⁻¹ ν; NaN if the
  /// model fails.
  static double feature_measurement_chi2(const State& s, int feature, const FeatureModel& model, const Vec2& z,
                                         const Mat2& R);

 private:
  static void normalize_quaternion(State& s);
  static void remove_rows_cols(State& s, int offset, int count);
};

}  // namespace parallax::ekf
