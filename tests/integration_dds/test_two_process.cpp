// Two processes over loopback DDS: a separate publisher process sends 200 robot keyframes
// × 200 features and 200 human keyframes with raw 640×480 images (~300 KB each); this
// process receives every one and checks it bit for bit (checksum of the decoded sample
// against the same deterministic sample built here). The child is always reaped.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "sample_data.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

extern char** environ;

namespace parallax::dds {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

/// A child process that is killed (SIGKILL) and reaped on destruction unless reaped before.
class Child {
 public:
  explicit Child(const std::vector<std::string>& argv) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], nullptr, nullptr, args.data(), environ) != 0) pid_ = -1;
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  pid_t pid() const { return pid_; }
  /// Exit status if the child has exited (reaping it), -1 if it still runs.
  int poll() {
    int st = 0;
    if (pid_ <= 0) return exit_code_;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      pid_ = -1;
      exit_code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return pid_ > 0 ? -1 : exit_code_;
  }
  /// Waits up to `timeout` for the exit status; -1 on timeout.
  int wait(Duration timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (const int rc = poll(); rc >= 0) return rc;
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }
  void kill(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

struct Fixture {
  Fixture()
      : uri("file://" + std::string(PARALLAX_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml"),
        set(setenv("CYCLONEDDS_URI", uri.c_str(), 1) == 0),
        domain(test::isolated_domain_id()),
        suffix(test::isolated_suffix()),
        p(domain),
        tr(p, kRobotKeyframeTopic + suffix),
        th(p, kHumanKeyframeTopic + suffix),
        ts(p, kAgentStatusTopic + suffix),
        rr(p, tr, Qos::reliable_keep_all(16, 1, 16, 30s)),
        rh(p, th, Qos::reliable_keep_all(16, 1, 16, 30s)),
        rs(p, ts, agent_status_qos(), [this](const StatusEvent& e) {
          if (e.kind == StatusKind::kLivelinessChanged && e.change < 0) lost_writer = e.handle;
        }) {}
  std::vector<std::string> argv(int robots, int features, int humans, bool hold) const {
    std::vector<std::string> a = {PARALLAX_DDS_TEST_PUBLISHER,
                                  "--domain",
                                  std::to_string(domain),
                                  "--suffix",
                                  suffix,
                                  "--robots",
                                  std::to_string(robots),
                                  "--features",
                                  std::to_string(features),
                                  "--humans",
                                  std::to_string(humans)};
    if (hold) a.push_back("--hold");
    return a;
  }
  std::string uri;
  bool set;
  int domain;
  std::string suffix;
  Participant p;
  Topic<parallax_RobotKeyframe> tr;
  Topic<parallax_HumanKeyframe> th;
  Topic<parallax_AgentStatus> ts;
  std::atomic<InstanceHandle> lost_writer{};  // set by rs's liveliness callback
  Reader<parallax_RobotKeyframe> rr;
  Reader<parallax_HumanKeyframe> rh;
  Reader<parallax_AgentStatus> rs;
};

std::optional<AgentStatus> take_n_status(Fixture& f, InstanceHandle* writer = nullptr) {
  const auto end = Clock::now() + 5s;
  while (Clock::now() < end) {
    for (auto& s : f.rs.take()) {
      if (!s.info.valid_data) continue;
      auto d = from_msg(*s.data);
      if (writer) *writer = s.info.publication_handle;
      if (d.ok()) return d.value();
    }
    std::this_thread::sleep_for(10ms);
  }
  return std::nullopt;
}

TEST(TwoProcess, EveryKeyframeArrivesIntact) {
  constexpr int kRobots = 200, kFeatures = 200, kHumans = 200;
  Fixture f;
  ASSERT_TRUE(f.set);
  Child child(f.argv(kRobots, kFeatures, kHumans, false));
  ASSERT_GT(child.pid(), 0) << "cannot start " << PARALLAX_DDS_TEST_PUBLISHER;

  WaitSet ws;
  ReadCondition cr(f.rr), ch(f.rh);
  ws.attach(cr, AttachToken{1});
  ws.attach(ch, AttachToken{2});
  std::set<KeyframeSeq> robot_seqs, human_seqs;
  int robot_bad = 0, human_bad = 0;
  std::string first_problem;
  const auto t0 = Clock::now();
  const auto deadline = t0 + 90s;
  while ((robot_seqs.size() < kRobots || human_seqs.size() < kHumans) && Clock::now() < deadline) {
    ws.wait(200ms);
    for (auto& s : f.rr.take()) {
      if (!s.info.valid_data) continue;
      const auto d = from_msg(*s.data);
      const bool ok =
          d.ok() && d.value().seq >= 0 && d.value().seq < kRobots &&
          test::checksum(d.value()) == test::checksum(test::make_robot_keyframe(
                                           static_cast<std::uint64_t>(d.value().seq), kFeatures, 3, d.value().seq));
      if (ok && robot_seqs.insert(d.value().seq).second) continue;
      ++robot_bad;
      if (first_problem.empty()) first_problem = d.ok() ? "robot keyframe checksum/duplicate" : d.reason();
    }
    for (auto& s : f.rh.take()) {
      if (!s.info.valid_data) continue;
      const auto d = from_msg(*s.data);
      const bool ok =
          d.ok() && d.value().seq >= 0 && d.value().seq < kHumans &&
          test::checksum(d.value()) == test::checksum(test::make_human_keyframe(
                                           1000 + static_cast<std::uint64_t>(d.value().seq), 9, d.value().seq));
      if (ok && human_seqs.insert(d.value().seq).second) continue;
      ++human_bad;
      if (first_problem.empty()) first_problem = d.ok() ? "human keyframe checksum/duplicate" : d.reason();
    }
    if (const int rc = child.poll(); rc > 0) FAIL() << "publisher exited early with " << rc;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(robot_seqs.size(), static_cast<std::size_t>(kRobots));
  EXPECT_EQ(human_seqs.size(), static_cast<std::size_t>(kHumans));
  EXPECT_EQ(robot_bad, 0) << first_problem;
  EXPECT_EQ(human_bad, 0) << first_problem;
  EXPECT_EQ(child.wait(30s), 0) << "publisher exit status";
  RecordProperty("seconds", std::to_string(seconds));
  std::printf("received %d robot + %d human keyframes in %.2f s\n", kRobots, kHumans, seconds);
  // The publisher's final status reports what it sent; a keyframe of 200 features is
  // ~80 kB and a raw human keyframe ~307 kB of CDR.
  const auto st = take_n_status(f);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->keyframes_sent, kRobots + kHumans);
  EXPECT_GT(st->bytes_sent, kHumans * 640LL * 480LL);
}

/// Runs the publisher with CYCLONEDDS_URI=uri, its stderr to `err`; returns the exit code.
int run_publisher_with_config(const std::string& uri, const std::string& err) {
  const std::string saved = std::getenv("CYCLONEDDS_URI") ? std::getenv("CYCLONEDDS_URI") : "";
  setenv("CYCLONEDDS_URI", uri.c_str(), 1);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const std::string dom = std::to_string(test::isolated_domain_id());
  std::vector<std::string> args = {PARALLAX_DDS_TEST_PUBLISHER, "--domain", dom, "--suffix", "_cfg"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  setenv("CYCLONEDDS_URI", saved.c_str(), 1);
  if (rc != 0) return -1;
  int st = 0;
  for (int i = 0; i < 1000 && ::waitpid(pid, &st, WNOHANG) == 0; ++i) std::this_thread::sleep_for(10ms);
  if (::waitpid(pid, &st, WNOHANG) == 0) {  // still running after 10 s
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &st, 0);
    return -2;
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(TwoProcess, BadDdsConfigurationExitsTwoNamingTheFile) {
  const std::string out = std::string(PARALLAX_TEST_OUTPUT_DIR) + "/bad_config" + test::isolated_suffix();
  // Missing file.
  EXPECT_EQ(run_publisher_with_config("file:///nonexistent/cyclone.xml", out + ".err"), 2);
  EXPECT_NE(slurp(out + ".err").find("/nonexistent/cyclone.xml"), std::string::npos) << slurp(out + ".err");
  // Invalid content (unknown element): Cyclone refuses it.
  {
    std::ofstream f(out + ".xml");
    f << "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast><MaxMessageSizeTypo>1</MaxMessageSizeTypo></General></Domain></"
         "CycloneDDS>\n";
  }
  EXPECT_EQ(run_publisher_with_config("file://" + out + ".xml", out + ".err"), 2);
  EXPECT_NE(slurp(out + ".err").find(out + ".xml"), std::string::npos) << slurp(out + ".err");
}

TEST(TwoProcess, KilledPublisherIsNoticedWithinTheLease) {
  Fixture f;
  ASSERT_TRUE(f.set);
  Child child(f.argv(1, 10, 0, true));
  ASSERT_GT(child.pid(), 0);
  InstanceHandle writer;
  ASSERT_TRUE(take_n_status(f, &writer).has_value());
  ASSERT_EQ(f.rs.status().alive_writers, 1);
  child.kill(SIGKILL);  // no clean-up: only the lease can tell
  ASSERT_EQ(child.wait(10s), 128 + SIGKILL);
  const auto t0 = Clock::now();
  while (f.rs.status().alive_writers > 0 && Clock::now() - t0 < 30s) std::this_thread::sleep_for(20ms);
  const auto dt = Clock::now() - t0;
  EXPECT_EQ(f.rs.status().alive_writers, 0);
  EXPECT_EQ(f.rs.status().not_alive_writers, 1);
  // The liveliness event names the writer that vanished (the publication handle seen in
  // the SampleInfo of its samples): how the initializer knows which agent to drop.
  EXPECT_EQ(f.lost_writer.load(), writer);
  std::printf("killed publisher noticed after %.2f s (lease %.1f s)\n", std::chrono::duration<double>(dt).count(),
              std::chrono::duration<double>(kAgentLease).count());
  EXPECT_LT(dt, kAgentLease + 1s);
}

}  // namespace
}  // namespace parallax::dds
