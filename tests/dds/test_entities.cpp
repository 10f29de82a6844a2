// Entities, QoS profiles, partitions, status reporting, shutdown and configuration errors,
// on a domain id and topic names private to this process (see sample_data.hpp).
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <dds/ddsi/ddsi_serdata.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sample_data.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dds/config.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

const std::string kLoopback = std::string(PARALLAX_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml";

void use_loopback() {
  ASSERT_EQ(setenv("CYCLONEDDS_URI", ("file://" + kLoopback).c_str(), 1), 0);
}

std::string topic(const char* base) {
  return base + test::isolated_suffix();
}

Owned<parallax_AgentStatus> status_msg(std::int64_t seq, AgentId id = 5) {
  auto s = test::make_status();
  s.seq = seq;
  s.agent_id = id;
  return to_msg(s);
}

/// Takes until `n` valid samples arrived or `timeout` passed.
template <class T>
std::vector<Sample<T>> take_n(Reader<T>& r, std::size_t n, Duration timeout) {
  std::vector<Sample<T>> got;
  WaitSet ws;
  ReadCondition rc(r);
  ws.attach(rc, AttachToken{1});
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (got.size() < n && std::chrono::steady_clock::now() < end) {
    ws.wait(std::chrono::duration_cast<Duration>(end - std::chrono::steady_clock::now()));
    for (auto& s : r.take())
      if (s.info.valid_data) got.push_back(std::move(s));
  }
  return got;
}

TEST(DdsError, CarriesCycloneReturnCodeText) {
  try {
    check(DDS_RETCODE_BAD_PARAMETER, "dds_something");
    FAIL() << "no throw";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_BAD_PARAMETER);
    EXPECT_EQ(std::string(e.what()), std::string("dds_something: ") + dds_strretcode(DDS_RETCODE_BAD_PARAMETER));
  }
  EXPECT_EQ(check(42, "positive handles pass through"), 42);
}

TEST(Config, DefaultsToLoopbackWhenUnset) {
  ASSERT_EQ(unsetenv("CYCLONEDDS_URI"), 0);
  const std::string uri = configure_environment();
  EXPECT_EQ(uri, "file://" + kLoopback);
  EXPECT_EQ(std::string(std::getenv("CYCLONEDDS_URI")), uri);
  EXPECT_TRUE(std::filesystem::exists(default_config_path()));
  EXPECT_EQ(default_config_path(), kLoopback);
}

TEST(Config, UriFileListParsing) {
  EXPECT_EQ(config_files_in_uri("file:///a.xml, /b.xml"), (std::vector<std::string>{"/a.xml", "/b.xml"}));
  EXPECT_EQ(config_files_in_uri("/a.xml,<CycloneDDS><Domain/></CycloneDDS>"), (std::vector<std::string>{"/a.xml"}));
}

TEST(Config, MissingFileIsAConfigErrorNamingIt) {
  ASSERT_EQ(setenv("CYCLONEDDS_URI", "file:///nonexistent/parallax/cyclone.xml", 1), 0);
  try {
    Participant p(test::isolated_domain_id());
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/parallax/cyclone.xml"));
    EXPECT_THAT(e.what(), HasSubstr("does not exist"));
  }
  use_loopback();
}

TEST(Config, InvalidXmlIsAConfigErrorNamingIt) {
  const std::string path =
      std::string(PARALLAX_TEST_OUTPUT_DIR) + "/invalid_cyclone" + test::isolated_suffix() + ".xml";
  {
    std::ofstream f(path);
    f << "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast><NoSuchElement>1</NoSuchElement></General></Domain></CycloneDDS>\n";
  }
  ASSERT_EQ(setenv("CYCLONEDDS_URI", ("file://" + path).c_str(), 1), 0);
  try {
    Participant p(test::isolated_domain_id());
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
    EXPECT_THAT(e.what(), HasSubstr("rejected"));
  }
  use_loopback();
  std::filesystem::remove(path);
}

