// VideoSource: frames of a video file written with cv::VideoWriter come back in order, gray,
// with increasing timestamps at the file's frame rate.
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/dataset/video_source.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;

TEST(VideoSource, ReadsFileFramesInOrder) {
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / "video";
  fs::create_directories(dir);
  const std::string file = (dir / "test.avi").string();
  constexpr int kFrames = 12;
  {
    cv::VideoWriter w(file, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(64, 48), true);
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < kFrames; ++i) {
      cv::Mat img(48, 64, CV_8UC3, cv::Scalar(0, 0, 0));
      cv::rectangle(img, cv::Rect(4 * i, 10, 8, 20), cv::Scalar(255, 255, 255), cv::FILLED);  // bar moves 4 px/frame
      w.write(img);
    }
  }
  config::CameraSpec cam;
  cam.intrinsics.width = 64;
  cam.intrinsics.height = 48;
  VideoSource src(file, cam);
  EXPECT_FALSE(src.live());
  TimestampNs prev = -1;
  int n = 0;
  while (auto f = src.next()) {
    ASSERT_EQ(f->gray.type(), CV_8UC1);
    EXPECT_EQ(f->index, n);
    EXPECT_GT(f->stamp, prev);
    prev = f->stamp;
    // The bar is where it was drawn (JPEG is lossy: compare the bar's centroid).
    cv::Mat bin;
    cv::threshold(f->gray, bin, 128, 255, cv::THRESH_BINARY);
    const cv::Moments m = cv::moments(bin, true);
    ASSERT_GT(m.m00, 0);
    EXPECT_NEAR(m.m10 / m.m00, 4 * n + 3.5, 0.5);
    ++n;
  }
  EXPECT_EQ(n, kFrames);
  EXPECT_NEAR(to_seconds(prev), (kFrames - 1) / 25.0, 1e-3);
}

TEST(VideoSource, MissingFileAndWrongSize) {
  config::CameraSpec cam;
  EXPECT_THROW(VideoSource("/nonexistent/video.avi", cam), ConfigError);
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "dataset" / "video";
  fs::create_directories(dir);
  const std::string file = (dir / "size.avi").string();
  {
    cv::VideoWriter w(file, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(32, 32), true);
    ASSERT_TRUE(w.isOpened());
    w.write(cv::Mat(32, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  }
  cam.intrinsics.width = 64;
  cam.intrinsics.height = 48;
  VideoSource src(file, cam);
  EXPECT_THROW(src.next(), ConfigError);
}

}  // namespace
}  // namespace parallax::dataset
