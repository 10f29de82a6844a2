// TUM text files, the dataset writer/reader round trip, ground-truth lookup, bad input.
#include <filesystem>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/dataset/tum.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

fs::path fresh_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / info->test_suite_name() / info->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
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

config::CameraSpec small_camera() {
  config::CameraSpec c;
  c.name = "test";
  c.intrinsics.width = 64;
  c.intrinsics.height = 48;
  c.intrinsics.fx = c.intrinsics.fy = 50;
  c.intrinsics.cx = 31.5;
  c.intrinsics.cy = 23.5;
  return c;
}

TEST(Stamp, ParsesExactly) {
  EXPECT_EQ(parse_stamp("1305031102.175304"), 1305031102175304000LL);
  EXPECT_EQ(parse_stamp("0.000000001"), 1);
  EXPECT_EQ(parse_stamp("12"), 12'000'000'000LL);
  EXPECT_EQ(parse_stamp(".5"), 500'000'000LL);
  EXPECT_EQ(parse_stamp("-1.25"), -1'250'000'000LL);
  EXPECT_FALSE(parse_stamp("1.0000000001"));  // 10 decimals
  EXPECT_FALSE(parse_stamp("1e3"));
  EXPECT_FALSE(parse_stamp("abc"));
  EXPECT_FALSE(parse_stamp(""));
  EXPECT_FALSE(parse_stamp("."));
}

// A 10-digit second count times 10⁹ overflowed int64 (UB; a wrapped, negative stamp), and
// two far-apart stamps overflowed Trajectory::lookup's differences: stamps are kept below
// kMaxStampSeconds (2⁶² ns) in magnitude.
TEST(Stamp, TenDigitSecondsBeyondTheRangeAreRejected) {
  EXPECT_FALSE(parse_stamp("9999999999.999999999"));
  EXPECT_FALSE(parse_stamp("-9223372037"));
  EXPECT_FALSE(parse_stamp("4611686018"));
  EXPECT_EQ(parse_stamp("4611686017.999999999"), 4'611'686'017'999'999'999LL);
  EXPECT_EQ(parse_stamp("-4611686017"), -4'611'686'017'000'000'000LL);
  const auto dir = fresh_dir();
  write_text(dir / "gt.txt", "-4611686017 0 0 0 0 0 0 1\n4611686017 1 0 0 0 0 0 1\n");
  const Trajectory t(read_trajectory(dir / "gt.txt"));
  EXPECT_FALSE(t.lookup(0).has_value());  // 146 years from either sample
  EXPECT_TRUE(t.lookup(4'611'686'017'000'000'000LL).has_value());
  write_text(dir / "bad.txt", "1 0 0 0 0 0 0 1\n9999999999.5 0 0 0 0 0 0 1\n");
  EXPECT_THAT([&] { read_trajectory(dir / "bad.txt"); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("bad.txt:2: bad timestamp '9999999999.5'")));
}

TEST(Stamp, FormatParseRoundTrip) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 1000; ++i) {
    const auto t = static_cast<TimestampNs>(rng() % 4'000'000'000'000'000'000ULL) - 2'000'000'000'000'000'000LL;
    EXPECT_EQ(parse_stamp(format_stamp(t)), t) << format_stamp(t);
  }
  EXPECT_EQ(format_stamp(1'500'000'000), "1.500000000");
  EXPECT_EQ(format_stamp(-1), "-0.000000001");
}

TEST(FileList, CommentsBlankLinesAndLineNumbers) {
  const auto dir = fresh_dir();
  write_text(dir / "rgb.txt", "# color images\n# timestamp filename\n\n1.0 rgb/a.png\n  1.5\trgb/b.png  \n");
  const auto l = read_file_list(dir / "rgb.txt");
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].stamp, 1'000'000'000);
  EXPECT_EQ(l[0].path, "rgb/a.png");
  EXPECT_EQ(l[0].line, 4);
  EXPECT_EQ(l[1].stamp, 1'500'000'000);
  EXPECT_EQ(l[1].path, "rgb/b.png");
  EXPECT_EQ(l[1].line, 5);
}

TEST(FileList, MalformedLinesNameFileAndLine) {
  const auto dir = fresh_dir();
  const fs::path f = dir / "rgb.txt";
  write_text(f, "# x\n1.0 a.png\n2.0\n");
  EXPECT_THAT(config_error_of([&] { read_file_list(f); }), StartsWith(f.string() + ":3: expected 'timestamp path'"));
  write_text(f, "1.0 a.png\nx.5 b.png\n");
  EXPECT_THAT(config_error_of([&] { read_file_list(f); }), StartsWith(f.string() + ":2: bad timestamp 'x.5'"));
  write_text(f, "2.0 a.png\n1.0 b.png\n");
  EXPECT_THAT(config_error_of([&] { read_file_list(f); }), StartsWith(f.string() + ":2: timestamp 1.0 is not after"));
  EXPECT_THAT(config_error_of([&] { read_file_list(dir / "missing.txt"); }),
              StartsWith((dir / "missing.txt").string() + ": cannot open"));
}

TEST(Trajectory, MalformedLinesNameFileAndLine) {
  const auto dir = fresh_dir();
  const fs::path f = dir / "groundtruth.txt";
  write_text(f, "# gt\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0\n");
  EXPECT_THAT(config_error_of([&] { read_trajectory(f); }),
              StartsWith(f.string() + ":3: expected 'timestamp tx ty tz qx qy qz qw'"));
  write_text(f, "1.0 0 0 zero 0 0 0 1\n");
  EXPECT_THAT(config_error_of([&] { read_trajectory(f); }), StartsWith(f.string() + ":1: bad tz 'zero'"));
  write_text(f, "1.0 0 0 0 0 0 0 2\n");
  EXPECT_THAT(config_error_of([&] { read_trajectory(f); }),
              StartsWith(f.string() + ":1: quaternion (qx qy qz qw) has norm 2"));
  write_text(f, "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n");
  EXPECT_THAT(config_error_of([&] { read_trajectory(f); }), StartsWith(f.string() + ":2: timestamp 1.0 is not after"));
}

TEST(Trajectory, TumQuaternionOrderAndRoundTrip) {
  const auto dir = fresh_dir();
  // qx qy qz qw order: a 90° rotation about z is (0, 0, sin 45°, cos 45°).
  write_text(dir / "gt.txt", "1.0 1 2 3 0 0 0.70710678118654752 0.70710678118654752\n");
  const auto p = read_trajectory(dir / "gt.txt");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_LT((p[0].T_w_c * Vec3(1, 0, 0) - Vec3(1, 3, 3)).norm(), 1e-12);
  std::vector<StampedPose> poses;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 50; ++i) {
    poses.push_back({1'000'000'000LL + i * 33'333'333LL, geometry::SE3(geometry::quat_exp(Vec3(n(rng), n(rng), n(rng))),
                                                                       Vec3(n(rng), n(rng), n(rng)) * 10)});
  }
  write_trajectory(dir / "rt.txt", poses, "test");
  const auto back = read_trajectory(dir / "rt.txt");
  ASSERT_EQ(back.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(back[i].stamp, poses[i].stamp);
    EXPECT_LT((back[i].T_w_c.translation() - poses[i].T_w_c.translation()).norm(), 1e-9);
    EXPECT_LT(back[i].T_w_c.quaternion().angularDistance(poses[i].T_w_c.quaternion()), 1e-9);
  }
}