class DdsEntities : public ::testing::Test {
 protected:
  void SetUp() override { use_loopback(); }
};

TEST_F(DdsEntities, ReliableKeepLastDeliversInOrderAndCountsBytes) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  Reader<parallax_AgentStatus> r(p, t, Qos::reliable_keep_last(32));
  Writer<parallax_AgentStatus> w(p, t, Qos::reliable_keep_last(32));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  ASSERT_TRUE(r.wait_for_writers(1, 5s));
  for (int i = 0; i < 10; ++i) w.write(status_msg(i));
  const auto got = take_n(r, 10, 5s);
  ASSERT_EQ(got.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(got[static_cast<std::size_t>(i)].data->seq, i);
    EXPECT_EQ(got[static_cast<std::size_t>(i)].info.instance_state, InstanceState::kAlive);
    EXPECT_TRUE(got[static_cast<std::size_t>(i)].info.publication_handle);
  }
  const auto decoded = from_msg(*got[3].data);
  ASSERT_TRUE(decoded.ok()) << decoded.reason();
  EXPECT_EQ(decoded.value().state, "running");
  EXPECT_EQ(w.samples_written(), 10u);
  EXPECT_EQ(w.status().matched_readers, 1);
  EXPECT_EQ(r.status().matched_writers, 1);
}

TEST_F(DdsEntities, WriterByteCountEqualsReceivedSerializedSize) {
  // Independent measurement: the size of the serdata Cyclone hands to a reader (takecdr).
  Participant p(test::isolated_domain_id());
  Topic<parallax_RobotKeyframe> t(p, topic(kRobotKeyframeTopic));
  Reader<parallax_RobotKeyframe> r(p, t, Qos::reliable_keep_last(4));
  Writer<parallax_RobotKeyframe> w(p, t, Qos::reliable_keep_last(4));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  const auto msg = to_msg(test::make_robot_keyframe(11, 100));
  w.write(msg);
  ReadCondition rc(r);
  WaitSet ws;
  ws.attach(rc, AttachToken{1});
  ASSERT_FALSE(ws.wait(5s).empty());
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t si;
  ASSERT_EQ(check(dds_takecdr(r.handle(), &sd, 1, &si, DDS_ANY_STATE), "dds_takecdr"), 1);
  const std::uint32_t received = ddsi_serdata_size(sd);
  ddsi_serdata_unref(sd);
  EXPECT_EQ(w.bytes_written(), received);
  // And both equal the XCDR2 layout worked out by hand (8-byte types aligned to 4):
  //   encapsulation 4 + DHEADER 4 + robot_id 4 + seq 8 + stamp 8
  //   + intrinsics (4+4+4·8+4+5·8 = 84) + pose (3·8+4·8+36·8 = 344)
  //   + features: DHEADER 4 (sequence of non-primitive) + length 4 + per feature id 8 + uv 16 + descriptor 32
  //     + has_descriptor_half 1 + descriptor_half 32 + anchor 1 + 2 padding (to 4) + discriminator 4
  //     + inverse depth (6+36)·8 = 336 | point (3+9)·8 = 96
  //   + image: 4+4+4 + length 4
  //   + patch_side 4 + sift_size 8 + appearance (empty): DHEADER 4 + length 4.
  std::uint32_t expected = 4 + 4 + 4 + 8 + 8 + 84 + 344 + 4 + 4 + 16 + 4 + 8 + 8;
  for (uint32_t i = 0; i < msg->features._length; ++i)
    expected += 8 + 16 + 32 + 1 + 32 + 1 + 2 + 4 +
                (msg->features._buffer[i].state._d == parallax_PARAM_INVERSE_DEPTH ? 336 : 96);
  EXPECT_EQ(received, expected);
}

