// EuRoC MAV / ASL folders: the real layout read (a sensor.yaml and CSV headers as the EuRoC
// datasets ship them), ground truth composed with T_BS and interpolated at the camera's stamps,
// the writer/reader round trip, and bad input named by file and row or field.
#include <filesystem>
#include <fstream>
#include <random>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/config/camera_file.hpp"
#include "parallax/dataset/euroc.hpp"
#include "parallax/dataset/open_source.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path fresh_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / info->test_suite_name() / info->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

template <class Fn>
std::string config_error_of(Fn&& fn) {
  try {
    fn();
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError";
  return "";
}

// cam0/sensor.yaml of the EuRoC MH_01_easy sequence, as it ships (comments and all).
const char* kEurocCam0Yaml = R"(# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";

const char* kGtHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x [m "
    "s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
    "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";

constexpr TimestampNs kT0 = 1403636579763555584;  // MH_01's first camera stamp

/// The body's true pose at t: a constant rotation, a constant velocity (so that linear
/// interpolation between ground-truth samples is exact).
geometry::SE3 body_pose(TimestampNs t) {
  const double s = static_cast<double>(t - kT0) * 1e-9;
  return geometry::SE3(Quat(Eigen::AngleAxisd(0.3, Vec3(0.2, 1.0, 0.1).normalized())),
                       Vec3(4.6 + 0.5 * s, -1.8 - 0.25 * s, 0.8 + 0.1 * s));
}

/// A EuRoC folder as the datasets ship it: 752×480 images at 20 Hz, ground truth at 200 Hz
/// with its 17 columns, starting 3 ms before the first image.
fs::path write_real_layout(const fs::path& dir, int images) {
  const fs::path cam = dir / "mav0" / "cam0";
  write_text(cam / "sensor.yaml", kEurocCam0Yaml);
  std::string csv = "#timestamp [ns],filename\n";
  std::mt19937 rng(7);
  for (int i = 0; i < images; ++i) {
    const TimestampNs t = kT0 + i * 50'000'000LL;
    cv::Mat img(480, 752, CV_8UC1);
    cv::randu(img, 0, 255);
    fs::create_directories(cam / "data");
    cv::imwrite((cam / "data" / (std::to_string(t) + ".png")).string(), img);
    csv += std::to_string(t) + "," + std::to_string(t) + ".png\r\n";  // EuRoC's CSVs end lines with CRLF
  }
  write_text(cam / "data.csv", csv);
  std::string gt = kGtHeader;
  for (TimestampNs t = kT0 - 3'000'000; t < kT0 + images * 50'000'000LL; t += 5'000'000) {
    const auto T = body_pose(t);
    const Quat& q = T.quaternion();
    const Vec3& p = T.translation();
    gt += fmt::format("{},{},{},{},{},{},{},{},0.5,-0.25,0.1,-0.0022,0.0208,0.0758,-0.0124,0.1022,0.0930\n", t, p.x(),
                      p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  }
  write_text(dir / "mav0" / "state_groundtruth_estimate0" / "data.csv", gt);
  return dir;
}

TEST(Euroc, ReadsTheRealLayout) {
  const fs::path dir = write_real_layout(fresh_dir(), 5);
  EurocDatasetSource src(dir);
  const auto& k = src.camera().intrinsics;
  EXPECT_EQ(k.width, 752);
  EXPECT_EQ(k.height, 480);
  EXPECT_DOUBLE_EQ(k.fx, 458.654);
  EXPECT_DOUBLE_EQ(k.fy, 457.296);
  EXPECT_DOUBLE_EQ(k.cx, 367.215);
  EXPECT_DOUBLE_EQ(k.cy, 248.375);
  EXPECT_EQ(k.model, geometry::DistortionModel::kRadTan);
  EXPECT_DOUBLE_EQ(k.distortion[0], -0.28340811);
  EXPECT_DOUBLE_EQ(k.distortion[3], 1.76187114e-05);
  EXPECT_DOUBLE_EQ(k.distortion[4], 0.0);
  EXPECT_DOUBLE_EQ(src.sensor().rate_hz, 20.0);
  EXPECT_NEAR(src.sensor().T_B_S.translation().x(), -0.0216401454975, 1e-12);
  EXPECT_FALSE(src.camera().known_pose);
  ASSERT_EQ(src.size(), 5);
  EXPECT_THAT(src.describe(), HasSubstr("EuRoC dataset"));

  // T_BS as the 4×4 of the file, to compose the expected camera pose independently.
  const Mat4 M = (Mat4() << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
                  0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797, 0.999660727178,
                  0.00981073058949, 0, 0, 0, 1)
                     .finished();
  int n = 0;
  while (auto f = src.next()) {
    EXPECT_EQ(f->stamp, kT0 + n * 50'000'000LL);
    EXPECT_EQ(f->gray.cols, 752);
    ASSERT_TRUE(f->T_w_c) << "frame " << n;
    const Mat4 expected = body_pose(f->stamp).matrix() * M;  // T_w_c = T_w_b · T_BS
    EXPECT_LT((f->T_w_c->matrix() - expected).cwiseAbs().maxCoeff(), 1e-6) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, 5);
}

config::CameraSpec distorted_camera() {
  config::CameraSpec c;
  c.name = "cam";
  c.intrinsics.width = 80;
  c.intrinsics.height = 60;
  c.intrinsics.fx = 61.25;
  c.intrinsics.fy = 60.1;
  c.intrinsics.cx = 39.7;
  c.intrinsics.cy = 29.2;
  c.intrinsics.model = geometry::DistortionModel::kRadTan;
  c.intrinsics.distortion = {-0.1, 0.01, 1e-4, -2e-4, 0.003};
  return c;
}

TEST(Euroc, WriterRoundTripKeepsImagesIntrinsicsAndCameraPoses) {
  const fs::path dir = fresh_dir();
  const config::CameraSpec cam = distorted_camera();
  EurocDatasetWriter::Options o;
  o.T_B_S = geometry::SE3(Quat(Eigen::AngleAxisd(1.2, Vec3(0.3, -0.5, 0.8).normalized())), Vec3(0.05, -0.02, 0.1));
  o.rate_hz = 15;
  std::vector<Frame> frames;
  {
    EurocDatasetWriter w(dir, cam, o);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 6; ++i) {
      Frame f;
      f.index = i;
      f.stamp = 1'000'000'000LL + i * 66'666'667LL;
      f.gray = cv::Mat(60, 80, CV_8UC1);
      cv::randu(f.gray, 0, 255);
      f.T_w_c = geometry::SE3::exp((Vec6() << u(rng), u(rng), u(rng), u(rng), u(rng), u(rng)).finished());
      w.write(f);
      frames.push_back(f);
    }
    w.close();
    EXPECT_EQ(w.frames_written(), 6);
  }
  EXPECT_FALSE(fs::exists(dir / "camera.pbtxt")) << "a camera without known pose needs no camera file";
  EurocDatasetSource src(dir);
  ASSERT_TRUE(src.first_true_pose());  // known before the first frame is read (a robot starts there)
  EXPECT_LT((src.first_true_pose()->matrix() - frames[0].T_w_c->matrix()).cwiseAbs().maxCoeff(), 1e-12);
  const auto& k = src.camera().intrinsics;
  EXPECT_EQ(k.width, 80);
  EXPECT_EQ(k.fx, 61.25);
  EXPECT_EQ(k.fy, 60.1);
  EXPECT_EQ(k.cx, 39.7);
  EXPECT_EQ(k.model, geometry::DistortionModel::kRadTan);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(k.distortion[i], cam.intrinsics.distortion[i]) << i;
  EXPECT_EQ(src.sensor().rate_hz, 15);
  EXPECT_LT((src.sensor().T_B_S.matrix() - o.T_B_S.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  for (const Frame& w : frames) {
    const auto r = src.next();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->stamp, w.stamp);
    EXPECT_EQ(cv::norm(r->gray, w.gray, cv::NORM_INF), 0.0);
    ASSERT_TRUE(r->T_w_c);
    EXPECT_LT((r->T_w_c->matrix() - w.T_w_c->matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_FALSE(src.next());
  EXPECT_EQ(open_frame_source(dir.string())->describe(), src.describe());
}

TEST(Euroc, AKnownPoseCameraKeepsItsReportedPoses) {
  const fs::path dir = fresh_dir();
  config::CameraSpec cam = distorted_camera();
  config::KnownPoseSpec kp;
  kp.source = config::KnownPoseSpec::Source::kGroundtruth;
  kp.groundtruth = "reported_pose.txt";
  kp.cov = 1e-4 * Mat6::Identity();
  cam.known_pose = kp;
  std::vector<geometry::SE3> reported;
  {
    EurocDatasetWriter w(dir, cam);
    for (int i = 0; i < 4; ++i) {
      Frame f;
      f.index = i;
      f.stamp = i * 50'000'000LL;
      f.gray = cv::Mat(60, 80, CV_8UC1, cv::Scalar(10 * i));
      f.T_w_c = geometry::SE3(Quat::Identity(), Vec3(i, 0, 0));
      f.known_pose = PoseWithCovariance{geometry::SE3(Quat::Identity(), Vec3(i + 0.01, 0.02, 0)), kp.cov};
      reported.push_back(f.known_pose->T_w_c);
      w.write(f);
    }
  }
  ASSERT_TRUE(fs::exists(dir / "camera.pbtxt"));
  EurocDatasetSource src(dir);
  ASSERT_TRUE(src.camera().known_pose);
  for (const auto& want : reported) {
    const auto f = src.next();
    ASSERT_TRUE(f && f->known_pose);
    EXPECT_LT((f->known_pose->T_w_c.translation() - want.translation()).norm(), 1e-12);
    EXPECT_LT((f->known_pose->cov - kp.cov).cwiseAbs().maxCoeff(), 1e-15);
  }

  // A camera file whose intrinsics disagree with sensor.yaml: named.
  config::CameraSpec other = cam;
  other.intrinsics.fx = 70;
  config::save_camera_file((dir / "camera.pbtxt").string(), other);
  EXPECT_THAT(config_error_of([&] { EurocDatasetSource s(dir); }),
              HasSubstr("camera.pbtxt: intrinsics: fx/fy differs from"));
}

TEST(Euroc, BadSensorYamlIsNamedByFileAndField) {
  const fs::path dir = write_real_layout(fresh_dir(), 1);
  const fs::path yaml = dir / "mav0" / "cam0" / "sensor.yaml";
  const std::string good = kEurocCam0Yaml;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    write_text(yaml, t.replace(at, from.size(), to));
    return config_error_of([&] { EurocDatasetSource s(dir); });
  };
  EXPECT_THAT(with("intrinsics: [458.654, 457.296, 367.215, 248.375]", "intrinsics: [458.654, 457.296, 367.215]"),
              HasSubstr("sensor.yaml: intrinsics: must have 4 numbers (has 3)"));
  EXPECT_THAT(with("intrinsics: [458.654,", "intrinsics: [fast,"), HasSubstr("intrinsics[0]: 'fast' is not a finite"));
  EXPECT_THAT(with("intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\n", ""),
              HasSubstr("sensor.yaml: intrinsics: missing"));
  EXPECT_THAT(with("radial-tangential", "equidistant"), HasSubstr("distortion_model: 'equidistant' is not supported"));
  EXPECT_THAT(with("camera_model: pinhole", "camera_model: omni"), HasSubstr("camera_model: 'omni' is not supported"));
  EXPECT_THAT(with("resolution: [752, 480]", "resolution: [752.5, 480]"), HasSubstr("resolution: must be two"));
  EXPECT_THAT(with("0.999557249008, 0.0149672133247", "0.5, 0.0149672133247"),
              HasSubstr("T_BS.data: not a rigid transform"));
  EXPECT_THAT(with("458.654, 457.296", "-458.654, 457.296"),
              HasSubstr("sensor.yaml: intrinsics: fx must be a positive"));
  // YAML syntax: file, line and column.
  EXPECT_THAT(with("resolution: [752, 480]", "resolution: [752, 480"), HasSubstr("sensor.yaml:"));
  fs::remove(yaml);
  EXPECT_THAT(config_error_of([&] { EurocDatasetSource s(dir); }), HasSubstr("sensor.yaml: file missing"));
}

TEST(Euroc, BadCsvRowsAreNamedByFileAndLine) {
  const fs::path dir = write_real_layout(fresh_dir(), 3);
  const fs::path csv = dir / "mav0" / "cam0" / "data.csv";
  const fs::path gt = dir / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const std::string t0 = std::to_string(kT0), t1 = std::to_string(kT0 + 50'000'000LL);
  auto error_with = [&](const fs::path& file, const std::string& text) {
    write_text(file, text);
    return config_error_of([&] { EurocDatasetSource s(dir); });
  };
  const std::string header = "#timestamp [ns],filename\n";
  EXPECT_THAT(error_with(csv, header + t0 + "," + t0 + ".png,extra\n"),
              HasSubstr("data.csv:2: expected 2 columns: timestamp [ns],filename"));
  EXPECT_THAT(error_with(csv, header + t0 + "," + t0 + ".png\n1.5e9," + t1 + ".png\n"),
              HasSubstr("data.csv:3: timestamp '1.5e9' is not a non-negative integer of ns"));
  EXPECT_THAT(error_with(csv, header + t1 + "," + t1 + ".png\n" + t0 + "," + t0 + ".png\n"),
              HasSubstr("data.csv:3: timestamps must be strictly increasing"));
  EXPECT_THAT(error_with(csv, header + t0 + ",../" + t0 + ".png\n"), HasSubstr("data.csv:2: filename must be"));
  write_text(csv, header + t0 + "," + t0 + ".png\n");
  EXPECT_THAT(error_with(gt, std::string(kGtHeader) + t0 + ",1,2,3,1,0,0\n"),
              HasSubstr("state_groundtruth_estimate0/data.csv:2: expected at least 8 columns"));
  EXPECT_THAT(error_with(gt, std::string(kGtHeader) + t0 + ",1,2,3,0.5,0,0,0\n"),
              HasSubstr("state_groundtruth_estimate0/data.csv:2: quaternion q_RS has norm 0.5"));
  EXPECT_THAT(error_with(gt, std::string(kGtHeader) + t0 + ",1,nan,3,1,0,0,0\n"),
              HasSubstr("data.csv:2: column 3: 'nan' is not a finite number"));
}

TEST(Euroc, AnImageOfTheWrongSizeIsNamedWithItsRow) {
  const fs::path dir = write_real_layout(fresh_dir(), 2);
  const fs::path image = dir / "mav0" / "cam0" / "data" / (std::to_string(kT0 + 50'000'000LL) + ".png");
  cv::imwrite(image.string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
  EurocDatasetSource src(dir);
  EXPECT_TRUE(src.next());
  EXPECT_THAT(config_error_of([&] { src.next(); }), HasSubstr("data.csv:3: image '"));
}

TEST(Euroc, NotAEurocFolderIsReadAsTum) {
  const fs::path dir = fresh_dir();
  EXPECT_FALSE(is_euroc_folder(dir));
  EXPECT_THAT(config_error_of([&] { open_dataset_folder(dir.string()); }), HasSubstr("camera.pbtxt"));
  fs::create_directories(dir / "mav0");
  EXPECT_TRUE(is_euroc_folder(dir));
  EXPECT_THAT(config_error_of([&] { open_dataset_folder(dir.string()); }),
              HasSubstr("camera folder missing (a EuRoC folder has mav0/cam0/)"));
}

}  // namespace
}  // namespace parallax::dataset
