// Samples as bytes (serialized.hpp), what parallax record stores and parallax replay sends: a
// real reader's bytes decode to the sample written, bytes written back through a Writer<T>
// arrive equal, big-endian bytes (another machine's recording) read the same, and bytes that
// are not a whole sample are refused with the reason, never written.
#include <cstring>
#include <thread>
#include <vector>

#include <dds/ddsi/ddsi_cdrstream.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "raw_cdr.hpp"
#include "sample_data.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/serialized.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

void use_loopback() {
  ASSERT_EQ(setenv("CYCLONEDDS_URI",
                   ("file://" + std::string(PARALLAX_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 1),
            0);
}

template <class Fn>
void wait_until(Fn&& done) {
  const auto end = std::chrono::steady_clock::now() + 5s;
  while (!done() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(10ms);
}

TEST(Serialized, BytesOfAReaderDecodeAndReplayToTheSameSample) {
  use_loopback();
  Participant p(test::isolated_domain_id());
  Topic<parallax_RobotKeyframe> t(p, kRobotKeyframeTopic + test::isolated_suffix());
  SerializedReader raw(p, t, Qos::reliable_keep_last(8));
  Writer<parallax_RobotKeyframe> w(p, t, Qos::reliable_keep_last(8));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  const auto kf = test::make_robot_keyframe(6, 21);
  w.write(*to_msg(kf));
  std::vector<SerializedSample> got;
  wait_until([&] { return raw.take(got) > 0 || !got.empty(); });
  ASSERT_EQ(got.size(), 1u);
  ASSERT_TRUE(got[0].info.valid_data);
  EXPECT_GT(got[0].data.size(), 4u);
  EXPECT_EQ(raw.writer_guid(got[0].info.publication_handle).size(), 16u);

  std::vector<unsigned char> scratch;
  Owned<parallax_RobotKeyframe> decoded;
  ASSERT_EQ(decode_serialized(got[0].data, decoded, scratch), "");
  const auto back = from_msg(*decoded);
  ASSERT_TRUE(back.ok()) << back.reason();
  EXPECT_EQ(test::checksum(back.value()), test::checksum(kf));

  // Replayed through a second writer, to a typed reader: the same sample arrives.
  Topic<parallax_RobotKeyframe> t2(p, std::string(kRobotKeyframeTopic) + "_replay" + test::isolated_suffix());
  Reader<parallax_RobotKeyframe> r2(p, t2, Qos::reliable_keep_last(8));
  Writer<parallax_RobotKeyframe> w2(p, t2, Qos::reliable_keep_last(8));
  ASSERT_TRUE(w2.wait_for_readers(1, 5s));
  ASSERT_EQ(write_serialized(w2, got[0].data, scratch), "");
  std::vector<Sample<parallax_RobotKeyframe>> in;
  wait_until([&] {
    for (auto& s : r2.take()) in.push_back(std::move(s));
    return !in.empty();
  });
  ASSERT_EQ(in.size(), 1u);
  const auto replayed = from_msg(*in[0].data);
  ASSERT_TRUE(replayed.ok());
  EXPECT_EQ(test::checksum(replayed.value()), test::checksum(kf));

  // Cut bytes: refused with the reason, nothing written.
  auto cut = got[0].data;
  cut.resize(4 + test::kRobotKeyframePoseCov + 200);
  const std::uint32_t dheader = static_cast<std::uint32_t>(cut.size() - 8);
  std::memcpy(cut.data() + 4, &dheader, 4);
  EXPECT_THAT(write_serialized(w2, cut, scratch), HasSubstr("truncated sample"));
  EXPECT_THAT(write_serialized(w2, std::vector<unsigned char>{0, 9}, scratch), HasSubstr("without a header"));
  EXPECT_THAT(write_serialized(w2, std::vector<unsigned char>{0x7f, 0x7f, 0, 0, 1, 2, 3, 4}, scratch),
              HasSubstr("unknown encoding"));
  EXPECT_EQ(w2.samples_written(), 1u);
}

TEST(Serialized, BigEndianBytesReadTheSame) {
  const auto kf = test::make_robot_keyframe(3, 9);
  const auto msg = to_msg(kf);
  dds_ostreamBE_t os;
  dds_ostreamBE_init(&os, 0, 2);
  ASSERT_NE(dds_stream_writeBE(&os, reinterpret_cast<const char*>(msg.get()),
                               TopicTraits<parallax_RobotKeyframe>::descriptor()->m_ops),
            nullptr);
  std::vector<unsigned char> bytes = {0x00, 0x08, 0x00, 0x00};  // D_CDR2_BE
  bytes.insert(bytes.end(), os.x.m_buffer, os.x.m_buffer + os.x.m_index);
  dds_ostreamBE_fini(&os);
  std::vector<unsigned char> scratch;
  Owned<parallax_RobotKeyframe> decoded;
  ASSERT_EQ(decode_serialized(bytes, decoded, scratch), "");
  const auto back = from_msg(*decoded);
  ASSERT_TRUE(back.ok()) << back.reason();
  EXPECT_EQ(test::checksum(back.value()), test::checksum(kf));
}

}  // namespace
}  // namespace parallax::dds
