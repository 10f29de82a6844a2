#include "parallax/slam/mono_slam.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "parallax/base/log.hpp"
#include "parallax/ekf/models.hpp"
#include "parallax/geometry/so3.hpp"
#include "parallax/vision/corners.hpp"
#include "parallax/vision/patch.hpp"

namespace parallax::slam {

using ekf::FeatureMeasurement;
using ekf::Mat13;
using ekf::StateHelper;
using ekf::Vec13;

namespace {

geometry::Camera make_camera(const geometry::CameraIntrinsics& k) {
  const std::string err = k.validate();
  if (!err.empty()) throw std::invalid_argument("camera intrinsics: " + err);
  return geometry::Camera(k);
}
}  // namespace

struct MonoSlam::Track {
  cv::Mat patch;   ///< patch_size² at initialisation
  cv::Mat source;  ///< (2·patch_size+1)² around the initial pixel, for warping
  Vec3 r0 = Vec3::Zero();
  Quat q0 = Quat::Identity();
  int predicted = 0;
  int found = 0;
  std::int64_t last_predicted_frame = 0;
  bool known = false;
};

struct MonoSlam::Candidate {
  int feature = -1;
  Vec2 z = Vec2::Zero();
  Vec2 h = Vec2::Zero();
  FeatureMeasurement m;
  bool inlier = false;
};

MonoSlam::MonoSlam(const geometry::CameraIntrinsics& intrinsics, const EkfOptions& options, const geometry::SE3& T_w_c0,
                   std::vector<KnownPoint> known_points)
    : camera_(make_camera(intrinsics)),
      options_(options),
      T_w_c0_(T_w_c0),
      known_(std::move(known_points)),
      rng_(options.seed) {
  const std::string err = options_.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  if (!T_w_c0.is_finite()) throw std::invalid_argument("initial pose: not finite");
  for (std::size_t i = 0; i < known_.size(); ++i) {
    if (!known_[i].p_w.allFinite() || !known_[i].uv.allFinite()) {
      throw std::invalid_argument("known_points[" + std::to_string(i) + "]: not finite");
    }
  }
}

MonoSlam::~MonoSlam() = default;

const State& MonoSlam::state() const {
  if (!state_) throw std::logic_error("MonoSlam::state(): no frame processed yet");
  return *state_;
}

PoseWithCovariance MonoSlam::pose() const {
  PoseWithCovariance p;
  if (!state_) {
    p.T_w_c = T_w_c0_;
    return p;
  }
  p.T_w_c = state_->pose();
  p.cov = state_->pose_covariance();
  return p;
}

bool MonoSlam::has_cooperative_information(FeatureId id) const {
  const auto it = coop_fused_.find(id);
  return it != coop_fused_.end() && it->second > 0;
}

// ---------------------------------------------------------------------------------------------

FrameStats MonoSlam::process_frame(TimestampNs stamp, const cv::Mat& gray) {
  const auto t0 = std::chrono::steady_clock::now();
  FrameStats st;
  st.stamp = stamp;
  auto reject = [&](std::string why) {
    st.reject_reason = std::move(why);
    ++counters_.frames_rejected;
    log().warn("slam: frame at {} rejected: {}", to_seconds(stamp), st.reject_reason);
    return st;
  };
  if (gray.empty()) return reject("empty image");
  if (gray.type() != CV_8UC1) return reject("image type is not CV_8UC1 (8-bit gray)");
  if (gray.cols != camera_.width() || gray.rows != camera_.height()) {
    return reject("image is " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) + ", camera is " +
                  std::to_string(camera_.width()) + "x" + std::to_string(camera_.height()));
  }
  if (frame_ >= 0 && stamp <= last_stamp_) {
    return reject("timestamp " + std::to_string(to_seconds(stamp)) + " s not after the previous frame (" +
                  std::to_string(to_seconds(last_stamp_)) + " s)");
  }
  st.accepted = true;
  events_ = std::move(pending_);
  pending_.clear();
  tracked_.clear();
  const double dt = frame_ >= 0 ? to_seconds(stamp - last_stamp_) : 0.0;
  ++frame_;
  st.frame = frame_;
  last_stamp_ = stamp;
  ++counters_.frames_accepted;
  if (!state_) {
    initialize(gray);
  } else {
    const double rate2 = options_.frame_rate_hz * options_.frame_rate_hz;
    auto tick = std::chrono::steady_clock::now();
    auto lap = [&tick]() {
      const auto now = std::chrono::steady_clock::now();
      const double ms = std::chrono::duration<double, std::milli>(now - tick).count();
      tick = now;
      return ms;
    };
    StateHelper::predict(*state_, dt, options_.sigma_a_per_frame * rate2, options_.sigma_alpha_per_frame * rate2);
    st.predict_ms = lap();
    std::vector<Candidate> cands;
    search(gray, cands, st);
    st.search_ms = lap();
    ransac_update(cands, st);
    check_probation(st);
    st.update_ms = lap();
  }
  const auto tm = std::chrono::steady_clock::now();
  manage_map(gray, st);
  release_views();
  st.map_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tm).count();
  st.features_in_state = state_->feature_count();
  st.coop_applied = coop_since_frame_;
  coop_since_frame_ = 0;
  st.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

