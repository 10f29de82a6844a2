#pragma once
/// Writers of a SLAM output folder (docs/run_folder.md): trajectory.txt, groundtruth.txt,
/// map.csv, landmarks.csv, convergence.csv, frames.csv, metrics.json. Used by `parallax slam`
/// and by the robot agent process.
///
/// The per-frame logs (trajectory.txt, groundtruth.txt, frames.csv) are streamed: a row per
/// accepted frame, handed to the kernel as it is produced, so a killed process leaves every
/// frame it processed. The other files are written atomically at the end (write()), and
/// metrics.json also whenever write_metrics() is called (the robot: every 2 s). Any I/O
/// failure (a full disk) throws IoError naming the file.
///
/// Ground truth (when the frame source has it): the true pose of each frame, and the exact
/// depth map, from which each new landmark gets its true depth along the birth ray
/// (z·|(x, y, 1)| at the rounded birth pixel) and its true position T_w_c,gt · (z·(x, y, 1)).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "parallax/base/out_file.hpp"
#include "parallax/slam/landmark_ledger.hpp"
#include "parallax/slam/mono_slam.hpp"

namespace parallax::slam {

/// True if the (2r+1)² window of the CV_32FC1 z-depth map around (u, v) crosses an occlusion
/// boundary (neighbouring pixels whose depths differ by > 5 %) or holds no depth: a corner
/// there is the junction of two surfaces, and "the exact depth at the birth pixel" would pick
/// one of them arbitrarily. The recorder gives such landmarks no ground truth (gt_* = nan in
/// landmarks.csv / map.csv) and counts them in metrics.json `landmarks_gt_undefined`.
bool spans_depth_discontinuity(const cv::Mat& depth, int u, int v, int r);

struct RunSummary {
  std::string agent = "robot";
  std::string mode = "solo";  ///< "solo" or "coop"
  std::int64_t keyframes_sent = 0;
  std::int64_t messages_rejected = 0;
  double duration_s = 0.0;
};

class SlamRecorder {
 public:
  /// Creates `out_dir` (and parents) and starts trajectory.txt and frames.csv. Throws
  /// std::runtime_error if it cannot.
  explicit SlamRecorder(std::string out_dir, double converged_sigma_ratio = ekf::EkfOptions{}.converged_sigma_ratio);

  /// Call after every MonoSlam::process_frame (accepted or not); streams the frame's rows. T_w_c_gt and depth (CV_32FC1
  /// z-depth, may be empty) are optional ground truth; the depth sets the landmarks' true depth.
  void on_frame(const MonoSlam& slam, const FrameStats& stats, const std::optional<geometry::SE3>& T_w_c_gt,
                const cv::Mat& depth);
  /// Call after every MonoSlam::apply_cooperative.
  void on_cooperative(const MonoSlam& slam) { ledger_.on_cooperative(slam); }
  /// Call for every keyframe sent, with the frame's ground truth (keyframe_truth.csv): the true
  /// 3-D point of each feature's pixel at that frame (the point the matcher must find; a
  /// tracked patch can have drifted from its birth point), nan on an occlusion boundary.
  void on_keyframe(const MonoSlam& slam, const RobotKeyframe& kf, const std::optional<geometry::SE3>& T_w_c_gt,
                   const cv::Mat& depth);

  /// Finishes the streamed files and writes every other one. `extra` is merged into
  /// metrics.json (e.g. bytes_sent, latency_ms). Call once, at the end.
  void write(const MonoSlam& slam, const RunSummary& summary, const nlohmann::json& extra = {});
  /// metrics.json alone (atomically), e.g. periodically while running.
  void write_metrics(const MonoSlam& slam, const RunSummary& summary, const nlohmann::json& extra = {}) const;
  nlohmann::json metrics(const MonoSlam& slam, const RunSummary& summary, const nlohmann::json& extra = {}) const;

  const LandmarkLedger& ledger() const { return ledger_; }

  const std::string& out_dir() const { return dir_; }
  const std::vector<FrameStats>& frames() const { return frames_; }

 private:
  void log_frame(const MonoSlam& slam, const FrameStats& stats, const std::optional<geometry::SE3>& T_w_c_gt);

  std::string dir_;
  OutFile trajectory_;   ///< trajectory.txt (streamed)
  OutFile groundtruth_;  ///< groundtruth.txt (streamed; opened at the first frame with truth)
  OutFile frames_csv_;   ///< frames.csv (streamed)
  LandmarkLedger ledger_;
  std::vector<FrameStats> frames_;
  std::vector<double> nees_;  ///< per frame, position NEES against the truth (nan without)
  std::map<FeatureId, Vec3> gt_points_;
  struct KeyframeTruth {
    KeyframeSeq seq;
    FeatureId id;
    Vec2 uv;
    Vec3 p_gt;
  };
  std::vector<KeyframeTruth> keyframe_truth_;
  long long gt_undefined_ = 0;  ///< landmarks born on an occlusion boundary (no ground truth)
};

}  // namespace parallax::slam
