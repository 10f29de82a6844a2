#pragma once
/// The camera file (`camera.pbtxt`, schema idl/camera.proto, format in docs/formats.md):
/// intrinsics, distortion and, for a camera with known pose, its pose source. This header is
/// protobuf-free; the proto converters are in proto_convert.hpp.
#include <filesystem>
#include <optional>
#include <string>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax::config {

/// Where the pose of a camera with known pose comes from.
struct KnownPoseSpec {
  enum class Source { kFixed, kGroundtruth };
  Source source = Source::kFixed;
  geometry::SE3 T_w_c;                ///< kFixed: the constant pose
  std::filesystem::path groundtruth;  ///< kGroundtruth: TUM file of T_w_c (resolved path)
  Mat6 cov = Mat6::Zero();            ///< over [δp; δθ] (see geometry/se3.hpp)
  double max_time_offset_s = 0.02;    ///< groundtruth lookup: nearest-sample tolerance
  double max_gap_s = 0.1;             ///< groundtruth lookup: largest gap interpolated over
};

struct CameraSpec {
  std::string name;
  geometry::CameraIntrinsics intrinsics;
  std::optional<KnownPoseSpec> known_pose;
};

/// Load and validate a camera file. Throws ConfigError naming the file and the field
/// (e.g. "camera.pbtxt: intrinsics.fx: must be > 0 (got 0)", or a non-unit quaternion at
/// "known_pose.fixed.rotation"). A groundtruth path is resolved against the file's folder
/// and must exist.
CameraSpec load_camera_file(const std::string& path);

/// Write a camera file. A groundtruth path inside the file's folder is written relative to it.
void save_camera_file(const std::string& path, const CameraSpec& spec);

}  // namespace parallax::config