void MonoSlam::initialize(const cv::Mat& gray) {
  Vec13 x = Vec13::Zero();
  x.head<3>() = T_w_c0_.translation();
  const Quat& q = T_w_c0_.quaternion();
  x.segment<4>(3) << q.w(), q.x(), q.y(), q.z();
  Mat13 P = Mat13::Zero();
  P.diagonal().head<7>().setConstant(1e-12);  // the first camera defines the frame
  P.diagonal().segment<3>(7).setConstant(options_.init_sigma_v * options_.init_sigma_v);
  P.diagonal().segment<3>(10).setConstant(options_.init_sigma_w * options_.init_sigma_w);
  state_ = std::make_unique<State>(x, P);
  const double s2 = options_.known_point_sigma * options_.known_point_sigma;
  for (const auto& kp : known_) {
    Track t;
    if (!vision::extract_patch(gray, kp.uv, options_.patch_size, t.patch)) {
      log().warn("slam: known point at pixel ({:.1f}, {:.1f}) too close to the border, skipped", kp.uv.x(), kp.uv.y());
      continue;
    }
    vision::extract_patch(gray, kp.uv, 2 * options_.patch_size + 1, t.source);
    t.r0 = state_->r();
    t.q0 = state_->q();
    t.known = true;
    const FeatureId id = next_id_++;
    StateHelper::add_xyz(*state_, id, kp.p_w, s2 * Mat3::Identity());
    tracks_.emplace(id, std::move(t));
    events_.born.push_back({id, kp.uv, true});
    ++counters_.features_created;
  }
}

bool MonoSlam::predict_pixel(const Eigen::VectorXd& x, int feature, Vec2& uv) const {
  const auto& f = state_->features()[feature];
  const Vec3 r = x.segment<3>(0);
  const Quat q(x(3), x(4), x(5), x(6));
  if (f.param == FeatureParametrization::kInverseDepth) {
    return ekf::project_inverse_depth(camera_, r, q, x.segment<6>(f.offset), uv);
  }
  return ekf::project_xyz(camera_, r, q, x.segment<3>(f.offset), uv);
}

bool MonoSlam::project_current(int feature, Vec2& uv) const {
  const State& s = *state_;
  if (s.features()[feature].param == FeatureParametrization::kInverseDepth) {
    return ekf::project_inverse_depth(camera_, s.r(), s.q(), s.inverse_depth(feature), uv);
  }
  return ekf::project_xyz(camera_, s.r(), s.q(), s.point(feature), uv);
}

bool MonoSlam::linearise(int feature, const Vec2& z, FeatureMeasurement& m, Vec2* h_out) const {
  const State& s = *state_;
  const auto& f = s.features()[feature];
  Vec2 h;
  m.feature = feature;
  m.has_camera = true;
  m.H_f.setZero();
  bool ok;
  if (f.param == FeatureParametrization::kInverseDepth) {
    Mat26 J_y;
    ok = ekf::project_inverse_depth(camera_, s.r(), s.q(), s.inverse_depth(feature), h, &m.H_c, &J_y);
    m.H_f = J_y;
  } else {
    Mat23 J_y;
    ok = ekf::project_xyz(camera_, s.r(), s.q(), s.point(feature), h, &m.H_c, &J_y);
    m.H_f.leftCols<3>() = J_y;
  }
  if (!ok) return false;
  m.residual = z - h;
  m.R = options_.pixel_sigma * options_.pixel_sigma * Mat2::Identity();
  if (h_out) *h_out = h;
  return true;
}