TEST_F(DdsEntities, TransientLocalServesLateJoiner) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  Writer<parallax_AgentStatus> w(p, t, Qos::transient_local(3));
  for (int i = 0; i < 5; ++i) w.write(status_msg(i));
  Reader<parallax_AgentStatus> late(p, t, Qos::transient_local(3));
  const auto got = take_n(late, 3, 5s);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].data->seq, 2);
  EXPECT_EQ(got[1].data->seq, 3);
  EXPECT_EQ(got[2].data->seq, 4);
  // A volatile reader joining late gets nothing from the history.
  Reader<parallax_AgentStatus> volatile_reader(p, t, Qos::reliable_keep_last(3));
  EXPECT_TRUE(take_n(volatile_reader, 1, 300ms).empty());
}

TEST_F(DdsEntities, KeepAllWithResourceLimitsLosesNothing) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_LandmarkUpdate> t(p, topic(kLandmarkUpdateTopic));
  Reader<parallax_LandmarkUpdate> r(p, t, landmark_update_qos());
  Writer<parallax_LandmarkUpdate> w(p, t, landmark_update_qos());
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  constexpr int kN = 300;  // several times the per-robot limit (64): the writer must wait
  std::thread writer([&] {
    auto up = test::make_landmark_update(12, 50);
    for (int i = 0; i < kN; ++i) {
      up.keyframe_seq = i;
      w.write(to_msg(up));
    }
  });
  const auto got = take_n(r, kN, 20s);
  writer.join();
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kN));
  for (int i = 0; i < kN; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)].data->keyframe_seq, i);
}

TEST_F(DdsEntities, KeepAllFullReaderBlocksThenTimesOutInsteadOfDropping) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_LandmarkUpdate> t(p, topic(kLandmarkUpdateTopic));
  const Qos q = Qos::reliable_keep_all(4, 1, 4, 100ms);
  Reader<parallax_LandmarkUpdate> r(p, t, q);
  Writer<parallax_LandmarkUpdate> w(p, t, q);
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  auto up = test::make_landmark_update(12, 5);
  for (int i = 0; i < 4; ++i) w.write(to_msg(up));
  try {
    w.write(to_msg(up));
    FAIL() << "fifth write into a full keep-all reader did not block";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_TIMEOUT);
  }
  EXPECT_EQ(r.take().size(), 4u);
  w.write(to_msg(up));  // room again
  EXPECT_EQ(take_n(r, 1, 1s).size(), 1u);
}

TEST_F(DdsEntities, PartitionsAddressOneRobot) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_LandmarkUpdate> t(p, topic(kLandmarkUpdateTopic));
  Subscriber sub1(p, {robot_partition(1)});
  Subscriber sub2(p, {robot_partition(2)});
  Reader<parallax_LandmarkUpdate> r1(sub1, t, landmark_update_qos());
  Reader<parallax_LandmarkUpdate> r2(sub2, t, landmark_update_qos());
  Publisher pub1(p, {robot_partition(1)});
  Publisher pub2(p, {robot_partition(2)});
  Writer<parallax_LandmarkUpdate> w1(pub1, t, landmark_update_qos());
  Writer<parallax_LandmarkUpdate> w2(pub2, t, landmark_update_qos());
  ASSERT_TRUE(w1.wait_for_readers(1, 5s));
  ASSERT_TRUE(w2.wait_for_readers(1, 5s));
  EXPECT_EQ(w1.status().matched_readers, 1);  // only robot 1's reader
  w1.write(to_msg(test::make_landmark_update(13, 5, 1)));
  w2.write(to_msg(test::make_landmark_update(14, 5, 2)));
  const auto got1 = take_n(r1, 2, 1s);
  const auto got2 = take_n(r2, 2, 1s);
  ASSERT_EQ(got1.size(), 1u);
  ASSERT_EQ(got2.size(), 1u);
  EXPECT_EQ(got1[0].data->robot_id, 1);
  EXPECT_EQ(got2[0].data->robot_id, 2);
}

