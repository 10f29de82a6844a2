#include "parallax/dataset/euroc.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dataset/tum_dataset.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;

std::string at_line(const fs::path& file, int line) {
  return file.string() + ":" + std::to_string(line);
}

// ---- sensor.yaml --------------------------------------------------------------------------

constexpr std::uintmax_t kMaxYamlBytes = 1 << 20;

YAML::Node load_yaml(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw ConfigError(path.string(), "file missing (a EuRoC sensor.yaml)");
  // A sensor.yaml is a few hundred bytes; a huge one is not one (and is not parsed).
  if (const auto size = fs::file_size(path, ec); ec || size > kMaxYamlBytes)
    throw ConfigError(path.string(), "larger than " + std::to_string(kMaxYamlBytes) + " bytes: not a sensor.yaml");
  try {
    YAML::Node root = YAML::LoadFile(path.string());
    if (!root.IsMap()) throw ConfigError(path.string(), "not a YAML mapping (a EuRoC sensor.yaml)");
    return root;
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path.string(), e.mark.line + 1, e.mark.column + 1, e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path.string(), e.what());
  }
}

/// A number field (a YAML scalar); ConfigError "<file>: <field>: …" otherwise.
double number(const YAML::Node& node, const fs::path& file, const std::string& field) {
  double v = 0.0;
  if (!node.IsScalar()) throw ConfigError(file.string(), field + ": must be a number");
  const std::string& s = node.Scalar();
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v))
    throw ConfigError(file.string(), field + ": '" + s + "' is not a finite number");
  return v;
}

/// A sequence of exactly n numbers (n < 0: any length).
std::vector<double> numbers(const YAML::Node& node, const fs::path& file, const std::string& field, int n) {
  if (!node) throw ConfigError(file.string(), field + ": missing");
  if (!node.IsSequence()) throw ConfigError(file.string(), field + ": must be a list of numbers");
  if (n >= 0 && static_cast<int>(node.size()) != n)
    throw ConfigError(file.string(), field + ": must have " + std::to_string(n) + " numbers (has " +
                                         std::to_string(node.size()) + ")");
  std::vector<double> out;
  for (std::size_t i = 0; i < node.size(); ++i)
    out.push_back(number(node[i], file, field + "[" + std::to_string(i) + "]"));
  return out;
}

std::string text(const YAML::Node& root, const fs::path& file, const std::string& field) {
  const YAML::Node n = root[field];
  if (!n) throw ConfigError(file.string(), field + ": missing");
  if (!n.IsScalar()) throw ConfigError(file.string(), field + ": must be a string");
  return n.Scalar();
}

/// T_BS: {rows: 4, cols: 4, data: [16 numbers, row-major]}, a rigid transform.
geometry::SE3 t_bs(const YAML::Node& root, const fs::path& file) {
  const YAML::Node t = root["T_BS"];
  if (!t) return {};
  if (!t.IsMap()) throw ConfigError(file.string(), "T_BS: must be a mapping with rows, cols and data");
  if (t["rows"] && number(t["rows"], file, "T_BS.rows") != 4) throw ConfigError(file.string(), "T_BS.rows: must be 4");
  if (t["cols"] && number(t["cols"], file, "T_BS.cols") != 4) throw ConfigError(file.string(), "T_BS.cols: must be 4");
  const auto d = numbers(t["data"], file, "T_BS.data", 16);
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = d[static_cast<std::size_t>(4 * r + c)];
  const Mat3 R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-4 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw ConfigError(file.string(),
                      "T_BS.data: not a rigid transform (rotation not orthonormal, or last row not 0 0 0 1)");
  return geometry::SE3(R, Vec3(M.topRightCorner<3, 1>()));
}

// ---- data.csv -----------------------------------------------------------------------------

std::vector<std::string_view> split_commas(std::string_view s) {
  std::vector<std::string_view> out;
  for (;;) {
    const std::size_t comma = s.find(',');
    std::string_view f = s.substr(0, comma);
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t' || f.back() == '\r')) f.remove_suffix(1);
    out.push_back(f);
    if (comma == std::string_view::npos) return out;
    s.remove_prefix(comma + 1);
  }
}

