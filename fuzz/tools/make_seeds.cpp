// Writes the generated seeds of fuzz/corpus/ (the others are copies of shipped files):
//  * dds_convert/: real samples (tests/dds/sample_data.hpp) through to_msg() and Cyclone's
//    CDR writer, XCDR1 and XCDR2, in the target's input format (topic byte, encoding byte,
//    payload);
//  * coop_config/: the default CoopConfig and EkfConfig as written by the converters;
//  * image_decode/: 16x12 images as OpenCV writes them (8-bit gray PNG and JPEG, colour
//    PNG, 16-bit depth PNG, float TIFF).
// Usage: make_seeds <fuzz/corpus>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <dds/ddsi/ddsi_cdrstream.h>
#include <opencv2/imgcodecs.hpp>

#include "fuzz_support.hpp"
#include "sample_data.hpp"

#include "parallax/config/coop_config.hpp"
#include "parallax/config/ekf_config.hpp"
#include "parallax/dds/convert.hpp"

namespace {

using namespace parallax;

template <class T>
void write_seed(const std::filesystem::path& dir, const std::string& name, int topic, const dds::Owned<T>& msg) {
  for (std::uint32_t xcdr : {1u, 2u}) {
    dds_ostream_t os;
    dds_ostream_init(&os, 0, xcdr);
    dds_stream_write(&os, reinterpret_cast<const char*>(msg.get()), dds::TopicTraits<T>::descriptor()->m_ops);
    std::string bytes;
    bytes += static_cast<char>(topic);
    bytes += static_cast<char>(xcdr == 2 ? 1 : 0);
    bytes.append(reinterpret_cast<const char*>(os.m_buffer), os.m_index);
    dds_ostream_fini(&os);
    fuzz::write_file(dir / (name + "_xcdr" + std::to_string(xcdr)), bytes);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds <fuzz/corpus>\n");
    return 2;
  }
  const std::filesystem::path root = argv[1];
  const std::filesystem::path dir = root / "dds_convert";
  std::filesystem::create_directories(dir);
  std::filesystem::create_directories(root / "coop_config");
  fuzz::write_file(root / "coop_config" / "coop_defaults.pbtxt", config::coop_config_text(coop::CoopOptions{}));
  fuzz::write_file(root / "coop_config" / "ekf_defaults.pbtxt", config::ekf_config_text(ekf::EkfOptions{}));
  RobotKeyframe robot = test::make_robot_keyframe(1, 6);
  write_seed(dir, "robot_keyframe", 0, dds::to_msg(robot));
  robot.intrinsics.width = 16;
  robot.intrinsics.height = 12;
  robot.image = test::make_image(2, 16, 12);
  robot.patch_side = 9;
  for (auto& f : robot.features) f.patch.assign(81, 7);
  write_seed(dir, "robot_keyframe_image_patches", 0, dds::to_msg(robot, {ImageEncoding::kPng, 90, 1}));
  const HumanKeyframe human = test::make_human_keyframe(3, 9, 4, 16, 12);
  write_seed(dir, "human_keyframe_raw", 1, dds::to_msg(human));
  write_seed(dir, "human_keyframe_png", 1, dds::to_msg(human, {ImageEncoding::kPng, 90, 1}));
  write_seed(dir, "human_keyframe_jpeg", 1, dds::to_msg(human, {ImageEncoding::kJpeg, 90, 1}));
  write_seed(dir, "landmark_update", 2, dds::to_msg(test::make_landmark_update(4, 5)));
  write_seed(dir, "agent_status", 3, dds::to_msg(test::make_status()));
  const std::filesystem::path img = root / "image_decode";
  std::filesystem::create_directories(img);
  const cv::Mat gray = test::make_image(5, 16, 12);
  auto encode = [&](const char* name, const char* ext, const cv::Mat& m) {
    std::vector<std::uint8_t> buf;
    if (!cv::imencode(ext, m, buf)) throw std::runtime_error(std::string("cannot encode ") + name);
    fuzz::write_file(img / name, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
  };
  encode("gray.png", ".png", gray);
  encode("gray.jpg", ".jpg", gray);
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{gray, 255 - gray, gray / 2}, colour);
  encode("colour.png", ".png", colour);
  cv::Mat depth16;
  gray.convertTo(depth16, CV_16U, 257.0);
  encode("depth16.png", ".png", depth16);
  cv::Mat depth32;
  gray.convertTo(depth32, CV_32F, 0.01);
  encode("depth32.tiff", ".tiff", depth32);
  return 0;
}