TEST(Trajectory, LookupInterpolatesWithinGapAndFallsBackToNearest) {
  const geometry::SE3 a(Quat::Identity(), Vec3(0, 0, 0));
  const geometry::SE3 b(geometry::quat_exp(Vec3(0, 0, 0.2)), Vec3(1, 0, 0));
  const geometry::SE3 c(Quat::Identity(), Vec3(5, 0, 0));
  const Trajectory tr({{0, a}, {100'000'000, b}, {1'000'000'000, c}});  // gaps 0.1 s, 0.9 s
  Trajectory::LookupOptions opt;
  opt.max_gap_s = 0.1;
  opt.max_time_offset_s = 0.02;
  // Exact stamps.
  EXPECT_LT((tr.lookup(100'000'000, opt)->translation() - Vec3(1, 0, 0)).norm(), 1e-15);
  // Interpolated at 25 %: translation 0.25, rotation angle 0.05 about z.
  const auto q = tr.lookup(25'000'000, opt);
  ASSERT_TRUE(q);
  EXPECT_LT((q->translation() - Vec3(0.25, 0, 0)).norm(), 1e-12);
  EXPECT_NEAR(geometry::quat_log(q->quaternion()).z(), 0.05, 1e-12);
  // In the 0.9 s gap: nearest within 0.02 s, else nothing.
  EXPECT_LT((tr.lookup(115'000'000, opt)->translation() - Vec3(1, 0, 0)).norm(), 1e-15);
  EXPECT_FALSE(tr.lookup(500'000'000, opt));
  EXPECT_LT((tr.lookup(990'000'000, opt)->translation() - Vec3(5, 0, 0)).norm(), 1e-15);
  // Before the first / after the last sample.
  EXPECT_TRUE(tr.lookup(-20'000'000, opt));
  EXPECT_FALSE(tr.lookup(-21'000'000, opt));
  EXPECT_FALSE(tr.lookup(1'021'000'000, opt));
}

/// Deterministic random frames: noise images, depth with sub-0.1 mm detail, poses.
std::vector<Frame> make_frames(int n, const config::CameraSpec& cam) {
  std::vector<Frame> frames;
  cv::RNG rng(42);
  for (int i = 0; i < n; ++i) {
    Frame f;
    f.index = i;
    f.stamp = 1'700'000'000'000'000'000LL + i * 33'333'333LL;
    f.gray.create(cam.intrinsics.height, cam.intrinsics.width, CV_8UC1);
    rng.fill(f.gray, cv::RNG::UNIFORM, 0, 256);
    f.depth.create(cam.intrinsics.height, cam.intrinsics.width, CV_32FC1);
    rng.fill(f.depth, cv::RNG::UNIFORM, 0.3, 9.0);
    f.depth.at<float>(0, 0) = 0.0f;  // no depth
    f.T_w_c = geometry::SE3(geometry::quat_exp(Vec3(0.1 * i, -0.05 * i, 0.3)), Vec3(0.01 * i, 1.0 / 3.0, -0.2 * i));
    frames.push_back(f);
  }
  return frames;
}

TEST(TumDataset, WriteReadRoundTripPng16Depth) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  const auto frames = make_frames(5, cam);
  {
    TumDatasetWriter w(dir / "seq", cam, {.write_depth = true, .depth_format = DepthFormat::kPng16});
    for (const auto& f : frames) w.write(f);
    EXPECT_EQ(w.frames_written(), 5);
  }
  TumDatasetSource src(dir / "seq");
  EXPECT_EQ(src.size(), 5);
  EXPECT_EQ(src.camera().intrinsics.fx, cam.intrinsics.fx);
  EXPECT_EQ(src.camera().intrinsics.width, 64);
  for (const auto& f : frames) {
    const auto g = src.next();
    ASSERT_TRUE(g);
    EXPECT_EQ(g->index, f.index);
    EXPECT_EQ(g->stamp, f.stamp);
    ASSERT_EQ(g->gray.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(g->gray, f.gray, cv::NORM_INF), 0.0);  // bit-exact
    ASSERT_TRUE(g->T_w_c);
    EXPECT_LT((g->T_w_c->translation() - f.T_w_c->translation()).norm(), 1e-9);
    EXPECT_LT(g->T_w_c->quaternion().angularDistance(f.T_w_c->quaternion()), 1e-9);
    ASSERT_EQ(g->depth.type(), CV_32FC1);
    // TUM 16-bit depth quantises to 1/5000 m: error ≤ 0.1 mm (plus float rounding).
    EXPECT_LE(cv::norm(g->depth, f.depth, cv::NORM_INF), 0.5 / kTumDepthScale + 1e-6);
    EXPECT_EQ(g->depth.at<float>(0, 0), 0.0f);
  }
  EXPECT_FALSE(src.next());
}

TEST(TumDataset, WriteReadRoundTripFloatDepthIsExact) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  const auto frames = make_frames(2, cam);
  {
    TumDatasetWriter w(dir / "seq", cam, {.write_depth = true, .depth_format = DepthFormat::kTiff32f});
    for (const auto& f : frames) w.write(f);
  }
  TumDatasetSource src(dir / "seq");
  // The first true pose is known before the first frame is read (a dataset robot starts there).
  ASSERT_TRUE(src.first_true_pose());
  ASSERT_TRUE(frames[0].T_w_c);
  EXPECT_LT((src.first_true_pose()->matrix() - frames[0].T_w_c->matrix()).cwiseAbs().maxCoeff(), 1e-12);
  for (const auto& f : frames) {
    const auto g = src.next();
    ASSERT_TRUE(g);
    EXPECT_EQ(cv::norm(g->depth, f.depth, cv::NORM_INF), 0.0);
  }
}

TEST(TumDataset, ReadsColourImagesAsGrayAndWithoutOptionalFiles) {
  const auto dir = fresh_dir();
  config::save_camera_file((dir / "camera.pbtxt").string(), small_camera());
  fs::create_directories(dir / "rgb");
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(10, 100, 200));
  ASSERT_TRUE(cv::imwrite((dir / "rgb" / "0.png").string(), bgr));
  write_text(dir / "rgb.txt", "# timestamp filename\n0.5 rgb/0.png\n");
  TumDatasetSource src(dir);
  const auto f = src.next();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->gray.type(), CV_8UC1);
  // OpenCV's BGR→gray: 0.114·10 + 0.587·100 + 0.299·200 = 119.64 → 120.
  EXPECT_EQ(f->gray.at<std::uint8_t>(10, 10), 120);
  EXPECT_FALSE(f->T_w_c);
  EXPECT_FALSE(src.first_true_pose());
  EXPECT_TRUE(f->depth.empty());
}

TEST(TumDataset, MissingImageNamesFileAndRgbLine) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  {
    TumDatasetWriter w(dir, cam);
    for (const auto& f : make_frames(3, cam)) w.write(f);
  }
  const auto list = read_file_list(dir / "rgb.txt");
  ASSERT_EQ(list.size(), 3u);
  fs::remove(dir / list[1].path);
  TumDatasetSource src(dir);
  ASSERT_TRUE(src.next());
  const std::string msg = config_error_of([&] { src.next(); });
  EXPECT_THAT(msg, StartsWith((dir / "rgb.txt").string() + ":" + std::to_string(list[1].line) + ": "));
  EXPECT_THAT(msg, HasSubstr((dir / list[1].path).string()));
  EXPECT_EQ(list[1].line, 4);  // two header comment lines, then one line per image
}