bool MonoSlam::predicted_patch(const Track& t, int feature, const Vec2& uv_pred, cv::Mat& out) const {
  if (!options_.warp_patches || t.source.empty()) return false;
  // Plane through the feature, normal along its initialisation ray; map current-image pixel
  // offsets to initial-image pixel offsets through it (local affine warp).
  const State& s = *state_;
  const Vec3 p = s.point(feature);
  const Vec3 n = (p - t.r0).normalized();
  const Mat3 R = ekf::rotation_bilinear(s.q());
  const Mat3 R0t = t.q0.toRotationMatrix().transpose();
  const Vec3 r = s.r();
  auto to_init = [&](const Vec2& uv, Vec2& uv0) {
    Vec3 ray;
    if (!camera_.unproject(uv, ray)) return false;
    const Vec3 d = R * ray;
    const double den = n.dot(d);
    if (std::abs(den) < 1e-9) return false;
    const double lambda = n.dot(p - r) / den;
    if (!(lambda > 0)) return false;
    return camera_.project(R0t * (r + lambda * d - t.r0), uv0);
  };
  Vec2 c0, cu, cv;
  constexpr double kStep = 2.0;
  if (!to_init(uv_pred, c0) || !to_init(uv_pred + Vec2(kStep, 0), cu) || !to_init(uv_pred + Vec2(0, kStep), cv)) {
    return false;
  }
  Mat2 A;
  A.col(0) = (cu - c0) / kStep;
  A.col(1) = (cv - c0) / kStep;
  return vision::warp_patch(t.source, A, options_.patch_size, out);
}

void MonoSlam::search(const cv::Mat& gray, std::vector<Candidate>& cands, FrameStats& st) {
  const State& s = *state_;
  const int half = options_.patch_size / 2;
  for (int i = 0; i < s.feature_count(); ++i) {
    const FeatureId id = s.features()[i].id;
    Track& t = tracks_.at(id);
    Candidate c;
    Vec2 h;
    if (!linearise(i, Vec2::Zero(), c.m, &h)) continue;
    if (!camera_.in_image(h, half + 1)) continue;
    ++st.predicted;
    ++t.predicted;
    t.last_predicted_frame = frame_;
    TrackedFeature tf;
    tf.id = id;
    tf.uv = h;
    tf.predicted = true;
    tf.param = s.features()[i].param;
    const Mat2 S = StateHelper::innovation_covariance(s, c.m);
    cv::Mat warped;
    const cv::Mat& templ = predicted_patch(t, i, h, warped) ? warped : t.patch;
    const vision::SearchResult r = vision::search_ellipse(gray, templ, h, S, options_.search_chi2,
                                                          options_.ncc_threshold, options_.max_search_half_extent);
    if (r.found) {
      c.feature = i;
      c.z = r.uv;
      c.h = h;
      c.m.residual = r.uv - h;
      cands.push_back(c);
      tf.matched = true;
      tf.uv = r.uv;
      ++st.matched;
    }
    tracked_.push_back(tf);
  }
}

