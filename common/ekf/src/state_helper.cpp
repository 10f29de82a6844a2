#include "parallax/ekf/state_helper.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace parallax::ekf {

void StateHelper::normalize_quaternion(State& s) {
  const Quat q = s.q();
  const Eigen::Matrix4d J = normalization_jacobian(q);
  s.x_.segment<4>(3).normalize();
  const int n = s.dim();
  Eigen::MatrixXd rows = J * s.P_.middleRows<4>(3);
  s.P_.middleRows<4>(3) = rows;
  s.P_.middleCols<4>(3) = rows.transpose();
  s.P_.block<4, 4>(3, 3) = rows.middleCols<4>(3) * J.transpose();
  (void)n;
}

void StateHelper::predict(State& s, double dt, double sigma_a, double sigma_alpha) {
  Mat13 F;
  Mat13x6 G;
  const Vec13 xn = predict_camera(s.x_.head<13>(), dt, &F, &G);
  s.x_.head<13>() = xn;
  const int n = s.dim();
  const int nf = n - kCameraStateSize;
  const Mat13 Pcc = F * s.P_.topLeftCorner<13, 13>() * F.transpose() + process_noise(G, dt, sigma_a, sigma_alpha);
  if (nf > 0) {
    const Eigen::MatrixXd Pcf = F * s.P_.topRightCorner(13, nf);
    s.P_.topRightCorner(13, nf) = Pcf;
    s.P_.bottomLeftCorner(nf, 13) = Pcf.transpose();
  }
  s.P_.topLeftCorner<13, 13>() = 0.5 * (Pcc + Pcc.transpose());
  normalize_quaternion(s);
}

namespace {
bool finite(const FeatureMeasurement& z) {
  return z.residual.allFinite() && z.H_c.allFinite() && z.H_f.allFinite() && z.R.allFinite();
}
}  // namespace

Mat2 StateHelper::innovation_covariance(const State& s, const FeatureMeasurement& z) {
  const auto& f = s.features_[z.feature];
  const int k = f.size();
  const auto Hf = z.H_f.leftCols(k);
  Mat2 S = Hf * s.P_.block(f.offset, f.offset, k, k) * Hf.transpose() + z.R;
  if (z.has_camera) {
    const Eigen::Matrix<double, 2, Eigen::Dynamic> Pcf_Hf = z.H_c * s.P_.block(0, f.offset, 7, k);
    const Mat2 cross = Pcf_Hf * Hf.transpose();
    S += z.H_c * s.P_.topLeftCorner<7, 7>() * z.H_c.transpose() + cross + cross.transpose();
  }
  return 0.5 * (S + S.transpose());
}

bool StateHelper::single_mean_correction(const State& s, const FeatureMeasurement& z, Eigen::VectorXd& dx) {
  if (!finite(z)) return false;
  const auto& f = s.features_[z.feature];
  const int k = f.size();
  Eigen::Matrix<double, Eigen::Dynamic, 2> PHt = s.P_.middleCols(f.offset, k) * z.H_f.leftCols(k).transpose();
  if (z.has_camera) PHt.noalias() += s.P_.leftCols<7>() * z.H_c.transpose();
  const Mat2 S = innovation_covariance(s, z);
  Eigen::LLT<Mat2> llt(S);
  if (llt.info() != Eigen::Success) return false;
  dx = PHt * llt.solve(z.residual);
  return dx.allFinite();
}

Eigen::VectorXd StateHelper::corrected_mean(const State& s, const Eigen::VectorXd& dx) {
  Eigen::VectorXd x = s.x_ + dx;
  x.segment<4>(3).normalize();
  return x;
}

