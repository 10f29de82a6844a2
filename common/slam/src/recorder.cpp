#include "parallax/slam/recorder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "parallax/base/out_file.hpp"

namespace parallax::slam {

namespace {

std::string num(double v, const char* fmt = "%.6g") {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string frame_or_nan(std::int64_t f) {
  return f < 0 ? "nan" : std::to_string(f);
}

constexpr const char* kTumHeader = "# timestamp tx ty tz qx qy qz qw\n";

void tum_row(OutFile& f, TimestampNs t, const geometry::SE3& T) {
  const Quat& q = T.quaternion();
  const Vec3& p = T.translation();
  f.print("{:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n", to_seconds(t), p.x(), p.y(), p.z(), q.x(), q.y(),
          q.z(), q.w());
}

/// Relative depth step between neighbouring pixels taken as an occlusion boundary. A plane
/// seen at 80° from its normal, 5 m away, with f = 500 px steps by ~1 % per pixel; two
/// different surfaces differ by far more than 5 %.
constexpr float kDepthJump = 0.05f;

}  // namespace

bool spans_depth_discontinuity(const cv::Mat& depth, int u, int v, int r) {
  const int u0 = std::max(u - r, 0), u1 = std::min(u + r, depth.cols - 1);
  const int v0 = std::max(v - r, 0), v1 = std::min(v + r, depth.rows - 1);
  for (int y = v0; y <= v1; ++y) {
    for (int x = u0; x <= u1; ++x) {
      const float a = depth.at<float>(y, x);
      if (!(a > 0)) return true;  // background / nothing rendered inside the patch
      for (const auto& [nx, ny] : {std::pair{x + 1, y}, std::pair{x, y + 1}}) {
        if (nx > u1 || ny > v1) continue;
        const float b = depth.at<float>(ny, nx);
        if (!(b > 0) || std::abs(a - b) > kDepthJump * std::min(a, b)) return true;
      }
    }
  }
  return false;
}

SlamRecorder::SlamRecorder(std::string out_dir, double converged_sigma_ratio)
    : dir_(std::move(out_dir)), ledger_(converged_sigma_ratio) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_)) {
    throw std::runtime_error(dir_ + ": cannot create output folder (" + ec.message() + ")");
  }
  const std::filesystem::path dir(dir_);
  trajectory_ = OutFile::streaming(dir / "trajectory.txt");
  trajectory_ << kTumHeader;
  frames_csv_ = OutFile::streaming(dir / "frames.csv");
  frames_csv_ << "frame,stamp,features_in_state,predicted,matched,inliers,new_features,deleted,coop_applied,time_ms,"
                 "coop_reverted,nees_position\n";
  frames_csv_.flush();
}

void SlamRecorder::log_frame(const MonoSlam& slam, const FrameStats& st, const std::optional<geometry::SE3>& T_gt) {
  tum_row(trajectory_, st.stamp, slam.state().pose());
  trajectory_.flush();
  if (T_gt) {
    if (!groundtruth_.is_open()) {
      groundtruth_ = OutFile::streaming(std::filesystem::path(dir_) / "groundtruth.txt");
      groundtruth_ << kTumHeader;
    }
    tum_row(groundtruth_, st.stamp, *T_gt);
    groundtruth_.flush();
  }
  frames_csv_ << st.frame << ',' << num(to_seconds(st.stamp), "%.9f") << ',' << st.features_in_state << ','
              << st.predicted << ',' << st.matched << ',' << st.inliers << ',' << st.new_features << ',' << st.deleted
              << ',' << st.coop_applied << ',' << num(st.time_ms, "%.3f") << ',' << st.coop_reverted << ','
              << num(nees_.back(), "%.4g") << '\n';
  frames_csv_.flush();
}