/// Calls fn(fields, line) for every row that is neither blank nor a `#` comment.
template <class Fn>
void for_each_row(const fs::path& path, Fn&& fn) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path.string(), "cannot open file (missing or unreadable)");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    fn(split_commas(line), n);
  }
  if (in.bad()) throw ConfigError(path.string(), "read error");
}

TimestampNs parse_ns(std::string_view s, const fs::path& file, int line) {
  TimestampNs v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size() || v < 0 || v / 1'000'000'000 >= kMaxStampSeconds)
    throw ConfigError(at_line(file, line), "timestamp '" + std::string(s) + "' is not a non-negative integer of ns");
  return v;
}

double parse_number(std::string_view s, const fs::path& file, int line, int column) {
  double v = 0.0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v))
    throw ConfigError(at_line(file, line),
                      "column " + std::to_string(column) + ": '" + std::string(s) + "' is not a finite number");
  return v;
}

std::string num(double v) {
  return fmt::format("{}", v);  // shortest round-trip
}

void write_sensor_yaml(const fs::path& path, const std::string& comment, const geometry::SE3& T_B_S,
                       const std::string& body) {
  const Mat4 M = T_B_S.matrix();
  std::string t = "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t += num(M(r, c)) + (r == 3 && c == 3 ? "]\n" : c == 3 ? ",\n         " : ", ");
  write_file_atomic(
      path, "# General sensor definitions.\n" + comment + "\n# Sensor extrinsics wrt. the body-frame.\n" + t + body);
}

bool same(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a));
}

/// The camera file's intrinsics must be sensor.yaml's: names the first field that differs.
void check_same_intrinsics(const geometry::CameraIntrinsics& file_k, const geometry::CameraIntrinsics& yaml_k,
                           const fs::path& camera_file, const fs::path& yaml) {
  std::string field;
  if (file_k.width != yaml_k.width || file_k.height != yaml_k.height)
    field = "width/height";
  else if (!same(file_k.fx, yaml_k.fx) || !same(file_k.fy, yaml_k.fy))
    field = "fx/fy";
  else if (!same(file_k.cx, yaml_k.cx) || !same(file_k.cy, yaml_k.cy))
    field = "cx/cy";
  else if (file_k.model != yaml_k.model)
    field = "distortion model";
  else
    for (std::size_t i = 0; i < file_k.distortion.size() && field.empty(); ++i)
      if (!same(file_k.distortion[i], yaml_k.distortion[i])) field = "distortion[" + std::to_string(i) + "]";
  if (!field.empty())
    throw ConfigError(camera_file.string(), "intrinsics: " + field + " differs from " + yaml.string() +
                                                " (the camera file of a EuRoC folder may only add a known pose)");
}

}  // namespace

// ---- readers ------------------------------------------------------------------------------

