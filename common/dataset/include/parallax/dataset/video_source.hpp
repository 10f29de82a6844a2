#pragma once
/// Frames from a video file or a live camera through cv::VideoCapture. Colour frames are
/// converted to gray. No ground truth, no depth.
///
/// Timestamps: for a file, the frame's position in the stream (CAP_PROP_POS_MSEC) when the
/// backend reports increasing positions, otherwise index / fps (fps from the container,
/// 30 if unknown); for a live camera, steady-clock time since the source was opened.
#include <chrono>
#include <memory>

#include "parallax/dataset/frame_source.hpp"

namespace cv {
class VideoCapture;
}

namespace parallax::dataset {

class VideoSource : public FrameSource {
 public:
  /// `what`: a video file path, or a decimal camera index ("0") for a live camera.
  /// The camera file gives the intrinsics; a frame of another size is a ConfigError.
  /// Throws ConfigError if the file/camera cannot be opened.
  VideoSource(const std::string& what, const config::CameraSpec& camera);
  ~VideoSource() override;

  std::optional<Frame> next() override;
  const config::CameraSpec& camera() const override { return camera_; }
  std::optional<std::int64_t> size() const override;
  std::string describe() const override;
  bool live() const { return live_; }

 private:
  std::string what_;
  config::CameraSpec camera_;
  std::unique_ptr<cv::VideoCapture> cap_;
  bool live_ = false;
  double fps_ = 30.0;
  std::int64_t index_ = 0;
  TimestampNs last_stamp_ = -1;
  bool use_index_time_ = false;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace parallax::dataset