void SlamRecorder::on_frame(const MonoSlam& slam, const FrameStats& st, const std::optional<geometry::SE3>& T_gt,
                            const cv::Mat& depth) {
  if (!st.accepted) return;
  ledger_.on_frame(slam);
  frames_.push_back(st);
  if (T_gt) {
    // Position NEES against the truth (3 dof): the filter's consistency (metrics.json).
    const Vec3 e = slam.state().r() - T_gt->translation();
    const Mat3 P = slam.state().camera_covariance().topLeftCorner<3, 3>();
    const Eigen::LDLT<Mat3> ldlt(P);
    nees_.push_back(frames_.size() == 1 || ldlt.info() != Eigen::Success ? std::nan("") : e.dot(ldlt.solve(e)));
  } else {
    nees_.push_back(std::nan(""));
  }
  log_frame(slam, st, T_gt);
  if (depth.empty() || depth.type() != CV_32FC1) return;
  for (const auto& born : slam.events().born) {
    const FeatureId id = born.id;
    const auto& rec = ledger_.records()[static_cast<std::size_t>(id)];
    const int u = static_cast<int>(std::lround(rec.birth_uv.x())), v = static_cast<int>(std::lround(rec.birth_uv.y()));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    const double z = depth.at<float>(v, u);
    Vec3 ray;
    if (!(z > 0) || !slam.camera().unproject(rec.birth_uv, ray)) continue;
    if (spans_depth_discontinuity(depth, u, v, slam.options().patch_size / 2)) {
      ++gt_undefined_;  // the tracked patch mixes two surfaces: its 3-D point is not defined
      continue;
    }
    ledger_.set_ground_truth_depth(id, z * ray.norm());
    if (T_gt) gt_points_[id] = *T_gt * (z * ray);
  }
}

void SlamRecorder::on_keyframe(const MonoSlam& slam, const RobotKeyframe& kf, const std::optional<geometry::SE3>& T_gt,
                               const cv::Mat& depth) {
  if (!T_gt || depth.empty() || depth.type() != CV_32FC1) return;
  for (const auto& f : kf.features) {
    KeyframeTruth t{kf.seq, f.id, f.uv, Vec3::Constant(std::nan(""))};
    const int u = static_cast<int>(std::lround(f.uv.x())), v = static_cast<int>(std::lround(f.uv.y()));
    Vec3 ray;
    if (u >= 0 && v >= 0 && u < depth.cols && v < depth.rows && slam.camera().unproject(f.uv, ray) &&
        !spans_depth_discontinuity(depth, u, v, slam.options().patch_size / 2)) {
      const double z = depth.at<float>(v, u);
      if (z > 0) t.p_gt = *T_gt * (z * ray);
    }
    keyframe_truth_.push_back(t);
  }
}

void SlamRecorder::write(const MonoSlam& slam, const RunSummary& summary, const nlohmann::json& extra) {
  ledger_.on_cooperative(slam);  // updates applied after the last frame
  namespace fs = std::filesystem;
  const fs::path dir(dir_);
  trajectory_.commit();
  if (groundtruth_.is_open()) groundtruth_.commit();
  frames_csv_.commit();

  const auto& records = ledger_.records();
  {  // map.csv: landmarks in the state at the end
    auto f = OutFile::atomic(dir / "map.csv");
    f << "id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,parametrization,birth_frame,coop_updates,gt_x,gt_y,gt_z\n";
    if (slam.initialized()) {
      const State& s = slam.state();
      for (int i = 0; i < s.feature_count(); ++i) {
        const FeatureId id = s.features()[i].id;
        const Vec3 p = s.point(i);
        const Mat3 C = s.point_covariance(i);
        const auto gt = gt_points_.find(id);
        const Vec3 g = gt != gt_points_.end() ? gt->second : Vec3::Constant(std::nan(""));
        f << id << ',' << num(p.x(), "%.9g") << ',' << num(p.y(), "%.9g") << ',' << num(p.z(), "%.9g") << ','
          << num(C(0, 0)) << ',' << num(C(0, 1)) << ',' << num(C(0, 2)) << ',' << num(C(1, 1)) << ',' << num(C(1, 2))
          << ',' << num(C(2, 2)) << ','
          << (s.features()[i].param == FeatureParametrization::kInverseDepth ? "inverse_depth" : "xyz") << ','
          << records[id].birth_frame << ',' << records[id].coop_updates << ',' << num(g.x(), "%.9g") << ','
          << num(g.y(), "%.9g") << ',' << num(g.z(), "%.9g") << '\n';
      }
    }
    f.commit();
  }
  {  // landmarks.csv and convergence.csv: every landmark ever created
    auto f = OutFile::atomic(dir / "landmarks.csv");
    auto c = OutFile::atomic(dir / "convergence.csv");
    f << "id,birth_frame,birth_u,birth_v,deleted_frame,frames_to_converge,coop_frame,depth,depth_sigma,gt_depth,gt_x,"
         "gt_y,gt_z,coop_reverts\n";
    c << "id,age,depth_sigma,depth_error\n";
    for (const auto& r : records) {
      const double gt = r.gt_depth ? *r.gt_depth : std::nan("");
      f << r.id << ',' << r.birth_frame << ',' << num(r.birth_uv.x(), "%.3f") << ',' << num(r.birth_uv.y(), "%.3f")
        << ',' << frame_or_nan(r.deleted_frame) << ','
        << (r.converged_frame < 0 ? std::string("nan") : std::to_string(r.converged_frame - r.birth_frame)) << ','
        << frame_or_nan(r.coop_frame) << ',' << num(r.depth) << ',' << num(r.depth_sigma) << ',' << num(gt);
      const auto gp = gt_points_.find(r.id);
      const Vec3 g = gp != gt_points_.end() ? gp->second : Vec3::Constant(std::nan(""));
      f << ',' << num(g.x(), "%.9g") << ',' << num(g.y(), "%.9g") << ',' << num(g.z(), "%.9g") << ',' << r.coop_reverts
        << '\n';
      for (std::size_t age = 0; age < r.history.size(); ++age) {
        c << r.id << ',' << age << ',' << num(r.history[age].second) << ',' << num(r.history[age].first - gt) << '\n';
      }
    }
    f.commit();
    c.commit();
  }
  if (!keyframe_truth_.empty()) {  // keyframe_truth.csv
    auto f = OutFile::atomic(dir / "keyframe_truth.csv");
    f << "keyframe_seq,feature_id,u,v,gt_x,gt_y,gt_z\n";
    for (const auto& t : keyframe_truth_) {
      f << t.seq << ',' << t.id << ',' << num(t.uv.x(), "%.3f") << ',' << num(t.uv.y(), "%.3f") << ','
        << num(t.p_gt.x(), "%.9g") << ',' << num(t.p_gt.y(), "%.9g") << ',' << num(t.p_gt.z(), "%.9g") << '\n';
    }
    f.commit();
  }
  write_metrics(slam, summary, extra);
}

