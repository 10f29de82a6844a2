// The EuRoC readers (common/dataset/src/euroc.cpp): every input is read as a camera's
// sensor.yaml, as a camera's data.csv and as a ground-truth data.csv, and as the sensor.yaml
// and data.csv of a dataset folder (mav0/cam0 with one 8x6 image) whose first frames are
// read. Bad input must be a ConfigError; a ground truth that reads is looked up at its stamps.
#include <cstdint>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dataset/euroc.hpp"

namespace {

using namespace parallax;
namespace fs = std::filesystem;

const char* kSensorYaml =
    "sensor_type: camera\nresolution: [8, 6]\ncamera_model: pinhole\nintrinsics: [10, 10, 3.5, 2.5]\n"
    "distortion_model: radial-tangential\ndistortion_coefficients: [0.01, 0, 0, 0]\n";

const fs::path& dataset_dir() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::scratch_dir("euroc") / "dataset";
    fs::create_directories(d / "mav0" / "cam0" / "data");
    fs::create_directories(d / "mav0" / "state_groundtruth_estimate0");
    if (!cv::imwrite((d / "mav0" / "cam0" / "data" / "1.png").string(), cv::Mat(6, 8, CV_8UC1, cv::Scalar(77))))
      __builtin_trap();
    return d;
  }();
  return dir;
}

void read_frames(const fs::path& dir) {
  try {
    dataset::EurocDatasetSource source(dir);
    for (int i = 0; i < 3; ++i) {
      try {
        if (!source.next()) break;
      } catch (const ConfigError&) {
      }
    }
  } catch (const ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet();
  (void)dataset_dir();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto text = fuzz::as_text(data, size);
  const fs::path file = fuzz::scratch_dir("euroc") / "input";
  fuzz::write_file(file, text);
  try {
    (void)dataset::read_euroc_camera_yaml(file);
  } catch (const ConfigError&) {
  }
  try {
    (void)dataset::read_euroc_image_list(file);
  } catch (const ConfigError&) {
  }
  try {
    const dataset::Trajectory t(dataset::read_euroc_groundtruth(file));
    for (const auto& p : t.poses()) {
      if (!t.lookup(p.stamp)) __builtin_trap();  // an exact stamp is always found
    }
  } catch (const ConfigError&) {
  }
  const fs::path& dir = dataset_dir();
  const fs::path cam = dir / "mav0" / "cam0";
  // The input as sensor.yaml (with a valid image list), then as data.csv and ground truth.
  fuzz::write_file(cam / "sensor.yaml", text);
  fuzz::write_file(cam / "data.csv", "#timestamp [ns],filename\n1,1.png\n");
  read_frames(dir);
  fuzz::write_file(cam / "sensor.yaml", kSensorYaml);
  fuzz::write_file(cam / "data.csv", text);
  fuzz::write_file(dir / "mav0" / "state_groundtruth_estimate0" / "data.csv", text);
  read_frames(dir);
  return 0;
}
