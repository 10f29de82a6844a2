#include "parallax/dataset/video_source.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "parallax/base/errors.hpp"

namespace parallax::dataset {
namespace {

bool is_index(const std::string& s) {
  return !s.empty() && s.size() < 4 && s.find_first_not_of("0123456789") == std::string::npos;
}

}  // namespace

VideoSource::VideoSource(const std::string& what, const config::CameraSpec& camera)
    : what_(what), camera_(camera), cap_(std::make_unique<cv::VideoCapture>()), live_(is_index(what)) {
  const bool opened = live_ ? cap_->open(std::stoi(what)) : cap_->open(what);
  if (!opened || !cap_->isOpened()) {
    throw ConfigError(what, live_ ? "cannot open live camera with this index"
                                  : "cannot open video file (missing, unreadable or unsupported codec)");
  }
  if (live_) {
    cap_->set(cv::CAP_PROP_FRAME_WIDTH, camera_.intrinsics.width);
    cap_->set(cv::CAP_PROP_FRAME_HEIGHT, camera_.intrinsics.height);
  }
  const double fps = cap_->get(cv::CAP_PROP_FPS);
  if (std::isfinite(fps) && fps > 0 && fps < 1000) fps_ = fps;
  t0_ = std::chrono::steady_clock::now();
}

VideoSource::~VideoSource() = default;

std::optional<std::int64_t> VideoSource::size() const {
  if (live_) return std::nullopt;
  const double n = cap_->get(cv::CAP_PROP_FRAME_COUNT);
  if (!(std::isfinite(n) && n > 0)) return std::nullopt;
  return static_cast<std::int64_t>(n);
}

std::optional<Frame> VideoSource::next() {
  cv::Mat img;
  if (!cap_->read(img) || img.empty()) return std::nullopt;
  Frame f;
  f.index = index_++;
  if (img.channels() == 3) {
    cv::cvtColor(img, f.gray, cv::COLOR_BGR2GRAY);
  } else if (img.channels() == 4) {
    cv::cvtColor(img, f.gray, cv::COLOR_BGRA2GRAY);
  } else {
    f.gray = img;
  }
  if (f.gray.depth() != CV_8U) f.gray.convertTo(f.gray, CV_8U);
  const auto& k = camera_.intrinsics;
  if (f.gray.cols != k.width || f.gray.rows != k.height) {
    throw ConfigError(what_, "frame " + std::to_string(f.index) + " is " + std::to_string(f.gray.cols) + "x" +
                                 std::to_string(f.gray.rows) + " but the camera file says " + std::to_string(k.width) +
                                 "x" + std::to_string(k.height));
  }
  if (live_) {
    f.stamp = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0_).count();
  } else {
    TimestampNs t = -1;
    if (!use_index_time_) {
      const double ms = cap_->get(cv::CAP_PROP_POS_MSEC);
      if (std::isfinite(ms) && ms >= 0) t = static_cast<TimestampNs>(std::llround(ms * 1e6));
      if (t <= last_stamp_ && f.index > 0) use_index_time_ = true;  // backend gives no usable positions
    }
    if (use_index_time_ || t < 0) t = static_cast<TimestampNs>(std::llround(static_cast<double>(f.index) * 1e9 / fps_));
    if (t <= last_stamp_) t = last_stamp_ + 1;
    f.stamp = t;
  }
  last_stamp_ = f.stamp;
  return f;
}

std::string VideoSource::describe() const {
  return std::string(live_ ? "live camera " : "video file ") + what_ + " (" + std::to_string(camera_.intrinsics.width) +
         "x" + std::to_string(camera_.intrinsics.height) + ", " + std::to_string(fps_) + " fps)";
}

}  // namespace parallax::dataset
