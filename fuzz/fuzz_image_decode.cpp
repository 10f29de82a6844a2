// The image decoders: a keyframe image received over DDS (PNG/JPEG bytes in
// parallax_Image.data, decoded by from_msg with cv::imdecode, common/dds/src/convert.cpp)
// and an image file of a TUM dataset (dataset::read_gray_image / read_depth_image,
// common/dataset/src/tum_dataset.cpp, cv::imread). The wire image claims 16x12, the size of
// the seed images. No participant is created.
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "fuzz_support.hpp"

#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/dds/convert.hpp"

namespace {

using namespace parallax;

void decode_wire(const std::uint8_t* data, std::size_t size, parallax_ImageEncoding encoding) {
  HumanKeyframe kf;
  kf.human_id = 1;
  kf.intrinsics.width = 16;
  kf.intrinsics.height = 12;
  kf.intrinsics.fx = kf.intrinsics.fy = 20;
  kf.intrinsics.cx = 7.5;
  kf.intrinsics.cy = 5.5;
  kf.image = cv::Mat(12, 16, CV_8UC1, cv::Scalar(0));
  auto msg = dds::to_msg(kf);  // RAW: replaced below by the fuzzed bytes
  dds_free(msg->image.data._buffer);
  msg->image.encoding = encoding;
  msg->image.data._buffer = static_cast<std::uint8_t*>(dds_alloc(size ? size : 1));
  if (size) std::memcpy(msg->image.data._buffer, data, size);
  msg->image.data._length = msg->image.data._maximum = static_cast<std::uint32_t>(size);
  const auto decoded = dds::from_msg(*msg);
  if (decoded && (decoded.value().image.type() != CV_8UC1 || decoded.value().image.cols != 16)) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (std::size_t{1} << 20)) return 0;
  decode_wire(data, size, parallax_ENCODING_PNG);
  decode_wire(data, size, parallax_ENCODING_JPEG);
  const auto path = fuzz::scratch_dir("image_decode") / "image";
  fuzz::write_file(path, fuzz::as_text(data, size));
  const cv::Mat gray = dataset::read_gray_image(path);
  if (!gray.empty() && gray.type() != CV_8UC1) __builtin_trap();
  try {
    const cv::Mat depth = dataset::read_depth_image(path);
    if (depth.type() != CV_32FC1) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