TEST_F(DdsEntities, BestEffortStatusDelivers) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  Reader<parallax_AgentStatus> r(p, t, Qos::best_effort_status());
  Writer<parallax_AgentStatus> w(p, t, Qos::best_effort_status());
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  std::vector<Sample<parallax_AgentStatus>> got;
  for (int i = 0; i < 50 && got.empty(); ++i) {
    w.write(status_msg(i));
    got = take_n(r, 1, 20ms);
  }
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got[0].data->agent_id, 5);
}

TEST_F(DdsEntities, VanishedWriterIsNoticed) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  std::atomic<int> liveliness_drops{0};
  Reader<parallax_AgentStatus> r(p, t, agent_status_qos(), [&](const StatusEvent& e) {
    if (e.kind == StatusKind::kLivelinessChanged && e.change < 0) ++liveliness_drops;
  });
  {
    Participant agent(test::isolated_domain_id());  // another participant = another agent
    Topic<parallax_AgentStatus> ta(agent, topic(kAgentStatusTopic));
    Writer<parallax_AgentStatus> w(agent, ta, agent_status_qos());
    ASSERT_TRUE(r.wait_for_writers(1, 5s));
    w.write(status_msg(1));
    ASSERT_EQ(take_n(r, 1, 5s).size(), 1u);
    EXPECT_EQ(r.status().alive_writers, 1);
  }  // the agent goes away
  const auto end = std::chrono::steady_clock::now() + 5s;
  while (r.status().matched_writers > 0 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(r.status().matched_writers, 0);
  EXPECT_EQ(r.status().alive_writers, 0);
  EXPECT_EQ(liveliness_drops.load(), 1);
  // The instance is reported as having no writers left.
  // The instance is no longer alive (disposed: a deleted writer auto-disposes; a killed
  // process leaves kNoWriters, see tests/integration_dds).
  bool saw_not_alive = false;
  for (auto& s : r.take())
    if (s.info.instance_state != InstanceState::kAlive) saw_not_alive = true;
  EXPECT_TRUE(saw_not_alive);
}

// The layer's own types for what agents keep of Cyclone: a writer's publication handle is
// what its readers see in SampleInfo and in status events (the initializer maps it to a human).
TEST_F(DdsEntities, PublicationHandleIsWhatReadersSee) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  std::mutex mu;
  std::vector<InstanceHandle> matched;
  Reader<parallax_AgentStatus> r(p, t, agent_status_qos(), [&](const StatusEvent& e) {
    std::lock_guard lock(mu);
    if (e.kind == StatusKind::kSubscriptionMatched && e.change > 0) matched.push_back(e.handle);
  });
  Writer<parallax_AgentStatus> w1(p, t, agent_status_qos());
  Writer<parallax_AgentStatus> w2(p, t, agent_status_qos());
  ASSERT_TRUE(r.wait_for_writers(2, 5s));
  EXPECT_TRUE(w1.publication_handle());
  EXPECT_NE(w1.publication_handle(), w2.publication_handle());
  EXPECT_FALSE(InstanceHandle{});
  w1.write(status_msg(1, 5));
  w2.write(status_msg(1, 6));
  std::map<InstanceHandle, AgentId> writer_of;
  for (const auto& s : take_n(r, 2, 5s)) writer_of[s.info.publication_handle] = s.data->agent_id;
  EXPECT_EQ(writer_of.size(), 2u);
  EXPECT_EQ(writer_of[w1.publication_handle()], 5);
  EXPECT_EQ(writer_of[w2.publication_handle()], 6);
  std::lock_guard lock(mu);
  EXPECT_THAT(matched, ::testing::UnorderedElementsAre(w1.publication_handle(), w2.publication_handle()));
}

