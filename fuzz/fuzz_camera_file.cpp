// Camera files (common/config/src/camera_file.cpp): load_camera_file() on a fuzzed file (the
// scratch folder holds a valid TUM trajectory `groundtruth.txt` for known_pose.groundtruth).
// Bad input must be a ConfigError. A file that loads is saved and must load again.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/camera_file.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  parallax::fuzz::quiet();
  const auto& dir = parallax::fuzz::scratch_dir("camera_file");
  parallax::fuzz::write_file(dir / "groundtruth.txt", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0.1 0 0 0 1\n");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto& dir = parallax::fuzz::scratch_dir("camera_file");
  const std::string in = (dir / "camera.pbtxt").string(), out = (dir / "saved.pbtxt").string();
  parallax::fuzz::write_file(in, parallax::fuzz::as_text(data, size));
  parallax::config::CameraSpec spec;
  try {
    spec = parallax::config::load_camera_file(in);
  } catch (const parallax::ConfigError&) {
    return 0;
  }
  parallax::config::save_camera_file(out, spec);
  (void)parallax::config::load_camera_file(out);  // a ConfigError here escapes: a finding
  return 0;
}
