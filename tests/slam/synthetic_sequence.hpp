#pragma once
// A synthetic robot sequence rendered once per test process and shared by the EKF tests
// (the office world of deploy/scenarios/office.pbtxt when it can be loaded, else an equivalent
// world built here with the sim builders), plus a runner that feeds it to MonoSlam.
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/sim/renderer.hpp"
#include "parallax/sim/scenario.hpp"
#include "parallax/slam/landmark_ledger.hpp"
#include "parallax/slam/mono_slam.hpp"

namespace parallax::slam::test {

struct SyntheticSequence {
  sim::Scenario scenario;
  int agent = 0;
  geometry::CameraIntrinsics intrinsics;
  std::vector<cv::Mat> clean;  ///< noise-free renders
  std::vector<cv::Mat> depth;  ///< exact z-depth
  std::vector<geometry::SE3> T_w_c;
  std::vector<TimestampNs> stamps;
  std::vector<KnownPoint> known;  ///< marker corners with their pixels in frame 0
  double distance = 0.0;          ///< camera path length (m)
  double render_seconds = 0.0;
};

/// deploy/scenarios/office.pbtxt's robot (or a built-in equivalent if the file is missing),
/// rendered on first use (`frames` frames; -1: the scenario's count), then cached.
const SyntheticSequence& office_sequence(int frames);

struct RunOptions {
  std::uint64_t seed = 1;  ///< image noise + RANSAC
  bool known_target = true;
  EkfOptions ekf;
  int frames = -1;  ///< -1: all
};

struct RunResult {
  std::vector<geometry::SE3> estimate;
  std::vector<double> nees_position;  ///< per frame, against ground truth (known-target runs)
  bool diverged = false;              ///< non-finite state or position error > 1 m (known target)
  double rmse = 0.0;                  ///< after SE(3) (known target) or Sim(3) alignment
  double scale = 1.0;                 ///< Sim(3) scale
  double mean_nees = 0.0;
  double mean_features_in_view = 0.0;
  double seconds = 0.0;
  double ekf_ms_per_frame = 0.0;                                    ///< mean FrameStats::time_ms
  double predict_ms = 0, search_ms = 0, update_ms = 0, map_ms = 0;  ///< means
  double max_position_error = 0.0;
  SlamCounters counters;
  std::vector<LandmarkRecord> landmarks;  ///< the run's LandmarkLedger, with true depths
};

RunResult run_sequence(const SyntheticSequence& seq, const RunOptions& options, MonoSlam** keep = nullptr);

}  // namespace parallax::slam::test
