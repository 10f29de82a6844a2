// The TUM RGB-D readers (common/dataset/src/tum.cpp, tum_dataset.cpp): every input is read
// as a trajectory (groundtruth.txt) and as a file list, and as the rgb.txt of a dataset
// folder (camera.pbtxt 8x6, one image rgb/1.png, groundtruth.txt the input too) whose first
// frames are read. Bad input must be a ConfigError. A trajectory that reads is written and
// read again, and looked up at its stamps.
#include <cstdint>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dataset/tum.hpp"
#include "parallax/dataset/tum_dataset.hpp"

namespace {

using namespace parallax;
namespace fs = std::filesystem;

const fs::path& dataset_dir() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::scratch_dir("tum") / "dataset";
    fs::create_directories(d / "rgb");
    fuzz::write_file(d / "camera.pbtxt",
                     "name: \"fuzz\"\nintrinsics { width: 8 height: 6 fx: 10 fy: 10 cx: 3.5 cy: 2.5 }\n");
    if (!cv::imwrite((d / "rgb" / "1.png").string(), cv::Mat(6, 8, CV_8UC1, cv::Scalar(77)))) __builtin_trap();
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet();
  (void)dataset_dir();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto text = fuzz::as_text(data, size);
  (void)dataset::parse_stamp(text.substr(0, 32));
  const fs::path& dir = dataset_dir();
  const fs::path traj = fuzz::scratch_dir("tum") / "trajectory.txt";
  fuzz::write_file(traj, text);
  try {
    const auto poses = dataset::read_trajectory(traj);
    const dataset::Trajectory t(poses);
    for (const auto& p : poses) {
      if (!t.lookup(p.stamp)) __builtin_trap();  // an exact stamp is always found
      (void)t.lookup(p.stamp + 1'000'000);
      (void)t.lookup(p.stamp - 1'000'000);
    }
    const fs::path again = fuzz::scratch_dir("tum") / "again.txt";
    dataset::write_trajectory(again, poses, "fuzz");
    if (dataset::read_trajectory(again).size() != poses.size()) __builtin_trap();
  } catch (const ConfigError&) {
  }
  try {
    (void)dataset::read_file_list(traj);
  } catch (const ConfigError&) {
  }
  fuzz::write_file(dir / "rgb.txt", text);
  fuzz::write_file(dir / "groundtruth.txt", text);
  try {
    dataset::TumDatasetSource::Options options;
    options.load_depth = false;
    dataset::TumDatasetSource source(dir, options);
    for (int i = 0; i < 3; ++i) {
      try {
        if (!source.next()) break;
      } catch (const ConfigError&) {
      }
    }
  } catch (const ConfigError&) {
  }
  return 0;
}
