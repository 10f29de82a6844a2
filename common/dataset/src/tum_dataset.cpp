#include "parallax/dataset/tum_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;

constexpr TimestampNs kDepthAssociationNs = 20'000'000;  // 0.02 s, as TUM's associate.py

std::string at_line(const fs::path& list, int line) {
  return list.string() + ":" + std::to_string(line);
}

}  // namespace

cv::Mat read_gray_image(const fs::path& path) {
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty()) return raw;
  cv::Mat gray;
  switch (raw.channels()) {
    case 1: gray = raw; break;
    case 3: cv::cvtColor(raw, gray, cv::COLOR_BGR2GRAY); break;
    case 4: cv::cvtColor(raw, gray, cv::COLOR_BGRA2GRAY); break;
    default: return {};
  }
  if (gray.depth() == CV_16U) {
    gray.convertTo(gray, CV_8U, 1.0 / 257.0);
  } else if (gray.depth() != CV_8U) {
    return {};
  }
  return gray;
}

std::optional<PixelSize> encoded_image_size(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::vector<std::uint8_t> head(64 * 1024);
  in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  const auto n = static_cast<std::size_t>(in.gcount());
  if (auto png = png_size(head.data(), n)) return png;
  return jpeg_size(head.data(), n);
}

cv::Mat read_depth_image(const fs::path& path) {
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_ANYDEPTH);
  if (raw.empty()) throw std::runtime_error("depth image '" + path.string() + "' is missing or unreadable");
  if (raw.channels() != 1) throw std::runtime_error("depth image '" + path.string() + "' has more than one channel");
  cv::Mat out;
  if (raw.depth() == CV_16U) {
    raw.convertTo(out, CV_32F, 1.0 / kTumDepthScale);
  } else if (raw.depth() == CV_32F) {
    out = raw;
  } else {
    throw std::runtime_error("depth image '" + path.string() +
                             "' is neither 16-bit (TUM scale 5000/m) nor 32-bit float (m)");
  }
  return out;
}

bool write_image(const fs::path& path, const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(path.extension().string(), image, bytes)) return false;
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  return true;
}

cv::Mat read_camera_image(const fs::path& image, const geometry::CameraIntrinsics& k, const std::string& where,
                          const std::string& size_source) {
  auto wrong_size = [&](std::int64_t w, std::int64_t h) {
    return ConfigError(where, "image '" + image.string() + "' is " + std::to_string(w) + "x" + std::to_string(h) +
                                  " but " + size_source + " says " + std::to_string(k.width) + "x" +
                                  std::to_string(k.height));
  };
  // The header first: an image of the wrong size is refused before it is decoded.
  if (const auto declared = encoded_image_size(image);
      declared && (declared->width != k.width || declared->height != k.height))
    throw wrong_size(declared->width, declared->height);
  cv::Mat gray = read_gray_image(image);
  if (gray.empty()) throw UnreadableFrame(where, "image '" + image.string() + "' is missing or unreadable");
  if (gray.cols != k.width || gray.rows != k.height) throw wrong_size(gray.cols, gray.rows);
  return gray;
}

void write_depth_image(const fs::path& path, const cv::Mat& depth_m, DepthFormat format) {
  if (depth_m.type() != CV_32FC1) throw std::invalid_argument("write_depth_image: depth must be CV_32FC1 metres");
  bool ok = false;
  if (format == DepthFormat::kPng16) {
    cv::Mat d16(depth_m.size(), CV_16UC1);
    for (int r = 0; r < depth_m.rows; ++r) {
      const float* in = depth_m.ptr<float>(r);
      auto* o = d16.ptr<std::uint16_t>(r);
      for (int c = 0; c < depth_m.cols; ++c) {
        const double v = std::isfinite(in[c]) && in[c] > 0 ? std::round(in[c] * kTumDepthScale) : 0.0;
        o[c] = static_cast<std::uint16_t>(std::min(v, 65535.0));  // beyond 13.107 m: saturated
      }
    }
    ok = write_image(path, d16);
  } else {
    ok = write_image(path, depth_m);
  }
  if (!ok) throw std::runtime_error(path.string() + ": cannot write depth image");
}