TEST(TumDataset, UnreadableImageAndWrongSizeAreErrors) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  {
    TumDatasetWriter w(dir, cam);
    for (const auto& f : make_frames(2, cam)) w.write(f);
  }
  const auto list = read_file_list(dir / "rgb.txt");
  write_text(dir / list[0].path, "this is not a png");
  ASSERT_TRUE(cv::imwrite((dir / list[1].path).string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))));
  TumDatasetSource src(dir);
  EXPECT_THAT(config_error_of([&] { src.next(); }), StartsWith((dir / "rgb.txt").string() + ":3: image"));
  // The bad frame is consumed, so a caller can count it and go on.
  EXPECT_THAT(config_error_of([&] { src.next(); }), StartsWith((dir / "rgb.txt").string() + ":4: image"));
  TumDatasetSource src2(dir);
  EXPECT_THAT(config_error_of([&] { src2.next(); }), HasSubstr("is missing or unreadable"));
  EXPECT_THAT(config_error_of([&] { src2.next(); }), HasSubstr("is 10x10 but the camera file says 64x48"));
  EXPECT_FALSE(src2.next());
}

// A missing, a truncated and an undecodable image among good ones: next_readable() skips and
// counts exactly those (the docs promise the frame is consumed), the good frames come in order.
TEST(TumDataset, UnreadableFramesAreSkippedAndCounted) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  {
    TumDatasetWriter w(dir, cam);
    for (const auto& f : make_frames(6, cam)) w.write(f);
  }
  const auto list = read_file_list(dir / "rgb.txt");
  fs::remove(dir / list[1].path);
  {
    const std::string png = read_text(dir / list[3].path);
    write_text(dir / list[3].path, png.substr(0, png.size() / 2));  // truncated
  }
  write_text(dir / list[4].path, "this is not a png");
  TumDatasetSource src(dir);
  std::int64_t skipped = 0;
  std::vector<std::string> reasons;
  std::vector<std::int64_t> read;
  while (auto f = next_readable(src, &skipped, [&](const std::string& why) { reasons.push_back(why); }))
    read.push_back(f->index);
  EXPECT_EQ(read, (std::vector<std::int64_t>{0, 2, 5}));
  EXPECT_EQ(skipped, 3);
  ASSERT_EQ(reasons.size(), 3u);
  EXPECT_THAT(reasons[0], HasSubstr((dir / list[1].path).string()));
  EXPECT_THAT(reasons[1], StartsWith((dir / "rgb.txt").string() + ":" + std::to_string(list[3].line) + ": "));
  // A wrong image size is not a skipped frame: the camera file is wrong for the dataset.
  ASSERT_TRUE(cv::imwrite((dir / list[0].path).string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))));
  TumDatasetSource again(dir);
  EXPECT_THROW(next_readable(again, &skipped), ConfigError);
}

