#pragma once
/// Frame sources: where the images of a camera come from. Implementations:
///  * TumDatasetSource (tum_dataset.hpp) — a folder in the TUM RGB-D convention;
///  * SyntheticSource (synthetic_source.hpp) — one camera of a scenario rendered by
///    parallax::sim (the built-in default source of every command);
///  * VideoSource (video_source.hpp) — a video file or a live camera through cv::VideoCapture.
/// Sources throw ConfigError for bad input (naming file and line) and std::runtime_error for
/// I/O failures; next() returns nullopt at the end of the sequence. One frame that cannot be
/// read (its image missing, truncated or undecodable) is UnreadableFrame, and is consumed:
/// next_readable() skips and counts such frames.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/config/camera_file.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::dataset {

struct Frame {
  std::int64_t index = 0;  ///< 0-based position in the sequence
  TimestampNs stamp = 0;
  cv::Mat gray;                        ///< CV_8UC1, width × height of the camera
  cv::Mat depth;                       ///< CV_32FC1, z-depth in metres (0 = unknown); empty when not available
  std::optional<geometry::SE3> T_w_c;  ///< ground-truth pose, when known
  /// For a camera with known pose (camera file `known_pose`; a simulated human): the pose its
  /// own sensors report, with covariance — what a human node publishes. Not ground truth.
  std::optional<PoseWithCovariance> known_pose;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  /// The next frame, or nullopt at the end of the sequence.
  virtual std::optional<Frame> next() = 0;
  /// Intrinsics, distortion and (for a camera with known pose) its pose source.
  virtual const config::CameraSpec& camera() const = 0;
  /// Number of frames when known in advance.
  virtual std::optional<std::int64_t> size() const { return std::nullopt; }
  /// One line for logs ("TUM dataset /data/fr1_xyz (798 frames)").
  virtual std::string describe() const = 0;
  /// The true pose of the first frame, when the source knows it before reading it (a dataset
  /// with ground truth at its first stamp).
  virtual std::optional<geometry::SE3> first_true_pose() const { return std::nullopt; }
};

/// One frame of a sequence could not be read; the source has consumed it and can go on.
class UnreadableFrame : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

/// source.next(), skipping the frames it cannot read: each is passed to `on_skip` (its
/// message, naming file and line) and counted in `*skipped`. Any other error propagates.
std::optional<Frame> next_readable(FrameSource& source, std::int64_t* skipped,
                                   const std::function<void(const std::string&)>& on_skip = {});

}  // namespace parallax::dataset