// ---- reader ---------------------------------------------------------------------------------

TumDatasetSource::TumDatasetSource(const fs::path& dir, const Options& options) : dir_(dir), options_(options) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) throw ConfigError(dir_.string(), "dataset folder does not exist");
  const fs::path camera_file = options_.camera_file.empty() ? dir_ / "camera.pbtxt" : options_.camera_file;
  if (!fs::exists(camera_file, ec)) {
    throw ConfigError(
        camera_file.string(),
        "camera file missing (a TUM folder needs camera.pbtxt with the intrinsics, or pass one explicitly)");
  }
  camera_ = config::load_camera_file(camera_file.string());
  rgb_ = read_file_list(dir_ / "rgb.txt");
  if (fs::exists(dir_ / "groundtruth.txt", ec)) groundtruth_ = Trajectory::load(dir_ / "groundtruth.txt");
  if (options_.load_depth && fs::exists(dir_ / "depth.txt", ec)) depth_ = read_file_list(dir_ / "depth.txt");
  if (camera_.known_pose) known_pose_.emplace(*camera_.known_pose);
}

std::optional<Frame> TumDatasetSource::next() {
  if (pos_ >= rgb_.size()) return std::nullopt;
  const ListEntry& e = rgb_[pos_];
  Frame f;
  f.index = static_cast<std::int64_t>(pos_);
  f.stamp = e.stamp;
  const fs::path image = dir_ / e.path;
  ++pos_;  // a bad frame is consumed: a caller may catch, count it and continue
  f.gray = read_camera_image(image, camera_.intrinsics, at_line(dir_ / "rgb.txt", e.line), "the camera file");
  if (!depth_.empty()) {
    const auto it = std::lower_bound(depth_.begin(), depth_.end(), e.stamp,
                                     [](const ListEntry& d, TimestampNs s) { return d.stamp < s; });
    const ListEntry* best = nullptr;
    if (it != depth_.end()) best = &*it;
    if (it != depth_.begin() && (best == nullptr || e.stamp - (it - 1)->stamp < best->stamp - e.stamp))
      best = &*(it - 1);
    if (best != nullptr && std::abs(best->stamp - e.stamp) <= kDepthAssociationNs) {
      try {
        f.depth = read_depth_image(dir_ / best->path);
      } catch (const std::runtime_error& err) {
        throw UnreadableFrame(at_line(dir_ / "depth.txt", best->line), err.what());
      }
      if (f.depth.size() != f.gray.size()) {
        throw ConfigError(at_line(dir_ / "depth.txt", best->line), "depth image size differs from the rgb image size");
      }
    }
  }
  if (!groundtruth_.empty()) f.T_w_c = groundtruth_.lookup(e.stamp, options_.groundtruth_lookup);
  if (known_pose_) f.known_pose = known_pose_->at(e.stamp);
  return f;
}

std::optional<geometry::SE3> TumDatasetSource::first_true_pose() const {
  if (rgb_.empty() || groundtruth_.empty()) return std::nullopt;
  return groundtruth_.lookup(rgb_.front().stamp, options_.groundtruth_lookup);
}

std::string TumDatasetSource::describe() const {
  return "TUM dataset " + dir_.string() + " (" + std::to_string(rgb_.size()) + " frames" +
         (groundtruth_.empty() ? "" : ", ground truth") + (depth_.empty() ? "" : ", depth") + ")";
}

// ---- writer ---------------------------------------------------------------------------------