bool StateHelper::update(State& s, const std::vector<FeatureMeasurement>& zs) {
  const int m = static_cast<int>(zs.size());
  if (m == 0) return true;
  for (const auto& z : zs) {
    if (z.feature < 0 || z.feature >= s.feature_count() || !finite(z)) return false;
  }
  const int n = s.dim();
  const int rows = 2 * m;
  // P Hᵀ (n × 2m): each measurement's H touches only the camera pose columns [0, 7) and its
  // feature's 6 (or 3) columns, so each 2-column block costs n·(7 + k)·2, not n²·2.
  const auto grow = [](std::vector<double>& v, std::size_t size) {
    if (v.size() < size) v.resize(size);
  };
  grow(s.scratch_pht_, static_cast<std::size_t>(n) * rows);
  grow(s.scratch_s_, static_cast<std::size_t>(rows) * rows);
  Eigen::Map<Eigen::MatrixXd> PHt(s.scratch_pht_.data(), n, rows);
  Eigen::Matrix<double, Eigen::Dynamic, 7> Hc(rows, 7);  // stacked camera blocks (0 if none)
  for (int j = 0; j < m; ++j) {
    const auto& z = zs[j];
    const auto& f = s.features_[z.feature];
    // the feature's columns of P: two axpys of length n per non-zero column of H_f
    auto col = PHt.middleCols<2>(2 * j);
    col.noalias() = s.P_.col(f.offset) * z.H_f.col(0).transpose();
    for (int c = 1; c < f.size(); ++c) col.noalias() += s.P_.col(f.offset + c) * z.H_f.col(c).transpose();
    Hc.middleRows<2>(2 * j) = z.has_camera ? z.H_c : Mat27::Zero();
  }
  // the camera pose columns, shared by every measurement: one n × 7 × 2m product
  PHt.noalias() += s.P_.leftCols<7>() * Hc.transpose();
  // S = H (P Hᵀ) + R, block row by block row (again only the non-zero columns of H).
  Eigen::Map<Eigen::MatrixXd> S(s.scratch_s_.data(), rows, rows);
  Eigen::VectorXd nu(rows);
  for (int j = 0; j < m; ++j) {
    const auto& z = zs[j];
    const auto& f = s.features_[z.feature];
    auto Srow = S.middleRows<2>(2 * j);
    if (f.size() == kInverseDepthSize) {
      Srow.noalias() = z.H_f.lazyProduct(PHt.middleRows<kInverseDepthSize>(f.offset));
    } else {
      Srow.noalias() = z.H_f.leftCols<kXyzSize>().lazyProduct(PHt.middleRows<kXyzSize>(f.offset));
    }
    S.block<2, 2>(2 * j, 2 * j) += z.R;
    nu.segment<2>(2 * j) = z.residual;
  }
  S.noalias() += Hc * PHt.topRows<7>();
  for (int c = 0; c < rows; ++c) {  // symmetrise into the lower triangle (all the LLT reads)
    for (int r = c + 1; r < rows; ++r) S(r, c) = 0.5 * (S(r, c) + S(c, r));
  }
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(S);  // in place: S becomes L
  if (llt.info() != Eigen::Success) return false;
  const Eigen::VectorXd dx = PHt * llt.solve(nu);
  if (!dx.allFinite()) return false;
  // M = PHᵀ L⁻ᵀ (triangular solve from the right, in place: no transposed copy), so that
  // K S Kᵀ = PHᵀ S⁻¹ H P = M Mᵀ; P ← P − M Mᵀ on the lower triangle only (n² m / 2
  // multiply-adds), mirrored once.
  auto& M = PHt;
  llt.matrixU().solveInPlace<Eigen::OnTheRight>(M);
  if (!M.allFinite()) return false;
  s.x_ += dx;
  s.P_.selfadjointView<Eigen::Lower>().rankUpdate(M, -1.0);
  s.P_.triangularView<Eigen::StrictlyUpper>() = s.P_.transpose();
  normalize_quaternion(s);
  return true;
}

int StateHelper::add_inverse_depth(State& s, const geometry::Camera& cam, FeatureId id, const Vec2& uv, double rho0,
                                   double sigma_rho, double sigma_px) {
  Vec6 y;
  Mat6x7 J_x;
  Eigen::Matrix<double, 6, 2> J_uv;
  if (!init_inverse_depth(cam, s.r(), s.q(), uv, rho0, y, &J_x, &J_uv)) return -1;
  if (!y.allFinite() || !J_x.allFinite() || !J_uv.allFinite()) return -1;
  const int n = s.dim();
  const Eigen::MatrixXd Pyx = J_x * s.P_.topRows<7>();  // 6 × n
  Mat6 Pyy = Pyx.leftCols<7>() * J_x.transpose() + sigma_px * sigma_px * J_uv * J_uv.transpose();
  Pyy(5, 5) += sigma_rho * sigma_rho;
  s.x_.conservativeResize(n + 6);
  s.x_.tail<6>() = y;
  s.P_.conservativeResize(n + 6, n + 6);
  s.P_.bottomLeftCorner(6, n) = Pyx;
  s.P_.topRightCorner(n, 6) = Pyx.transpose();
  s.P_.bottomRightCorner<6, 6>() = 0.5 * (Pyy + Pyy.transpose());
  s.features_.push_back({id, FeatureParametrization::kInverseDepth, n});
  return s.feature_count() - 1;
}