void MonoSlam::ransac_update(std::vector<Candidate>& cands, FrameStats& st) {
  const int m = static_cast<int>(cands.size());
  if (m == 0) return;
  State& s = *state_;
  // --- 1-point hypotheses ---------------------------------------------------------------
  std::vector<int> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng_);
  int n_hyp = std::min(options_.ransac_max_hypotheses, m);
  std::vector<char> best(m, 0), cur(m, 0);
  int best_count = 0;
  const double thr2 = options_.ransac_threshold_px * options_.ransac_threshold_px;
  Eigen::VectorXd dx;
  for (int k = 0; k < n_hyp && k < m; ++k) {
    const Candidate& c = cands[order[k]];
    if (!StateHelper::single_mean_correction(s, c.m, dx)) continue;
    const Eigen::VectorXd x = StateHelper::corrected_mean(s, dx);
    int count = 0;
    for (int j = 0; j < m; ++j) {
      Vec2 h;
      cur[j] = predict_pixel(x, cands[j].feature, h) && (cands[j].z - h).squaredNorm() < thr2;
      count += cur[j];
    }
    if (count > best_count) {
      best_count = count;
      best = cur;
      const double eps = static_cast<double>(count) / m;
      if (eps >= 1.0) {
        n_hyp = 0;
      } else {
        const double nh = std::log(1.0 - options_.ransac_p) / std::log(1.0 - eps);
        n_hyp = std::min(n_hyp, static_cast<int>(std::ceil(nh)));
      }
    }
  }
  // --- low-innovation inliers: EKF update ---------------------------------------------------
  std::vector<FeatureMeasurement> zs;
  for (int j = 0; j < m; ++j) {
    if (best[j]) zs.push_back(cands[j].m);
  }
  if (!zs.empty() && StateHelper::update(s, zs)) {
    for (int j = 0; j < m; ++j) cands[j].inlier = best[j];
  } else {
    std::fill(best.begin(), best.end(), 0);
  }
  // --- rescue of high-innovation inliers: re-predict, χ² gate, partial update --------------------
  zs.clear();
  std::vector<int> rescued;
  for (int j = 0; j < m; ++j) {
    if (cands[j].inlier) continue;
    FeatureMeasurement fm;
    if (!linearise(cands[j].feature, cands[j].z, fm)) continue;
    const Mat2 S = StateHelper::innovation_covariance(s, fm);
    Eigen::LLT<Mat2> llt(S);
    if (llt.info() != Eigen::Success) continue;
    if (fm.residual.dot(llt.solve(fm.residual)) < options_.rescue_chi2) {
      zs.push_back(fm);
      rescued.push_back(j);
    }
  }
  if (!zs.empty() && StateHelper::update(s, zs)) {
    for (int j : rescued) cands[j].inlier = true;
    st.rescued = static_cast<int>(rescued.size());
  }
  for (const auto& c : cands) {
    if (!c.inlier) continue;
    ++st.inliers;
    const FeatureId id = s.features()[c.feature].id;
    ++tracks_.at(id).found;
  }
  // the feature indices in cands are still valid: no feature was added or removed yet
  for (auto& tf : tracked_) {
    for (const auto& c : cands) {
      if (c.inlier && s.features()[c.feature].id == tf.id) tf.inlier = true;
    }
  }
}

void MonoSlam::manage_map(const cv::Mat& gray, FrameStats& st) {
  State& s = *state_;
  // deletion
  for (int i = s.feature_count() - 1; i >= 0; --i) {
    const FeatureId id = s.features()[i].id;
    const Track& t = tracks_.at(id);
    const bool bad = t.predicted > options_.delete_min_predicted && t.found < options_.delete_min_ratio * t.predicted;
    bool ok = true;
    if (s.features()[i].param == FeatureParametrization::kInverseDepth) ok = s.inverse_depth(i).allFinite();
    if (bad || !ok) remove_feature(i, st);
  }
  // bounded state: evict the features unseen for longest
  if (options_.max_features_in_state > 0 && s.feature_count() > options_.max_features_in_state) {
    std::vector<std::pair<std::int64_t, FeatureId>> age;
    for (const auto& f : s.features()) {
      const Track& t = tracks_.at(f.id);
      if (!t.known && t.last_predicted_frame < frame_) age.emplace_back(t.last_predicted_frame, f.id);
    }
    std::sort(age.begin(), age.end());
    const int excess = s.feature_count() - options_.max_features_in_state;
    for (int k = 0; k < excess && k < static_cast<int>(age.size()); ++k) remove_feature(s.find(age[k].second), st);
  }
  // inverse depth → XYZ
  for (int i = 0; i < s.feature_count(); ++i) {
    if (s.features()[i].param != FeatureParametrization::kInverseDepth) continue;
    const double L = ekf::linearity_index(s.inverse_depth(i), s.sigma_rho(i), s.r());
    if (L < options_.linearity_threshold && s.inverse_depth(i)(5) > 0) {
      StateHelper::convert_to_xyz(s, i);
      ++st.converted;
      ++counters_.features_converted;
    }
  }
  add_features(gray, st);
}