TumDatasetWriter::TumDatasetWriter(const fs::path& dir, const config::CameraSpec& camera_in, const Options& options)
    : dir_(dir), options_(options), width_(camera_in.intrinsics.width), height_(camera_in.intrinsics.height) {
  config::CameraSpec camera = camera_in;
  const bool write_known =
      camera.known_pose && camera.known_pose->source == config::KnownPoseSpec::Source::kGroundtruth;
  if (write_known && camera.known_pose->groundtruth.is_relative())
    camera.known_pose->groundtruth = dir_ / camera.known_pose->groundtruth;
  std::error_code ec;
  fs::create_directories(dir_ / "rgb", ec);
  if (ec) throw std::runtime_error((dir_ / "rgb").string() + ": cannot create folder: " + ec.message());
  if (options_.write_depth) {
    fs::create_directories(dir_ / "depth", ec);
    if (ec) throw std::runtime_error((dir_ / "depth").string() + ": cannot create folder: " + ec.message());
  }
  config::save_camera_file((dir_ / "camera.pbtxt").string(), camera);
  auto open = [&](OutFile& out, const char* name, const char* header) {
    out = OutFile::streaming(dir_ / name);
    out << header;
  };
  open(rgb_, "rgb.txt", "# gray images (Parallax, TUM RGB-D convention)\n# timestamp filename\n");
  open(gt_, "groundtruth.txt",
       "# ground truth T_w_c (Parallax, TUM RGB-D convention)\n# timestamp tx ty tz qx qy qz qw\n");
  if (write_known) {
    const fs::path kp = camera.known_pose->groundtruth;
    known_ = OutFile::streaming(kp);
    known_ << "# pose reported by the camera's own sensors, T_w_c (Parallax, TUM convention)\n"
              "# timestamp tx ty tz qx qy qz qw\n";
  }
  if (options_.write_depth) {
    open(depth_, "depth.txt",
         options_.depth_format == DepthFormat::kPng16
             ? "# depth maps: 16-bit PNG, z-depth in metres x 5000 (TUM), 0 = none\n# timestamp filename\n"
             : "# depth maps: 32-bit float TIFF, z-depth in metres\n# timestamp filename\n");
  }
}

TumDatasetWriter::~TumDatasetWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    log().error("TUM writer {}: {}", dir_.string(), e.what());
  }
}

void TumDatasetWriter::write(const Frame& frame) {
  if (closed_) throw std::logic_error("TumDatasetWriter::write after close()");
  if (frame.gray.type() != CV_8UC1 || frame.gray.cols != width_ || frame.gray.rows != height_) {
    throw std::invalid_argument("TumDatasetWriter: frame " + std::to_string(frame.index) + " is not a " +
                                std::to_string(width_) + "x" + std::to_string(height_) + " CV_8UC1 image");
  }
  if (count_ > 0 && frame.stamp <= last_stamp_) {
    throw std::invalid_argument("TumDatasetWriter: frame stamps must be strictly increasing");
  }
  const std::string stamp = format_stamp(frame.stamp);
  const std::string rgb_name = "rgb/" + stamp + ".png";
  if (!write_image(dir_ / rgb_name, frame.gray))
    throw std::runtime_error((dir_ / rgb_name).string() + ": cannot write image");
  rgb_ << stamp << ' ' << rgb_name << '\n';
  if (options_.write_depth && !frame.depth.empty()) {
    const std::string depth_name = "depth/" + stamp + (options_.depth_format == DepthFormat::kPng16 ? ".png" : ".tiff");
    write_depth_image(dir_ / depth_name, frame.depth, options_.depth_format);
    depth_ << stamp << ' ' << depth_name << '\n';
  }
  if (frame.T_w_c) gt_ << format_pose_line({frame.stamp, *frame.T_w_c}) << '\n';
  if (known_.is_open() && frame.known_pose) known_ << format_pose_line({frame.stamp, frame.known_pose->T_w_c}) << '\n';
  for (OutFile* f : {&rgb_, &gt_, &depth_, &known_})
    if (f->is_open()) f->flush();
  last_stamp_ = frame.stamp;
  ++count_;
}

void TumDatasetWriter::close() {
  if (closed_) return;
  closed_ = true;
  for (OutFile* f : {&rgb_, &gt_, &depth_, &known_})
    if (f->is_open()) f->commit();
}

}  // namespace parallax::dataset