EurocCameraSensor read_euroc_camera_yaml(const fs::path& path) {
  const YAML::Node root = load_yaml(path);
  EurocCameraSensor s;
  if (root["sensor_type"] && text(root, path, "sensor_type") != "camera")
    throw ConfigError(path.string(), "sensor_type: '" + root["sensor_type"].Scalar() + "' is not a camera");
  if (const std::string model = text(root, path, "camera_model"); model != "pinhole")
    throw ConfigError(path.string(), "camera_model: '" + model + "' is not supported (only pinhole)");
  const auto res = numbers(root["resolution"], path, "resolution", 2);
  const auto k = numbers(root["intrinsics"], path, "intrinsics", 4);
  auto& in = s.intrinsics;
  if (res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]) || res[0] < 1 || res[1] < 1 || res[0] > 65535 ||
      res[1] > 65535)
    throw ConfigError(path.string(), "resolution: must be two positive whole numbers (width, height)");
  in.width = static_cast<int>(res[0]);
  in.height = static_cast<int>(res[1]);
  in.fx = k[0];
  in.fy = k[1];
  in.cx = k[2];
  in.cy = k[3];
  const std::string dm = root["distortion_model"] ? text(root, path, "distortion_model") : "none";
  if (dm == "radial-tangential" || dm == "radtan") {
    const auto d = numbers(root["distortion_coefficients"], path, "distortion_coefficients", -1);
    if (d.size() != 4 && d.size() != 5)
      throw ConfigError(path.string(), "distortion_coefficients: radial-tangential needs k1, k2, p1, p2 [, k3] (has " +
                                           std::to_string(d.size()) + ")");
    in.model = geometry::DistortionModel::kRadTan;
    for (std::size_t i = 0; i < d.size(); ++i) in.distortion[i] = d[i];
  } else if (dm == "none") {
    in.model = geometry::DistortionModel::kNone;
  } else {
    throw ConfigError(path.string(), "distortion_model: '" + dm + "' is not supported (radial-tangential or none)");
  }
  if (const std::string bad = in.validate(); !bad.empty()) {
    // validate() names the intrinsics' own fields; say which sensor.yaml field holds it.
    const bool focal_or_centre =
        bad.rfind("fx", 0) == 0 || bad.rfind("fy", 0) == 0 || bad.rfind("cx", 0) == 0 || bad.rfind("cy", 0) == 0;
    const bool size = bad.rfind("width", 0) == 0 || bad.rfind("height", 0) == 0;
    throw ConfigError(path.string(), std::string(focal_or_centre ? "intrinsics"
                                                 : size          ? "resolution"
                                                                 : "distortion_coefficients") +
                                         ": " + bad);
  }
  if (root["rate_hz"]) s.rate_hz = number(root["rate_hz"], path, "rate_hz");
  s.T_B_S = t_bs(root, path);
  return s;
}

geometry::SE3 read_euroc_t_bs(const fs::path& path) {
  return t_bs(load_yaml(path), path);
}

std::vector<ListEntry> read_euroc_image_list(const fs::path& path) {
  std::vector<ListEntry> out;
  for_each_row(path, [&](const std::vector<std::string_view>& f, int line) {
    if (f.size() != 2) throw ConfigError(at_line(path, line), "expected 2 columns: timestamp [ns],filename");
    const TimestampNs t = parse_ns(f[0], path, line);
    if (!out.empty() && t <= out.back().stamp)
      throw ConfigError(at_line(path, line), "timestamps must be strictly increasing");
    if (f[1].empty() || f[1].find('/') != std::string_view::npos)
      throw ConfigError(at_line(path, line), "filename must be a file name in data/");
    out.push_back({t, std::string(f[1]), line});
  });
  return out;
}

std::vector<StampedPose> read_euroc_groundtruth(const fs::path& path) {
  std::vector<StampedPose> out;
  for_each_row(path, [&](const std::vector<std::string_view>& f, int line) {
    if (f.size() < 8)
      throw ConfigError(
          at_line(path, line),
          "expected at least 8 columns: timestamp, p_RS_R x y z, q_RS w x y z (has " + std::to_string(f.size()) + ")");
    const TimestampNs t = parse_ns(f[0], path, line);
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = parse_number(f[static_cast<std::size_t>(i + 1)], path, line, i + 2);
    const Quat q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 0.01)
      throw ConfigError(at_line(path, line), "quaternion q_RS has norm " + num(q.norm()) + " (must be 1)");
    if (!out.empty() && t <= out.back().stamp)
      throw ConfigError(at_line(path, line), "timestamps must be strictly increasing");
    out.push_back({t, geometry::SE3(q, Vec3(v[0], v[1], v[2]))});
  });
  return out;
}

bool is_euroc_folder(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "mav0", ec);
}

// ---- source -------------------------------------------------------------------------------

