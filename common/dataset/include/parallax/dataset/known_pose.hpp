#pragma once
/// The pose of a camera with known pose, from its camera file's `known_pose`: a fixed T_w_c,
/// or a TUM trajectory looked up by timestamp (Trajectory::lookup: interpolated between
/// samples at most max_gap apart, else the nearest within max_time_offset). The covariance
/// is the camera file's.
#include <optional>

#include "parallax/config/camera_file.hpp"
#include "parallax/dataset/tum.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::dataset {

class KnownPoseLookup {
 public:
  /// Loads the trajectory file of a kGroundtruth source (ConfigError "<file>:<line>: ..." if
  /// malformed).
  explicit KnownPoseLookup(const config::KnownPoseSpec& spec);

  /// nullopt when the trajectory has no pose near t.
  std::optional<PoseWithCovariance> at(TimestampNs t) const;
  const config::KnownPoseSpec& spec() const { return spec_; }

 private:
  config::KnownPoseSpec spec_;
  Trajectory trajectory_;
};

}  // namespace parallax::dataset