nlohmann::json SlamRecorder::metrics(const MonoSlam& slam, const RunSummary& summary,
                                     const nlohmann::json& extra) const {
  const auto& k = slam.counters();
  nlohmann::json j;
  j["agent"] = summary.agent;
  j["role"] = "robot";
  j["mode"] = summary.mode;
  j["frames"] = k.frames_accepted;
  j["frames_rejected"] = k.frames_rejected;
  j["keyframes_sent"] = summary.keyframes_sent;
  j["updates_applied"] = k.coop.applied;
  j["updates_ignored"] = k.coop.ignored_deleted;
  j["updates_rejected"] = k.coop.rejected;
  j["updates_gated"] = k.coop.gated;
  j["coop_refused"] = k.coop.refused;  // feature already failed its probation
  j["coop_on_probation_skipped"] = k.coop.on_probation;
  j["coop_little_gain"] = k.coop.little_gain;      // the robot already knew the feature about as well
  j["coop_reverted"] = k.coop_reverted;            // probation failed: information removed
  j["coop_revert_failed"] = k.coop_revert_failed;  // … could not be removed: feature deleted
  j["coop_confirmed"] = k.coop_confirmed;
  j["messages_rejected"] = summary.messages_rejected;
  j["bytes_sent"] = nlohmann::json::object();
  j["bytes_received"] = nlohmann::json::object();
  j["duration_s"] = summary.duration_s;
  j["latency_ms"] = nlohmann::json::array();
  j["features_created"] = k.features_created;
  j["features_deleted"] = k.features_deleted;
  j["features_converted"] = k.features_converted;
  j["landmarks_gt_undefined"] = gt_undefined_;
  double total_ms = 0;
  for (const auto& st : frames_) total_ms += st.time_ms;
  j["mean_frame_ms"] = frames_.empty() ? 0.0 : total_ms / frames_.size();
  {  // mean position NEES (3 dof) over the frames with ground truth
    double sum = 0;
    std::size_t n = 0;
    for (double v : nees_) {
      if (std::isfinite(v)) sum += v, ++n;
    }
    if (n > 0) j["mean_nees_position"] = sum / static_cast<double>(n);
  }
  if (extra.is_object()) j.merge_patch(extra);
  return j;
}

void SlamRecorder::write_metrics(const MonoSlam& slam, const RunSummary& summary, const nlohmann::json& extra) const {
  write_file_atomic(std::filesystem::path(dir_) / "metrics.json", metrics(slam, summary, extra).dump(2) + "\n");
}

}  // namespace parallax::slam