EurocDatasetSource::EurocDatasetSource(const fs::path& dir, const Options& options)
    : dir_(dir), cam_dir_(dir / "mav0" / options.camera), options_(options) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) throw ConfigError(dir_.string(), "dataset folder does not exist");
  if (!fs::is_directory(cam_dir_, ec))
    throw ConfigError(cam_dir_.string(), "camera folder missing (a EuRoC folder has mav0/" + options.camera + "/)");
  sensor_ = read_euroc_camera_yaml(cam_dir_ / "sensor.yaml");
  camera_.name = options.camera;
  camera_.intrinsics = sensor_.intrinsics;
  const fs::path camera_file = options.camera_file.empty() ? dir_ / "camera.pbtxt" : options.camera_file;
  if (!options.camera_file.empty() || fs::exists(camera_file, ec)) {
    config::CameraSpec file = config::load_camera_file(camera_file.string());
    check_same_intrinsics(file.intrinsics, sensor_.intrinsics, camera_file, cam_dir_ / "sensor.yaml");
    camera_.known_pose = file.known_pose;
    if (!file.name.empty()) camera_.name = file.name;
  }
  images_ = read_euroc_image_list(cam_dir_ / "data.csv");
  const fs::path gt_dir = dir_ / "mav0" / "state_groundtruth_estimate0";
  if (fs::exists(gt_dir / "data.csv", ec)) {
    const geometry::SE3 T_B_Sgt =
        fs::exists(gt_dir / "sensor.yaml", ec) ? read_euroc_t_bs(gt_dir / "sensor.yaml") : geometry::SE3();
    // The ground-truth sensor's pose in the world → the body's → the camera's.
    const geometry::SE3 T_Sgt_c = T_B_Sgt.inverse() * sensor_.T_B_S;
    auto poses = read_euroc_groundtruth(gt_dir / "data.csv");
    for (auto& p : poses) p.T_w_c = p.T_w_c * T_Sgt_c;
    groundtruth_ = Trajectory(std::move(poses));
  }
  if (camera_.known_pose) known_pose_.emplace(*camera_.known_pose);
}

std::optional<Frame> EurocDatasetSource::next() {
  if (pos_ >= images_.size()) return std::nullopt;
  const ListEntry& e = images_[pos_];
  Frame f;
  f.index = static_cast<std::int64_t>(pos_);
  f.stamp = e.stamp;
  ++pos_;  // a bad frame is consumed: a caller may catch, count it and continue
  f.gray = read_camera_image(cam_dir_ / "data" / e.path, camera_.intrinsics, at_line(cam_dir_ / "data.csv", e.line),
                             "sensor.yaml");
  if (!groundtruth_.empty()) f.T_w_c = groundtruth_.lookup(e.stamp, options_.groundtruth_lookup);
  if (known_pose_) f.known_pose = known_pose_->at(e.stamp);
  return f;
}

std::optional<geometry::SE3> EurocDatasetSource::first_true_pose() const {
  if (images_.empty() || groundtruth_.empty()) return std::nullopt;
  return groundtruth_.lookup(images_.front().stamp, options_.groundtruth_lookup);
}

std::string EurocDatasetSource::describe() const {
  return "EuRoC dataset " + dir_.string() + " (" + options_.camera + ", " + std::to_string(images_.size()) + " frames" +
         (groundtruth_.empty() ? "" : ", ground truth") + ")";
}

// ---- writer -------------------------------------------------------------------------------