int StateHelper::add_xyz(State& s, FeatureId id, const Vec3& p_w, const Mat3& cov) {
  if (!p_w.allFinite() || !cov.allFinite()) return -1;
  const int n = s.dim();
  s.x_.conservativeResize(n + 3);
  s.x_.tail<3>() = p_w;
  s.P_.conservativeResize(n + 3, n + 3);
  s.P_.bottomRows<3>().setZero();
  s.P_.rightCols<3>().setZero();
  s.P_.bottomRightCorner<3, 3>() = 0.5 * (cov + cov.transpose());
  s.features_.push_back({id, FeatureParametrization::kXyz, n});
  return s.feature_count() - 1;
}

void StateHelper::remove_rows_cols(State& s, int offset, int count) {
  const int n = s.dim();
  const int tail = n - offset - count;
  if (tail > 0) {
    s.x_.segment(offset, tail) = s.x_.tail(tail).eval();
    s.P_.middleRows(offset, tail) = s.P_.bottomRows(tail).eval();
    s.P_.middleCols(offset, tail) = s.P_.rightCols(tail).eval();
  }
  s.x_.conservativeResize(n - count);
  s.P_.conservativeResize(n - count, n - count);
  for (auto& f : s.features_) {
    if (f.offset > offset) f.offset -= count;
  }
  for (auto& v : s.views_) {
    if (v.offset > offset) v.offset -= count;
  }
}

void StateHelper::remove(State& s, int feature) {
  const FeatureBlock f = s.features_[feature];
  s.features_.erase(s.features_.begin() + feature);
  remove_rows_cols(s, f.offset, f.size());
}

void StateHelper::convert_to_xyz(State& s, int feature) {
  FeatureBlock& f = s.features_[feature];
  if (f.param != FeatureParametrization::kInverseDepth) return;
  const int o = f.offset;
  Mat36 J;
  const Vec3 p = inverse_depth_to_xyz(s.x_.segment<6>(o), &J);
  const Eigen::MatrixXd rows = J * s.P_.middleRows<6>(o);  // 3 × n
  const Mat3 Ppp = rows.middleCols<6>(o) * J.transpose();
  s.P_.middleRows<3>(o) = rows;
  s.P_.middleCols<3>(o) = rows.transpose();
  s.P_.block<3, 3>(o, o) = 0.5 * (Ppp + Ppp.transpose());
  s.x_.segment<3>(o) = p;
  f.param = FeatureParametrization::kXyz;
  remove_rows_cols(s, o + 3, 3);
}