bool MonoSlam::revert(int index, const Probation& p) {
  StateHelper::Nuisance view;
  if (ekf::remove_second_view(*state_, index, p.measurement, p.linearization, probation_view(p, view))) return true;
  // Ill-conditioned removal: back to the feature as it was before the update (in its
  // parametrisation then, if it has been converted since), uncorrelated.
  return StateHelper::reset_feature(*state_, index, p.param_before, p.y_before, p.P_before) >= 0;
}

const StateHelper::Nuisance* MonoSlam::probation_view(const Probation& p, StateHelper::Nuisance& out) const {
  if (p.view_key == 0 || !state_) return nullptr;
  const int v = state_->find_view(p.view_key);
  if (v < 0) return nullptr;
  out.offset = state_->views()[static_cast<std::size_t>(v)].offset;
  out.J = p.measurement.J_pose;
  return &out;
}

std::uint64_t MonoSlam::view_block(const SecondView& view, Vec6& offset) {
  offset.setZero();
  if (!state_ || !view.pose.cov.allFinite() || !geometry::is_valid_covariance(view.pose.cov) ||
      !view.pose.T_w_c.is_finite()) {
    return 0;
  }
  const bool reported = view.reported && view.reported->T_w_c.is_finite() && view.reported->cov.allFinite() &&
                        geometry::is_valid_covariance(view.reported->cov);
  const auto name = std::make_pair(view.agent_id, view.seq);
  if (const auto it = views_.find(name); it != views_.end()) {
    const geometry::SE3 d = it->second.T_w_c.inverse() * view.pose.T_w_c;
    const bool same = d.translation().norm() < 1e-9 && d.quaternion().vec().norm() < 1e-9;
    if (same && state_->find_view(it->second.key) >= 0) return it->second.key;
    // A reported view aligned anew by a later update: the same pose error (one report), its
    // block linearised at the first alignment T_0: T ⊖ T_a = n + (T_0 ⊖ T_a) to first order.
    if (reported && it->second.reported && state_->find_view(it->second.key) >= 0) {
      offset.head<3>() = it->second.T_w_c.translation() - view.pose.T_w_c.translation();
      offset.tail<3>() = geometry::so3_log(it->second.T_w_c.rotation() * view.pose.T_w_c.rotation().transpose());
      return it->second.key;
    }
    views_.erase(it);  // another pose under the same name: a new view (the old block stays while referred to)
  }
  // Linearised at the pose the matches were made with (T_a, the initializer's alignment to
  // this robot's features), the view's owner's report T_r (Σ_r) is an independent measurement
  // of it: n ~ N(T_r ⊖ T_a, Σ_r), δp = c_r − c_a, δθ = log(R_r R_aᵀ). Σ_a (the alignment's
  // posterior) already holds what this robot's matches say, which are fused through n next.
  // Without a report (an older initializer): N(0, Σ_a).
  Vec6 n0 = Vec6::Zero();
  Mat6 P_nn = view.pose.cov;
  if (reported) {
    n0.head<3>() = view.reported->T_w_c.translation() - view.pose.T_w_c.translation();
    n0.tail<3>() = geometry::so3_log(view.reported->T_w_c.rotation() * view.pose.T_w_c.rotation().transpose());
    P_nn = view.reported->cov;
  }
  const std::uint64_t key = next_view_key_++;
  if (StateHelper::add_view(*state_, key, n0, P_nn) < 0) return 0;
  views_[name] = ViewEntry{key, view.pose.T_w_c, reported};
  return key;
}

void MonoSlam::release_views() {
  if (!state_ || state_->view_count() == 0) return;
  std::vector<std::uint64_t> used;
  for (const auto& [id, p] : probation_)
    if (p.view_key != 0) used.push_back(p.view_key);
  for (int v = state_->view_count() - 1; v >= 0; --v) {
    const std::uint64_t key = state_->views()[static_cast<std::size_t>(v)].key;
    if (std::find(used.begin(), used.end(), key) != used.end()) continue;
    StateHelper::remove_view(*state_, v);
    for (auto it = views_.begin(); it != views_.end(); ++it) {
      if (it->second.key == key) {
        views_.erase(it);
        break;
      }
    }
  }
}