EurocDatasetWriter::EurocDatasetWriter(const fs::path& dir, const config::CameraSpec& camera_in, const Options& options)
    : dir_(dir), options_(options), width_(camera_in.intrinsics.width), height_(camera_in.intrinsics.height) {
  const auto& k = camera_in.intrinsics;
  if (k.model == geometry::DistortionModel::kCiveraRadial)
    throw ConfigError(camera_in.name, "EuRoC has no Civera radial distortion model (radial-tangential or none)");
  const fs::path cam = dir_ / "mav0" / "cam0";
  const fs::path gt = dir_ / "mav0" / "state_groundtruth_estimate0";
  std::error_code ec;
  for (const fs::path& d : {cam / "data", gt}) {
    fs::create_directories(d, ec);
    if (ec) throw std::runtime_error(d.string() + ": cannot create folder: " + ec.message());
  }
  std::string body = "\n# Camera specific definitions.\nrate_hz: " + num(options_.rate_hz) + "\nresolution: [" +
                     std::to_string(k.width) + ", " + std::to_string(k.height) +
                     "]\ncamera_model: pinhole\nintrinsics: [" + num(k.fx) + ", " + num(k.fy) + ", " + num(k.cx) +
                     ", " + num(k.cy) + "] #fu, fv, cu, cv\n";
  if (k.model == geometry::DistortionModel::kRadTan) {
    body += "distortion_model: radial-tangential\ndistortion_coefficients: [" + num(k.distortion[0]) + ", " +
            num(k.distortion[1]) + ", " + num(k.distortion[2]) + ", " + num(k.distortion[3]);
    if (k.distortion[4] != 0.0) body += ", " + num(k.distortion[4]);
    body += "]\n";
  } else {
    body += "distortion_model: none\n";
  }
  write_sensor_yaml(cam / "sensor.yaml",
                    "sensor_type: camera\ncomment: Parallax camera '" + camera_in.name + "' (simulated)\n",
                    options_.T_B_S, body);
  write_sensor_yaml(gt / "sensor.yaml",
                    "sensor_type: visual-inertial\ncomment: ground truth of the body frame (Parallax, simulated)\n",
                    geometry::SE3(), "");
  images_ = OutFile::streaming(cam / "data.csv");
  images_ << "#timestamp [ns],filename\n";
  gt_ = OutFile::streaming(gt / "data.csv");
  gt_ << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n";
  if (camera_in.known_pose) {
    config::CameraSpec spec = camera_in;
    const bool trajectory = spec.known_pose->source == config::KnownPoseSpec::Source::kGroundtruth;
    if (trajectory && spec.known_pose->groundtruth.is_relative())
      spec.known_pose->groundtruth = dir_ / spec.known_pose->groundtruth;
    config::save_camera_file((dir_ / "camera.pbtxt").string(), spec);
    if (trajectory) {
      known_ = OutFile::streaming(spec.known_pose->groundtruth);
      known_ << "# pose reported by the camera's own sensors, T_w_c (Parallax, TUM convention)\n"
                "# timestamp tx ty tz qx qy qz qw\n";
    }
  }
}

EurocDatasetWriter::~EurocDatasetWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    log().error("EuRoC writer {}: {}", dir_.string(), e.what());
  }
}

void EurocDatasetWriter::write(const Frame& frame) {
  if (closed_) throw std::logic_error("EurocDatasetWriter::write after close()");
  if (frame.gray.type() != CV_8UC1 || frame.gray.cols != width_ || frame.gray.rows != height_) {
    throw std::invalid_argument("EurocDatasetWriter: frame " + std::to_string(frame.index) + " is not a " +
                                std::to_string(width_) + "x" + std::to_string(height_) + " CV_8UC1 image");
  }
  if (frame.stamp < 0 || (count_ > 0 && frame.stamp <= last_stamp_))
    throw std::invalid_argument("EurocDatasetWriter: frame stamps must be non-negative and strictly increasing");
  const std::string name = std::to_string(frame.stamp) + ".png";
  const fs::path image = dir_ / "mav0" / "cam0" / "data" / name;
  if (!write_image(image, frame.gray)) throw std::runtime_error(image.string() + ": cannot write image");
  images_ << std::to_string(frame.stamp) << ',' << name << '\n';
  if (frame.T_w_c) {
    const geometry::SE3 T_w_b = *frame.T_w_c * options_.T_B_S.inverse();
    const Quat& q = T_w_b.quaternion();
    const Vec3& p = T_w_b.translation();
    gt_ << fmt::format("{},{},{},{},{},{},{},{}\n", frame.stamp, p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  }
  if (known_.is_open() && frame.known_pose) known_ << format_pose_line({frame.stamp, frame.known_pose->T_w_c}) << '\n';
  for (OutFile* f : {&images_, &gt_, &known_})
    if (f->is_open()) f->flush();
  last_stamp_ = frame.stamp;
  ++count_;
}

void EurocDatasetWriter::close() {
  if (closed_) return;
  closed_ = true;
  for (OutFile* f : {&images_, &gt_, &known_})
    if (f->is_open()) f->commit();
}

}  // namespace parallax::dataset