// An image file of the wrong size is refused from its header, before it is decoded: here a
// 64x48 PNG whose header declares 20000x20000 (decoding would allocate 400 MB).
TEST(TumDataset, WrongSizeIsRefusedFromTheHeaderBeforeDecoding) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  {
    TumDatasetWriter w(dir, cam);
    for (const auto& f : make_frames(1, cam)) w.write(f);
  }
  const auto list = read_file_list(dir / "rgb.txt");
  const fs::path png = dir / list[0].path;
  ASSERT_EQ(encoded_image_size(png)->width, 64);
  std::string bytes = read_text(png);
  for (int off : {16, 20}) bytes.replace(static_cast<std::size_t>(off), 4, std::string("\x00\x00\x4e\x20", 4));
  write_text(png, bytes);
  ASSERT_EQ(encoded_image_size(png)->height, 20000);
  TumDatasetSource src(dir);
  EXPECT_THAT(config_error_of([&] { src.next(); }), HasSubstr("is 20000x20000 but the camera file says 64x48"));
  EXPECT_FALSE(encoded_image_size(dir / "no-such.png"));
}

TEST(TumDataset, MissingCameraFileOrFolderIsConfigError) {
  const auto dir = fresh_dir();
  EXPECT_THAT(config_error_of([&] { TumDatasetSource s(dir / "nope"); }), HasSubstr("dataset folder does not exist"));
  write_text(dir / "rgb.txt", "1.0 rgb/a.png\n");
  EXPECT_THAT(config_error_of([&] { TumDatasetSource s(dir); }),
              StartsWith((dir / "camera.pbtxt").string() + ": camera file missing"));
}

TEST(TumDataset, WriterRejectsWrongFrames) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  TumDatasetWriter w(dir, cam);
  Frame f = make_frames(1, cam)[0];
  w.write(f);
  EXPECT_THROW(w.write(f), std::invalid_argument);  // same stamp again
  f.stamp += 1;
  f.gray = cv::Mat(48, 64, CV_8UC3);
  EXPECT_THROW(w.write(f), std::invalid_argument);
}

TEST(TumDataset, ListFilesFollowTumLayout) {
  const auto dir = fresh_dir();
  const auto cam = small_camera();
  {
    TumDatasetWriter w(dir, cam);
    w.write(make_frames(1, cam)[0]);
  }
  const std::string rgb = read_text(dir / "rgb.txt");
  EXPECT_THAT(rgb, HasSubstr("1700000000.000000000 rgb/1700000000.000000000.png\n"));
  const std::string gt = read_text(dir / "groundtruth.txt");
  EXPECT_THAT(gt, HasSubstr("# timestamp tx ty tz qx qy qz qw\n1700000000.000000000 0 0.3333333333333333 "));
  EXPECT_TRUE(fs::exists(dir / "camera.pbtxt"));
}

}  // namespace
}  // namespace parallax::dataset