void MonoSlam::remove_feature(int index, FrameStats& st) {
  const FeatureId id = state_->features()[index].id;
  // An unconfirmed cooperative hypothesis does not leave with the feature: its information
  // is taken out of the state first (it also reached the camera through the correlations).
  if (const auto it = probation_.find(id); it != probation_.end()) {
    if (revert(index, it->second)) {
      events_.coop_reverted.push_back({id, frame_, ++coop_event_seq_});
      ++counters_.coop_reverted;
      ++st.coop_reverted;
    }
    index = state_->find(id);  // a revert to another parametrisation moves the feature
  }
  events_.deleted.push_back({id, state_->point(index), state_->point_covariance(index)});
  StateHelper::remove(*state_, index);
  tracks_.erase(id);
  probation_.erase(id);
  coop_fused_.erase(id);
  ++st.deleted;
  ++counters_.features_deleted;
}

int MonoSlam::add_inverse_depth_feature(const cv::Mat& gray, const Vec2& uv) {
  State& s = *state_;
  Track t;
  if (!vision::extract_patch(gray, uv, options_.patch_size, t.patch)) return -1;
  // Absolute Shi–Tomasi score of the patch (the detector's quality level is relative to the
  // strongest corner of the searched cell, which can be weak): mean structure tensor over the
  // patch interior (central differences), min eigenvalue in (gray level / px)².
  {
    double a = 0, b = 0, c = 0;
    int cnt = 0;
    for (int i = 1; i + 1 < t.patch.rows; ++i) {
      for (int j = 1; j + 1 < t.patch.cols; ++j) {
        const double gx = 0.5 * (t.patch.at<uchar>(i, j + 1) - t.patch.at<uchar>(i, j - 1));
        const double gy = 0.5 * (t.patch.at<uchar>(i + 1, j) - t.patch.at<uchar>(i - 1, j));
        a += gx * gx;
        b += gx * gy;
        c += gy * gy;
        ++cnt;
      }
    }
    a /= cnt;
    b /= cnt;
    c /= cnt;
    const double lambda_min = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    if (!(lambda_min >= options_.min_corner_eigen)) return -1;
  }
  vision::extract_patch(gray, uv, 2 * options_.patch_size + 1, t.source);
  const FeatureId id = next_id_;
  const int idx = StateHelper::add_inverse_depth(s, camera_, id, uv, options_.init_rho, options_.init_sigma_rho,
                                                 options_.pixel_sigma);
  if (idx < 0) return -1;
  ++next_id_;
  t.r0 = s.r();
  t.q0 = s.q();
  t.last_predicted_frame = frame_;
  tracks_.emplace(id, std::move(t));
  events_.born.push_back({id, uv, false});
  ++counters_.features_created;
  return idx;
}

void MonoSlam::add_features(const cv::Mat& gray, FrameStats& st) {
  const State& s = *state_;
  // features currently in view (predicted from the updated state)
  std::vector<Vec2> in_view;
  for (int i = 0; i < s.feature_count(); ++i) {
    Vec2 uv;
    if (project_current(i, uv) && camera_.in_image(uv, options_.patch_size / 2 + 1)) in_view.push_back(uv);
  }
  const int need =
      std::min(options_.max_new_per_frame, options_.min_features_in_view - static_cast<int>(in_view.size()));
  if (need <= 0) return;
  vision::CornerOptions co;
  co.quality_level = options_.corner_quality;
  co.min_distance = options_.corner_min_distance;
  co.border = std::max(options_.image_border, options_.patch_size + 1);
  co.exclude_radius = options_.corner_min_distance;
  // Detect in the emptiest cells of a corner_grid × corner_grid grid (Civera's code searches
  // random boxes without features): spreads the features over the image and avoids a
  // full-image Shi–Tomasi pass.
  const int kGrid = std::max(1, options_.corner_grid);
  const int cw = (gray.cols + kGrid - 1) / kGrid, ch = (gray.rows + kGrid - 1) / kGrid;
  std::vector<int> count(kGrid * kGrid, 0);
  for (const auto& uv : in_view) {
    const int cx = std::clamp(static_cast<int>(uv.x()) / cw, 0, kGrid - 1);
    const int cy = std::clamp(static_cast<int>(uv.y()) / ch, 0, kGrid - 1);
    ++count[cy * kGrid + cx];
  }
  std::vector<int> cells(kGrid * kGrid);
  std::iota(cells.begin(), cells.end(), 0);
  std::shuffle(cells.begin(), cells.end(), rng_);
  std::stable_sort(cells.begin(), cells.end(), [&](int a, int b) { return count[a] < count[b]; });
  const int per_cell = kGrid == 1 ? need : 2;
  for (int c : cells) {
    if (st.new_features >= need) break;
    co.max_corners = std::min(need - st.new_features, per_cell) + 2;
    const cv::Rect roi((c % kGrid) * cw, (c / kGrid) * ch, cw, ch);
    const std::vector<Vec2> corners = vision::detect_corners(gray, in_view, co, roi);
    int added = 0;
    for (const auto& uv : corners) {
      if (st.new_features >= need || added >= per_cell) break;
      if (add_inverse_depth_feature(gray, uv) >= 0) {
        ++st.new_features;
        ++added;
        in_view.push_back(uv);
      }
    }
  }
}

