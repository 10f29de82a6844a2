#pragma once
/// A dataset folder in the TUM RGB-D convention (layout in docs/formats.md):
///
///     DIR/rgb.txt            `timestamp path` per image (`#` comments)
///     DIR/rgb/<stamp>.png    8-bit gray (colour images are converted to gray on reading:
///                            cv::COLOR_BGR2GRAY, Y = 0.299 R + 0.587 G + 0.114 B)
///     DIR/groundtruth.txt    `timestamp tx ty tz qx qy qz qw` (T_w_c), optional
///     DIR/camera.pbtxt       camera file (idl/camera.proto); required unless given explicitly
///     DIR/<known pose file>  for a camera with known pose whose camera file names a TUM
///                            trajectory (e.g. reported_pose.txt of a simulated human)
///     DIR/depth.txt          `timestamp path`, optional
///     DIR/depth/<stamp>.png  16-bit PNG, depth in units of 1/5000 m (TUM scale), 0 = no depth
///                            or DIR/depth/<stamp>.tiff: 32-bit float TIFF, metres (exact)
///
/// Depth images are associated with an rgb stamp by nearest stamp within 0.02 s; ground
/// truth is looked up with Trajectory::lookup (interpolated, see tum.hpp); Frame::known_pose
/// comes from the camera file's known_pose (KnownPoseLookup).
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "parallax/base/image_header.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/dataset/known_pose.hpp"
#include "parallax/dataset/tum.hpp"

namespace parallax::dataset {

/// TUM depth scale: 16-bit depth value = metres × 5000.
inline constexpr double kTumDepthScale = 5000.0;

enum class DepthFormat {
  kPng16,    ///< TUM convention: 16-bit PNG, metres × 5000 (0.2 mm steps, up to 13.1 m)
  kTiff32f,  ///< 32-bit float TIFF in metres (bit-exact)
};

class TumDatasetSource : public FrameSource {
 public:
  struct Options {
    std::filesystem::path camera_file;  ///< default: DIR/camera.pbtxt
    bool load_depth = true;             ///< read depth.txt when present
    Trajectory::LookupOptions groundtruth_lookup;
  };

  /// Reads rgb.txt, groundtruth.txt and depth.txt up front (malformed lines → ConfigError
  /// "<file>:<line>: ..."); images are read lazily by next(): a missing or unreadable image
  /// is a ConfigError naming the image and the rgb.txt line.
  explicit TumDatasetSource(const std::filesystem::path& dir, const Options& options);
  explicit TumDatasetSource(const std::filesystem::path& dir) : TumDatasetSource(dir, Options{}) {}

  std::optional<Frame> next() override;
  const config::CameraSpec& camera() const override { return camera_; }
  std::optional<std::int64_t> size() const override { return static_cast<std::int64_t>(rgb_.size()); }
  std::string describe() const override;
  std::optional<geometry::SE3> first_true_pose() const override;

  const std::vector<ListEntry>& rgb_list() const { return rgb_; }
  const Trajectory& groundtruth() const { return groundtruth_; }

 private:
  std::filesystem::path dir_;
  Options options_;
  config::CameraSpec camera_;
  std::vector<ListEntry> rgb_;
  std::vector<ListEntry> depth_;
  Trajectory groundtruth_;
  std::optional<KnownPoseLookup> known_pose_;
  std::size_t pos_ = 0;
};

/// Writes a camera's frames as a TUM dataset folder (created if needed; existing list files
/// are overwritten). Images are written as `rgb/<stamp>.png`, depth (when enabled and present
/// in the frame) as `depth/<stamp>.png|.tiff`; groundtruth.txt gets a line for every frame
/// with T_w_c. If the camera's known_pose is a groundtruth file (a relative path is relative
/// to DIR), Frame::known_pose of every frame is written to it. close() (or the destructor)
/// finishes the list files. I/O failures (a full disk) throw IoError naming the file.
class TumDatasetWriter {
 public:
  struct Options {
    bool write_depth = false;
    DepthFormat depth_format = DepthFormat::kPng16;
  };

  TumDatasetWriter(const std::filesystem::path& dir, const config::CameraSpec& camera, const Options& options);
  TumDatasetWriter(const std::filesystem::path& dir, const config::CameraSpec& camera)
      : TumDatasetWriter(dir, camera, Options{}) {}
  ~TumDatasetWriter();
  TumDatasetWriter(const TumDatasetWriter&) = delete;
  TumDatasetWriter& operator=(const TumDatasetWriter&) = delete;

  void write(const Frame& frame);
  void close();
  std::int64_t frames_written() const { return count_; }

 private:
  std::filesystem::path dir_;
  Options options_;
  int width_ = 0;
  int height_ = 0;
  // Streamed (docs/formats.md): each frame's lines are flushed once its images are written,
  // so an interrupted writer leaves a dataset of the frames written so far.
  OutFile rgb_;
  OutFile depth_;
  OutFile gt_;
  OutFile known_;
  std::int64_t count_ = 0;
  TimestampNs last_stamp_ = 0;
  bool closed_ = false;
};

/// An image file as CV_8UC1: colour (BGR/BGRA) converted with cv::cvtColor, 16-bit scaled
/// by 1/257. Empty if the file is missing, unreadable or of another type.
cv::Mat read_gray_image(const std::filesystem::path& path);
/// The pixel size a PNG or JPEG file declares in its header, read without decoding it (the
/// first 64 KiB of the file); empty for other formats, a JPEG whose frame header lies beyond
/// that, or an unreadable file. Lets a reader refuse an image of the wrong size before
/// decoding it (a small file can declare a huge image).
std::optional<PixelSize> encoded_image_size(const std::filesystem::path& path);

/// A camera's image, checked: its header's size first (ConfigError at `where` "image … is WxH
/// but <size_source> says …", before decoding), then read as gray; a missing or undecodable
/// file is UnreadableFrame at `where`.
cv::Mat read_camera_image(const std::filesystem::path& image, const geometry::CameraIntrinsics& k,
                          const std::string& where, const std::string& size_source);
/// Encodes in memory (the format from the extension), then writes atomically with every write
/// checked (cv::imwrite does not report a full disk); false if it cannot encode.
bool write_image(const std::filesystem::path& path, const cv::Mat& image);

/// Depth image (CV_32FC1 metres) ↔ file. Reading accepts a 16-bit PNG (TUM scale) or a 32-bit
/// float image (TIFF/EXR, metres); throws std::runtime_error naming the file.
cv::Mat read_depth_image(const std::filesystem::path& path);
void write_depth_image(const std::filesystem::path& path, const cv::Mat& depth_m, DepthFormat format);

}  // namespace parallax::dataset