StateHelper::IteratedResult StateHelper::iterated_feature_update(
    State& s, int feature, const FeatureModel& model, const Vec2& z, const Mat2& R, int max_iterations,
    double gate_chi2, const std::function<bool(const Eigen::VectorXd&)>& before_commit, const Nuisance* nuisance) {
  IteratedResult res;
  if (feature < 0 || feature >= s.feature_count() || !z.allFinite() || !R.allFinite()) return res;
  const FeatureBlock f = s.features_[feature];
  const int k = f.size();
  const Eigen::VectorXd y_hat = s.x_.segment(f.offset, k);
  const Eigen::MatrixXd Pyy = s.P_.block(f.offset, f.offset, k, k);
  // The nuisance's share: z = h(y) + J n, n̂ its mean; S and the feature's gain gain its terms.
  const int m = nuisance ? static_cast<int>(nuisance->J.cols()) : 0;
  if (nuisance && (nuisance->offset < 0 || nuisance->offset + m > s.dim() || !nuisance->J.allFinite())) return res;
  Vec2 Jn_hat = Vec2::Zero();
  Eigen::MatrixXd PynJt = Eigen::MatrixXd::Zero(k, 2);  // P_yn Jᵀ
  Mat2 JPnnJt = Mat2::Zero();
  if (nuisance) {
    Jn_hat = nuisance->J * s.x_.segment(nuisance->offset, m);
    PynJt = s.P_.block(f.offset, nuisance->offset, k, m) * nuisance->J.transpose();
    JPnnJt = nuisance->J * s.P_.block(nuisance->offset, nuisance->offset, m, m) * nuisance->J.transpose();
  }
  Eigen::VectorXd y_i = y_hat;
  Eigen::Matrix<double, 2, Eigen::Dynamic> H(2, k);
  // fixed size: a VectorXd(2) here trips GCC 12's false -Warray-bounds with AVX (GCC PR 106247)
  Vec2 innov_lin = Vec2::Zero();
  Mat2 S;
  Eigen::Matrix<double, Eigen::Dynamic, 2> Kf(k, 2);  // gain of the feature block
  bool ok = false;
  for (int it = 0; it < std::max(1, max_iterations); ++it) {
    Vec2 h;
    if (!model(y_i, h, H) || !h.allFinite() || !H.allFinite()) return res;
    res.y_lin = y_i;
    const Vec2 nu = z - h - H * (y_hat - y_i) - Jn_hat;
    const Mat2 HPynJt = H * PynJt;
    S = H * Pyy * H.transpose() + R + HPynJt + HPynJt.transpose() + JPnnJt;
    S = 0.5 * (S + S.transpose()).eval();
    Eigen::LLT<Mat2> llt(S);
    if (llt.info() != Eigen::Success) return res;
    Kf = (Pyy * H.transpose() + PynJt) * llt.solve(Mat2::Identity());
    Eigen::VectorXd y_next = y_hat + Kf * nu;
    if (!y_next.allFinite()) return res;
    // Damped Gauss-Newton: a step past where the model holds (ρ ≤ 0, behind the second camera,
    // as a far feature's first step from its prior ρ can overshoot) is halved until it holds.
    // The update applied below is the undamped one of the last linearisation, checked too.
    for (int half = 0; half < 30; ++half) {
      Vec2 h_next;
      Eigen::Matrix<double, 2, Eigen::Dynamic> H_next(2, k);
      if (model(y_next, h_next, H_next) && h_next.allFinite()) break;
      y_next = y_i + 0.5 * (y_next - y_i);
    }
    res.iterations = it + 1;
    res.chi2 = nu.dot(llt.solve(nu));
    innov_lin = nu;
    const double step = (y_next - y_i).norm();
    y_i = y_next;
    ok = true;
    if (step < 1e-10 * (1.0 + y_i.norm())) break;
  }
  if (!ok) return res;
  {
    Vec2 h_final;
    Eigen::Matrix<double, 2, Eigen::Dynamic> H_final(2, k);
    if (!model(y_hat + Kf * innov_lin, h_final, H_final) || !h_final.allFinite()) return res;
  }
  if (!(res.chi2 <= gate_chi2)) {
    res.gated_out = true;
    return res;
  }
  if (before_commit && !before_commit(res.y_lin)) {
    res.refused_before_commit = true;
    return res;
  }
  // Full-state update with the final linearisation H (feature columns only).
  const int n = s.dim();
  Eigen::MatrixXd PHt = s.P_.middleCols(f.offset, k) * H.transpose();  // n × 2
  if (nuisance) PHt += s.P_.middleCols(nuisance->offset, m) * nuisance->J.transpose();
  Eigen::LLT<Mat2> llt(S);
  const Eigen::VectorXd dx = PHt * llt.solve(innov_lin);
  Eigen::MatrixXd Mt = PHt.transpose();
  llt.matrixL().solveInPlace(Mt);
  if (!dx.allFinite() || !Mt.allFinite()) return res;
  s.x_ += dx;
  s.P_.selfadjointView<Eigen::Lower>().rankUpdate(Mt.transpose(), -1.0);
  s.P_.triangularView<Eigen::StrictlyUpper>() = s.P_.transpose();
  (void)n;
  normalize_quaternion(s);
  res.applied = true;
  return res;
}

int StateHelper::add_view(State& s, std::uint64_t key, const Mat6& P_nn) {
  return add_view(s, key, Vec6::Zero(), P_nn);
}

int StateHelper::add_view(State& s, std::uint64_t key, const Vec6& n0, const Mat6& P_nn) {
  if (s.find_view(key) >= 0 || !P_nn.allFinite() || !n0.allFinite()) return -1;
  const int n = s.dim();
  constexpr int m = ViewBlock::kSize;
  s.x_.conservativeResize(n + m);
  s.x_.tail<m>() = n0;
  s.P_.conservativeResize(n + m, n + m);
  s.P_.rightCols<m>().setZero();
  s.P_.bottomRows<m>().setZero();
  s.P_.bottomRightCorner<m, m>() = 0.5 * (P_nn + P_nn.transpose());
  s.views_.push_back({key, n});
  return s.view_count() - 1;
}

void StateHelper::remove_view(State& s, int v) {
  if (v < 0 || v >= s.view_count()) return;
  const ViewBlock b = s.views_[v];
  s.views_.erase(s.views_.begin() + v);
  remove_rows_cols(s, b.offset, ViewBlock::kSize);
}