bool MonoSlam::apply_match(const LandmarkMatch& match, const LandmarkUpdate& update, std::uint64_t view_key,
                           CoopStats& cs, const Vec6& view_offset) {
  if (match.status != MatchStatus::kInitialized) {
    ++cs.not_initialized;
    return false;
  }
  if (!state_) {
    ++cs.ignored_deleted;
    return false;
  }
  if (match.view_index < 0 || match.view_index >= static_cast<int>(update.views.size())) {
    ++cs.rejected;
    return false;
  }
  const int idx = state_->find(match.feature_id);
  if (idx < 0) {
    ++cs.ignored_deleted;
    return false;
  }
  if (probation_.count(match.feature_id)) {
    ++cs.on_probation;
    return false;
  }
  if (const auto r = reverts_.find(match.feature_id); r != reverts_.end() && r->second >= options_.coop_max_reverts) {
    ++cs.refused;
    return false;
  }
  const FeatureParametrization param_before = state_->features()[static_cast<std::size_t>(idx)].param;
  const Eigen::VectorXd y_before = state_->feature_mean(idx);
  const Eigen::MatrixXd P_before = state_->feature_covariance(idx);
  ekf::SecondViewMeasurement m;
  if (!ekf::make_second_view_measurement(*state_, idx, update.views[static_cast<std::size_t>(match.view_index)],
                                         match.uv_second, match.p_w, options_.pixel_sigma, m)) {
    ++cs.rejected;
    return false;
  }
  if (options_.coop_min_gain > 0) {
    const auto model = ekf::second_view_model(*state_, idx, m);
    const Eigen::VectorXd y = state_->feature_mean(idx);
    Eigen::Matrix<double, 2, Eigen::Dynamic> H(2, y.size());
    Vec2 h;
    if (!model(y, h, H)) {
      ++cs.rejected;
      return false;
    }
    const double gain = std::sqrt((H * state_->feature_covariance(idx) * H.transpose()).trace() / m.R.trace());
    if (!(gain >= options_.coop_min_gain)) {
      ++cs.little_gain;
      return false;
    }
  }
  // With probation on, an update whose fused linearisation cannot be kept (to test and take it
  // back later) is not applied at all: nothing is fused unguarded.
  // The view's pose error is a block of the state (apply_cooperative): this match's pixel noise
  // is its own, the pose error is shared with the view's other matches. Its probation keeps the
  // block (test and revert are joint on [feature; view]) until the view has none left.
  ekf::SecondViewLinearization lin;
  const bool probation = options_.coop_probation_frames > 0;
  const int v = view_key != 0 ? state_->find_view(view_key) : -1;
  StateHelper::Nuisance pose_error{v >= 0 ? state_->views()[static_cast<std::size_t>(v)].offset : -1, m.J_pose};
  if (v >= 0) m.z -= m.J_pose * view_offset;  // z = h(T_a) + J (n + offset): kept so for the test and revert
  const auto r = StateHelper::iterated_feature_update(
      *state_, idx, ekf::second_view_model(*state_, idx, m), m.z, v >= 0 ? m.R_pixel : m.R, options_.coop_iterations,
      options_.coop_gate_chi2,
      [&](const Eigen::VectorXd& y_lin) {
        return !probation || ekf::linearize_second_view(*state_, idx, m, y_lin, lin);
      },
      v >= 0 ? &pose_error : nullptr);
  if (!r.applied) {
    ++(r.gated_out ? cs.gated : cs.rejected);
    return false;
  }
  ++cs.applied;
  ++coop_fused_[match.feature_id];
  if (probation) {
    probation_[match.feature_id] =
        Probation{m, lin, param_before, y_before, P_before, 0, 0, v >= 0 ? view_key : std::uint64_t{0}};
  }
  pending_.coop_applied.push_back({match.feature_id, frame_, ++coop_event_seq_});
  return true;
}

