#pragma once
/// A dataset folder in the EuRoC MAV / ASL layout (layout and conventions in docs/formats.md):
///
///     DIR/mav0/cam0/data.csv       `#timestamp [ns],filename` header, then `<ns>,<name>.png`
///     DIR/mav0/cam0/data/<ns>.png  the images (colour is converted to gray as for TUM)
///     DIR/mav0/cam0/sensor.yaml    camera_model pinhole, intrinsics [fu, fv, cu, cv],
///                                  distortion_model radial-tangential (or none) with
///                                  distortion_coefficients [k1, k2, p1, p2], resolution
///                                  [w, h], T_BS (camera in the body frame, 4×4 row-major)
///     DIR/mav0/state_groundtruth_estimate0/data.csv  optional ground truth: `<ns>,
///                                  p_RS_R x y z [m], q_RS w x y z, …` (the body in the world)
///     DIR/mav0/state_groundtruth_estimate0/sensor.yaml  optional, its T_BS (identity if absent)
///     DIR/camera.pbtxt             optional Parallax camera file: its known_pose makes the
///                                  camera one with a known pose (a human); its intrinsics
///                                  must equal sensor.yaml's
///
/// The camera's ground-truth pose is T_w_c = T_w_S(gt) · T_BS(gt)⁻¹ · T_BS(cam), looked up at
/// each image's stamp (interpolated, Trajectory::lookup). Bad input is a ConfigError naming
/// the file and its line (data.csv rows) or field (sensor.yaml).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "parallax/base/out_file.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/dataset/known_pose.hpp"
#include "parallax/dataset/tum.hpp"

namespace parallax::dataset {

/// What a EuRoC `sensor.yaml` of a camera says.
struct EurocCameraSensor {
  geometry::CameraIntrinsics intrinsics;
  geometry::SE3 T_B_S;  ///< the sensor (camera) in the body frame
  double rate_hz = 0.0;
};

/// Reads a camera's sensor.yaml (ConfigError "<file>: <field>: …", or "<file>:<line>:<col>: …"
/// for YAML syntax errors).
EurocCameraSensor read_euroc_camera_yaml(const std::filesystem::path& path);
/// The T_BS of any sensor.yaml (identity when the file has none).
geometry::SE3 read_euroc_t_bs(const std::filesystem::path& path);
/// `data.csv` of a camera: rows `<ns>,<filename>` (`#` lines skipped); stamps strictly
/// increasing. ListEntry::path is the file name (relative to the `data/` folder).
std::vector<ListEntry> read_euroc_image_list(const std::filesystem::path& path);
/// `state_groundtruth_estimate0/data.csv`: the first 8 columns of each row, `<ns>, p x y z,
/// q w x y z` (more columns — velocity, biases — are allowed and ignored).
std::vector<StampedPose> read_euroc_groundtruth(const std::filesystem::path& path);

class EurocDatasetSource : public FrameSource {
 public:
  struct Options {
    std::string camera = "cam0";        ///< which camera folder of mav0/
    std::filesystem::path camera_file;  ///< default: DIR/camera.pbtxt when present
    Trajectory::LookupOptions groundtruth_lookup;
  };

  explicit EurocDatasetSource(const std::filesystem::path& dir, const Options& options);
  explicit EurocDatasetSource(const std::filesystem::path& dir) : EurocDatasetSource(dir, Options{}) {}

  std::optional<Frame> next() override;
  const config::CameraSpec& camera() const override { return camera_; }
  std::optional<std::int64_t> size() const override { return static_cast<std::int64_t>(images_.size()); }
  std::string describe() const override;
  std::optional<geometry::SE3> first_true_pose() const override;

  const Trajectory& groundtruth() const { return groundtruth_; }  ///< of the camera (T_w_c)
  const EurocCameraSensor& sensor() const { return sensor_; }

 private:
  std::filesystem::path dir_;
  std::filesystem::path cam_dir_;
  Options options_;
  EurocCameraSensor sensor_;
  config::CameraSpec camera_;
  std::vector<ListEntry> images_;
  Trajectory groundtruth_;
  std::optional<KnownPoseLookup> known_pose_;
  std::size_t pos_ = 0;
};

/// Writes a camera's frames as a EuRoC folder (mav0/cam0/…, ground truth of the body frame
/// as state_groundtruth_estimate0). The body frame is the camera moved by T_B_S (camera in
/// body). A camera with a known pose also gets DIR/camera.pbtxt and its reported poses as the
/// TUM trajectory it names (as TumDatasetWriter writes them). Lines are flushed per frame, so
/// an interrupted writer leaves a readable folder; close() finishes it. I/O failures throw
/// IoError naming the file. EuRoC has no depth images.
class EurocDatasetWriter {
 public:
  struct Options {
    geometry::SE3 T_B_S;
    double rate_hz = 20.0;
  };
  EurocDatasetWriter(const std::filesystem::path& dir, const config::CameraSpec& camera, const Options& options);
  EurocDatasetWriter(const std::filesystem::path& dir, const config::CameraSpec& camera)
      : EurocDatasetWriter(dir, camera, Options{}) {}
  ~EurocDatasetWriter();
  EurocDatasetWriter(const EurocDatasetWriter&) = delete;
  EurocDatasetWriter& operator=(const EurocDatasetWriter&) = delete;

  void write(const Frame& frame);
  void close();
  std::int64_t frames_written() const { return count_; }

 private:
  std::filesystem::path dir_;
  Options options_;
  int width_ = 0;
  int height_ = 0;
  OutFile images_;
  OutFile gt_;
  OutFile known_;
  std::int64_t count_ = 0;
  TimestampNs last_stamp_ = 0;
  bool closed_ = false;
};

/// Is `dir` a EuRoC folder (it has mav0/)?
bool is_euroc_folder(const std::filesystem::path& dir);

}  // namespace parallax::dataset