bool StateHelper::reset_feature(State& s, int feature, const Eigen::VectorXd& y, const Eigen::MatrixXd& P) {
  if (feature < 0 || feature >= s.feature_count()) return false;
  const FeatureBlock f = s.features_[feature];
  const int k = f.size();
  if (y.size() != k || P.rows() != k || P.cols() != k || !y.allFinite() || !P.allFinite()) return false;
  s.x_.segment(f.offset, k) = y;
  s.P_.middleRows(f.offset, k).setZero();
  s.P_.middleCols(f.offset, k).setZero();
  s.P_.block(f.offset, f.offset, k, k) = 0.5 * (P + P.transpose());
  return true;
}

int StateHelper::reset_feature(State& s, int feature, FeatureParametrization param, const Eigen::VectorXd& y,
                               const Eigen::MatrixXd& P) {
  if (feature < 0 || feature >= s.feature_count()) return -1;
  const int k = param == FeatureParametrization::kInverseDepth ? kInverseDepthSize : kXyzSize;
  if (y.size() != k || P.rows() != k || P.cols() != k || !y.allFinite() || !P.allFinite()) return -1;
  if (s.features_[feature].param == param) return reset_feature(s, feature, y, P) ? feature : -1;
  const FeatureId id = s.features_[feature].id;
  remove(s, feature);
  const int n = s.dim();
  s.x_.conservativeResize(n + k);
  s.x_.tail(k) = y;
  s.P_.conservativeResize(n + k, n + k);
  s.P_.bottomRows(k).setZero();
  s.P_.rightCols(k).setZero();
  s.P_.bottomRightCorner(k, k) = 0.5 * (P + P.transpose());
  s.features_.push_back({id, param, n});
  return s.feature_count() - 1;
}

bool StateHelper::remove_feature_measurement(State& s, int feature, const Eigen::Matrix<double, 2, Eigen::Dynamic>& H,
                                             const Vec2& nu, const Mat2& R, const Nuisance* nuisance) {
  if (feature < 0 || feature >= s.feature_count() || !nu.allFinite() || !R.allFinite() || !H.allFinite()) return false;
  const FeatureBlock f = s.features_[feature];
  const int k = f.size();
  if (H.cols() != k) return false;
  const int m = nuisance ? static_cast<int>(nuisance->J.cols()) : 0;
  if (nuisance && (nuisance->offset < 0 || nuisance->offset + m > s.dim() || !nuisance->J.allFinite())) return false;
  Eigen::MatrixXd PHt = s.P_.middleCols(f.offset, k) * H.transpose();  // n × 2
  if (nuisance) PHt += s.P_.middleCols(nuisance->offset, m) * nuisance->J.transpose();
  // H_a P H_aᵀ with H_a = [H, J] on [y; n]: the rows of P Hᵀ of the feature and the nuisance
  Mat2 Pzz = H * PHt.middleRows(f.offset, k);
  if (nuisance) Pzz += nuisance->J * PHt.middleRows(nuisance->offset, m);
  Mat2 negS = R - Pzz;
  negS = 0.5 * (negS + negS.transpose()).eval();
  Eigen::LLT<Mat2> llt(negS);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::VectorXd dx = -PHt * llt.solve(nu);
  Eigen::MatrixXd Mt = PHt.transpose();
  llt.matrixL().solveInPlace(Mt);
  if (!dx.allFinite() || !Mt.allFinite()) return false;
  s.x_ += dx;
  s.P_.selfadjointView<Eigen::Lower>().rankUpdate(Mt.transpose(), 1.0);
  s.P_.triangularView<Eigen::StrictlyUpper>() = s.P_.transpose();
  normalize_quaternion(s);
  return true;
}

double StateHelper::feature_measurement_chi2(const State& s, int feature, const FeatureModel& model, const Vec2& z,
                                             const Mat2& R) {
  if (feature < 0 || feature >= s.feature_count()) return std::numeric_limits<double>::quiet_NaN();
  const FeatureBlock f = s.features_[feature];
  const int k = f.size();
  Eigen::Matrix<double, 2, Eigen::Dynamic> H(2, k);
  Vec2 h;
  if (!model(s.x_.segment(f.offset, k), h, H) || !h.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  const Mat2 S = H * s.P_.block(f.offset, f.offset, k, k) * H.transpose() + R;
  const Eigen::LLT<Mat2> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::quiet_NaN();
  const Vec2 nu = z - h;
  return nu.dot(llt.solve(nu));
}

}  // namespace parallax::ekf