CoopStats MonoSlam::apply_cooperative(const LandmarkUpdate& update) {
  CoopStats cs;
  // The matches of one view share its pose error: they are fused through a block of the state
  // for it (StateHelper::add_view), which equals fusing them jointly; the block stays while any
  // of its matches is on probation (release_views).
  std::vector<std::vector<const LandmarkMatch*>> by_view(update.views.size());
  for (const auto& match : update.matches) {
    if (match.view_index >= 0 && match.view_index < static_cast<int>(by_view.size()))
      by_view[static_cast<std::size_t>(match.view_index)].push_back(&match);
    else
      apply_match(match, update, 0, cs);  // counted as rejected there
  }
  for (std::size_t v = 0; v < by_view.size(); ++v) {
    if (by_view[v].empty()) continue;
    const bool any = std::any_of(by_view[v].begin(), by_view[v].end(),
                                 [](const LandmarkMatch* m) { return m->status == MatchStatus::kInitialized; });
    Vec6 offset = Vec6::Zero();
    const std::uint64_t key = any ? view_block(update.views[v], offset) : 0;
    for (const LandmarkMatch* match : by_view[v]) apply_match(*match, update, key, cs, offset);
  }
  release_views();
  coop_since_frame_ += cs.applied;
  counters_.coop.applied += cs.applied;
  counters_.coop.ignored_deleted += cs.ignored_deleted;
  counters_.coop.rejected += cs.rejected;
  counters_.coop.gated += cs.gated;
  counters_.coop.not_initialized += cs.not_initialized;
  counters_.coop.refused += cs.refused;
  counters_.coop.on_probation += cs.on_probation;
  counters_.coop.little_gain += cs.little_gain;
  return cs;
}

void MonoSlam::check_probation(FrameStats& st) {
  if (probation_.empty()) return;
  std::vector<FeatureId> failed, passed;
  for (const TrackedFeature& tf : tracked_) {
    auto it = probation_.find(tf.id);
    if (it == probation_.end() || !tf.predicted) continue;
    Probation& p = it->second;
    ++p.searched;
    if (!tf.inlier) ++p.misses;
    const int idx = state_->find(tf.id);
    double teeth = std::numeric_limits<double>::infinity();
    StateHelper::Nuisance view;
    const double chi2 = idx >= 0 ? ekf::second_view_delayed_chi2(*state_, idx, p.measurement, p.linearization, &teeth,
                                                                 probation_view(p, view))
                                 : 0.0;
    const bool disagrees = p.misses >= options_.coop_probation_misses && 3 * p.misses > p.searched;
    if (chi2 > options_.coop_probation_chi2 || disagrees) {
      failed.push_back(tf.id);
    } else if (teeth <= options_.coop_probation_teeth || p.searched >= options_.coop_probation_frames) {
      passed.push_back(tf.id);
    }
  }
  for (FeatureId id : passed) {
    probation_.erase(id);
    events_.coop_confirmed.push_back({id, frame_, ++coop_event_seq_});
    ++counters_.coop_confirmed;
  }
  for (FeatureId id : failed) {
    const Probation p = probation_.at(id);
    probation_.erase(id);
    ++reverts_[id];
    const int idx = state_->find(id);
    if (idx < 0) continue;
    if (revert(idx, p)) {
      if (--coop_fused_[id] <= 0) coop_fused_.erase(id);
      events_.coop_reverted.push_back({id, frame_, ++coop_event_seq_});
      ++counters_.coop_reverted;
      ++st.coop_reverted;
      log().debug("slam: cooperative update of feature {} reverted ({} misses in {} frames)", id, p.misses, p.searched);
    } else {
      // The information cannot be removed (the linearisation is far off): drop the feature.
      ++counters_.coop_revert_failed;
      remove_feature(idx, st);
    }
  }
}

}  // namespace parallax::slam
