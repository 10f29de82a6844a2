// The CSV files of `parallax match` (common/dataset/src/features_csv.cpp): every input is
// parsed as a features file (robot camera 640x480 at a fixed pose) and as a patches file
// (for features with ids 0..15). Bad input must be a ConfigError.
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dataset/features_csv.hpp"

namespace {

using namespace parallax;

const geometry::Camera& camera() {
  static const geometry::Camera cam([] {
    geometry::CameraIntrinsics k;
    k.width = 640;
    k.height = 480;
    k.fx = k.fy = 500;
    k.cx = 319.5;
    k.cy = 239.5;
    return k;
  }());
  return cam;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(fuzz::as_text(data, size));
  const geometry::SE3 T_w_c(Quat(Eigen::AngleAxisd(0.3, Vec3::UnitY())), Vec3(1, 2, 3));
  try {
    std::istringstream in(text);
    const auto features = dataset::parse_features_csv(in, "features.csv", camera(), T_w_c);
    for (const auto& f : features) {
      if (!f.inverse_depth.allFinite() || !std::isfinite(f.inverse_depth_cov(5, 5))) __builtin_trap();
    }
  } catch (const ConfigError&) {
  }
  RobotKeyframe robot;
  for (int i = 0; i < 16; ++i) robot.features.emplace_back().id = i;
  try {
    std::istringstream in(text);
    const int side = dataset::parse_patches_csv(in, "patches.csv", robot);
    for (const auto& f : robot.features) {
      for (const auto* p : {&f.patch, &f.patch_half, &f.patch_quarter})
        if (!p->empty() && p->size() != static_cast<std::size_t>(side * side)) __builtin_trap();
    }
  } catch (const ConfigError&) {
  }
  return 0;
}
