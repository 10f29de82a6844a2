// detail::read_cdr / read_serdata (checked_read.hpp): received samples are deserialized
// without reading past the message, against Cyclone DDS 0.10.2's XCDR2 validation, which
// checks only half of every 8-byte array. Byte layouts: see
// DdsEntities.WriterByteCountEqualsReceivedSerializedSize.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "raw_cdr.hpp"
#include "sample_data.hpp"

#include "parallax/dds/checked_read.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

const std::uint32_t* robot_ops() {
  return TopicTraits<parallax_RobotKeyframe>::descriptor()->m_ops;
}

using test::cut_appendable;
using test::xcdr2;
constexpr std::uint32_t kPoseCov = test::kRobotKeyframePoseCov;
constexpr std::uint32_t kPoseEnd = test::kRobotKeyframePoseEnd;

bool cyclone_accepts(std::vector<unsigned char> payload) {
  std::uint32_t off = 0;
  return dds_stream_normalize_data(reinterpret_cast<char*>(payload.data()), &off,
                                   static_cast<std::uint32_t>(payload.size()), false, 2, robot_ops()) != nullptr;
}

std::string read(const std::vector<unsigned char>& payload, Owned<parallax_RobotKeyframe>& out) {
  std::vector<unsigned char> scratch;
  return detail::read_cdr(payload.data(), static_cast<std::uint32_t>(payload.size()), 2, robot_ops(), out.get(),
                          scratch);
}

TEST(CheckedRead, AWholeSampleReadsBackEqual) {
  const auto kf = test::make_robot_keyframe(5, 12);
  const auto payload = xcdr2(*to_msg(kf));
  Owned<parallax_RobotKeyframe> got;
  ASSERT_EQ(read(payload, got), "");
  const auto decoded = from_msg(*got);
  ASSERT_TRUE(decoded.ok()) << decoded.reason();
  EXPECT_EQ(test::checksum(decoded.value()), test::checksum(kf));
}

TEST(CheckedRead, AMessageCutInsideADoubleArrayIsRefusedThoughCycloneAcceptsIt) {
  const auto payload = xcdr2(*to_msg(test::make_robot_keyframe(6, 3)));
  ASSERT_GT(payload.size(), kPoseEnd);
  int refused = 0;
  for (std::uint32_t len = kPoseCov + 4; len < kPoseEnd; len += 4) {
    const auto bad = cut_appendable(payload, len);
    // The premise: Cyclone 0.10.2 validates the second half of pose.cov only in part
    // (if a later Cyclone refuses these, the workaround in checked_read.cpp can go).
    if (!cyclone_accepts(bad)) continue;
    Owned<parallax_RobotKeyframe> got;
    EXPECT_THAT(read(bad, got), HasSubstr("truncated sample")) << "cut at " << len;
    ++refused;
  }
  EXPECT_GE(refused, 30) << "Cyclone accepted fewer cuts inside pose.cov than its 0.10.2 validation does";
}

TEST(CheckedRead, AnOlderWriterWithFewerMembersIsStillRead) {
  // Cut right after the pose: the features and the later members are absent (appendable).
  const auto short_msg = cut_appendable(xcdr2(*to_msg(test::make_robot_keyframe(7, 3))), kPoseEnd);
  ASSERT_TRUE(cyclone_accepts(short_msg));
  Owned<parallax_RobotKeyframe> got;
  EXPECT_EQ(read(short_msg, got), "");
  EXPECT_EQ(got->features._length, 0u);
}

TEST(CheckedRead, TheFuzzReproducerIsRefused) {
  // fuzz/corpus/dds_convert/robot-keyframe-cut-in-pose-cov: topic byte, encoding byte, then
  // the XCDR2 payload that made dds_stream_read read 288 bytes past it.
  std::ifstream in(std::string(PARALLAX_SOURCE_DIR) + "/fuzz/corpus/dds_convert/robot-keyframe-cut-in-pose-cov",
                   std::ios::binary);
  ASSERT_TRUE(in);
  std::vector<unsigned char> bytes{std::istreambuf_iterator<char>(in), {}};
  ASSERT_GT(bytes.size(), 2u);
  const std::vector<unsigned char> payload(bytes.begin() + 2, bytes.end());
  ASSERT_TRUE(cyclone_accepts(payload));
  Owned<parallax_RobotKeyframe> got;
  EXPECT_THAT(read(payload, got), HasSubstr("truncated sample"));
}