TEST(WaitSet, ReportsTheTokensOfTriggeredConditions) {
  GuardCondition a, b;
  WaitSet ws;
  ws.attach(a, AttachToken{3});
  ws.attach(b, AttachToken{9});
  EXPECT_TRUE(ws.wait(10ms).empty());  // timeout: no token
  b.trigger();
  EXPECT_THAT(ws.wait(1s), ::testing::ElementsAre(AttachToken{9}));
  a.trigger();
  EXPECT_THAT(ws.wait(1s), ::testing::UnorderedElementsAre(AttachToken{3}, AttachToken{9}));
  b.reset();
  ws.detach(a);
  EXPECT_TRUE(ws.wait(10ms).empty());
  EXPECT_EQ(AttachToken{4}.value(), 4);
}

// A timeout is a status (kTimedOut), not an exception; every sample acknowledged: kAcknowledged.
TEST_F(DdsEntities, WaitForAcksReturnsAStatus) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  Writer<parallax_AgentStatus> w(p, t, Qos::reliable_keep_last(8));
  w.write(status_msg(1));
  EXPECT_EQ(w.wait_for_acks(100ms), AckStatus::kAcknowledged);  // no reader: nothing to wait for
  Reader<parallax_AgentStatus> r(p, t, Qos::reliable_keep_last(8));
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  for (int i = 2; i < 6; ++i) w.write(status_msg(i));
  EXPECT_EQ(w.wait_for_acks(5s), AckStatus::kAcknowledged);
  EXPECT_EQ(take_n(r, 4, 1s).size(), 4u);
  EXPECT_STREQ(to_string(AckStatus::kAcknowledged), "acknowledged");
  EXPECT_STREQ(to_string(AckStatus::kTimedOut), "timed out");
}

TEST_F(DdsEntities, DeadlineMissedIsCounted) {
  Participant p(test::isolated_domain_id());
  Topic<parallax_AgentStatus> t(p, topic(kAgentStatusTopic));
  const Qos q = Qos::reliable_keep_last(1).deadline(100ms);
  Reader<parallax_AgentStatus> r(p, t, q);
  Writer<parallax_AgentStatus> w(p, t, q);
  ASSERT_TRUE(w.wait_for_readers(1, 5s));
  w.write(status_msg(1));
  std::this_thread::sleep_for(450ms);
  EXPECT_GE(r.status().deadline_missed, 2u);
  EXPECT_LE(r.status().deadline_missed, 6u);
  EXPECT_GE(w.status().deadline_missed, 2u);
}

TEST(ShutdownSignal, SigtermWakesWaitSet) {
  ShutdownSignal shutdown;
  WaitSet ws;
  ws.attach(shutdown.guard(), AttachToken{7});
  EXPECT_TRUE(ws.wait(50ms).empty());
  EXPECT_FALSE(shutdown.requested());
  std::thread killer([] {
    std::this_thread::sleep_for(50ms);
    ::kill(::getpid(), SIGTERM);
  });
  const auto t0 = std::chrono::steady_clock::now();
  const auto woke = ws.wait(10s);
  killer.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  ASSERT_EQ(woke.size(), 1u);
  EXPECT_EQ(woke[0], AttachToken{7});
  EXPECT_TRUE(shutdown.requested());
  EXPECT_EQ(shutdown.signal_number(), SIGTERM);
}

TEST(ShutdownSignal, SigintAndRequestAlsoWake) {
  {
    ShutdownSignal shutdown;
    WaitSet ws;
    ws.attach(shutdown.guard(), AttachToken{1});
    ::raise(SIGINT);
    ASSERT_EQ(ws.wait(5s).size(), 1u);
    EXPECT_EQ(shutdown.signal_number(), SIGINT);
    EXPECT_THROW(ShutdownSignal second, std::logic_error);
  }
  ShutdownSignal again;  // the first one is gone: allowed again
  WaitSet ws;
  ws.attach(again.guard(), AttachToken{2});
  again.request();
  ASSERT_EQ(ws.wait(5s).size(), 1u);
  EXPECT_TRUE(again.requested());
  EXPECT_EQ(again.signal_number(), 0);
}

}  // namespace
}  // namespace parallax::dds