TEST(CheckedRead, AReaderRefusesATruncatedMessageWithAReason) {
  ASSERT_EQ(setenv("CYCLONEDDS_URI",
                   ("file://" + std::string(PARALLAX_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 1),
            0);
  Participant p(test::isolated_domain_id());
  Topic<parallax_RobotKeyframe> t(p, kRobotKeyframeTopic + test::isolated_suffix());
  Reader<parallax_RobotKeyframe> r(p, t, Qos::reliable_keep_last(8));
  Writer<parallax_RobotKeyframe> w(p, t, Qos::reliable_keep_last(8));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  const auto kf = test::make_robot_keyframe(8, 3);
  const auto msg = to_msg(kf);
  w.write(*msg);
  const test::SertypeRef type = test::sertype_of(r);
  // A message cut inside pose.cov, as a remote writer could send it: Cyclone's receive-side
  // validation (ddsi_serdata_from_ser_iov) accepts it and delivers it.
  ASSERT_TRUE(test::write_raw_xcdr2(w.handle(), type.get(), cut_appendable(xcdr2(*msg), kPoseCov + 200)))
      << "Cyclone refused the cut message on receipt";
  w.write(*msg);  // and a whole one after it
  ReadCondition rc(r);
  WaitSet ws;
  ws.attach(rc, AttachToken{1});
  std::vector<Sample<parallax_RobotKeyframe>> got;
  const auto end = std::chrono::steady_clock::now() + 5s;
  while (got.size() < 2 && std::chrono::steady_clock::now() < end) {
    ws.wait(500ms);
    for (auto& s : r.take())
      if (s.info.valid_data) got.push_back(std::move(s));
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_THAT(got[0].rejected, HasSubstr("truncated sample"));
  EXPECT_EQ(got[1].rejected, "");
  const auto decoded = from_msg(*got[1].data);
  ASSERT_TRUE(decoded.ok()) << decoded.reason();
  EXPECT_EQ(test::checksum(decoded.value()), test::checksum(kf));
}

TEST(CheckedRead, ASampleWithoutDataCarriesItsKey) {
  // A dispose reaches the reader as a sample without data: only the key is set, read from
  // the key Cyclone keeps (no sertype needed). A key with four distinct bytes shows the order.
  ASSERT_EQ(setenv("CYCLONEDDS_URI",
                   ("file://" + std::string(PARALLAX_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 1),
            0);
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, kAgentStatusTopic + test::isolated_suffix());
  Reader<parallax_AgentStatus> r(p, t, Qos::reliable_keep_last(8));
  Writer<parallax_AgentStatus> w(p, t, Qos::reliable_keep_last(8));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  auto status = test::make_status();
  status.agent_id = 0x01020304;
  const auto msg = to_msg(status);
  ReadCondition rc(r);
  WaitSet ws;
  ws.attach(rc, AttachToken{1});
  std::vector<Sample<parallax_AgentStatus>> got;
  const auto take_one = [&] {
    const auto end = std::chrono::steady_clock::now() + 5s;
    const std::size_t before = got.size();
    while (got.size() == before && std::chrono::steady_clock::now() < end) {
      ws.wait(500ms);
      for (auto& s : r.take()) got.push_back(std::move(s));
    }
  };
  w.write(*msg);
  take_one();
  ASSERT_EQ(dds_dispose(w.handle(), msg.get()), DDS_RETCODE_OK);
  take_one();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(got[0].info.valid_data);
  EXPECT_FALSE(got[1].info.valid_data);
  EXPECT_EQ(got[1].info.instance_state, InstanceState::kDisposed);
  EXPECT_EQ(got[1].rejected, "");
  EXPECT_EQ(got[1].data->agent_id, 0x01020304);
}

}  // namespace
}  // namespace parallax::dds
