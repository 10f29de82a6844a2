// Recordings (parallax::bag): the rosbag2 sqlite3 layout written and read back, files that are
// not a recording (or a newer one, or cut) refused naming the file, and a writer killed
// mid-recording leaving a file that reads every committed sample.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>

#include "parallax/bag/bag.hpp"
#include "parallax/base/errors.hpp"

namespace parallax::bag {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path fresh(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "bag";
  fs::create_directories(d);
  const fs::path p = d / name;
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(p.string() + ext);
  return p;
}

Message message(std::int64_t topic, std::int64_t t, unsigned char fill, std::size_t n) {
  Message m;
  m.topic_id = topic;
  m.timestamp_ns = t;
  m.source_timestamp_ns = t - 1000;
  m.writer_guid = std::vector<unsigned char>(16, fill);
  m.data = std::vector<unsigned char>(n, fill);
  return m;
}

std::string error_of(const fs::path& p) {
  try {
    Reader r(p);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError for " << p;
  return "";
}

TEST(Bag, WritesTheRosbag2LayoutAndReadsItBack) {
  const fs::path p = fresh("round_trip.db3");
  {
    Writer w(p, {{"domain", "42"}});
    const auto a = w.add_topic({0, "parallax_robot_keyframe", "parallax::RobotKeyframe", "cdr", "- history: 1\n"});
    const auto b = w.add_topic({0, "parallax_human_keyframe", "parallax::HumanKeyframe", "cdr", ""});
    w.write(message(a, 300, 1, 10));
    w.write(message(b, 100, 2, 20000));
    w.write(message(a, 200, 3, 0));
    EXPECT_EQ(w.messages_written(), 3);
  }
  // The rosbag2 tables as bag tools read them.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(p.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto scalar = [&](const char* sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &s, nullptr), SQLITE_OK) << sql;
    std::string v = sqlite3_step(s) == SQLITE_ROW ? reinterpret_cast<const char*>(sqlite3_column_text(s, 0)) : "";
    sqlite3_finalize(s);
    return v;
  };
  EXPECT_EQ(scalar("SELECT schema_version || ' ' || ros_distro FROM schema"), "3 humble");
  EXPECT_EQ(scalar("SELECT count(*) FROM messages"), "3");
  EXPECT_EQ(scalar("SELECT group_concat(name || ':' || type || ':' || serialization_format) FROM topics"),
            "parallax_robot_keyframe:parallax::RobotKeyframe:cdr,parallax_human_keyframe:parallax::HumanKeyframe:cdr");
  EXPECT_EQ(scalar("SELECT length(data) FROM messages WHERE timestamp = 100"), "20000");
  sqlite3_close(db);

  Reader r(p);
  ASSERT_EQ(r.topics().size(), 2u);
  EXPECT_EQ(r.topics()[0].offered_qos_profiles, "- history: 1\n");
  EXPECT_EQ(r.info().at("domain"), "42");
  EXPECT_EQ(r.info().at("format_version"), "1");
  EXPECT_EQ(r.message_count(), 3);
  std::vector<std::int64_t> stamps;
  r.for_each([&](const Message& m) {
    stamps.push_back(m.timestamp_ns);
    EXPECT_EQ(m.source_timestamp_ns, m.timestamp_ns - 1000);
    EXPECT_EQ(m.writer_guid.size(), 16u);
    return true;
  });
  EXPECT_EQ(stamps, (std::vector<std::int64_t>{100, 200, 300}));  // reception order
  EXPECT_THROW(Writer(p, {}), ConfigError);                       // never overwritten
}

TEST(Bag, WhatIsNotARecordingIsRefusedNamingTheFile) {
  const fs::path junk = fresh("junk.db3");
  std::ofstream(junk) << std::string(5000, 'x');
  EXPECT_THAT(error_of(junk), HasSubstr(junk.string()));
  const fs::path other = fresh("other.db3");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(other.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "CREATE TABLE t(x)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_THAT(error_of(other), HasSubstr("not a Parallax recording"));
  EXPECT_THAT(error_of(fresh("absent.db3")), HasSubstr("recording missing"));

  const fs::path newer = fresh("newer.db3");
  { Writer w(newer, {}); }
  ASSERT_EQ(sqlite3_open(newer.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "UPDATE parallax_recording SET value = '7' WHERE key = 'format_version'", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_THAT(error_of(newer), HasSubstr("recorded by a newer Parallax (format_version 7"));
}

TEST(Bag, ACutRecordingIsAnErrorNotACrash) {
  const fs::path p = fresh("cut.db3");
  {
    Writer w(p, {});
    const auto t = w.add_topic({0, "x", "parallax::X", "cdr", ""});
    for (int i = 0; i < 200; ++i) w.write(message(t, i, static_cast<unsigned char>(i), 4000));
  }
  fs::resize_file(p, fs::file_size(p) / 2);
  try {
    Reader r(p);
    r.for_each([](const Message&) { return true; });
    ADD_FAILURE() << "a recording cut in half read without an error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string()));
  }
}

// A writer SIGKILLed while writing: every sample committed before (flush_every 1: each one)
// is in the file, which opens and reads.
TEST(Bag, AKilledWriterLeavesAReadableFile) {
  const fs::path p = fresh("killed.db3");
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(pipefd[0]);
    Writer w(p, {}, Writer::Options{.flush_every = 1, .flush_period = std::chrono::milliseconds(0)});
    const auto t = w.add_topic({0, "x", "parallax::X", "cdr", ""});
    for (std::int64_t i = 0;; ++i) {
      w.write(message(t, i, 7, 3000));
      if (i == 500) {
        const char c = 'k';
        (void)!::write(pipefd[1], &c, 1);  // 501 committed: kill me
      }
    }
  }
  ::close(pipefd[1]);
  char c;
  ASSERT_EQ(::read(pipefd[0], &c, 1), 1);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  Reader r(p);
  std::int64_t n = 0, last = -1;
  r.for_each([&](const Message& m) {
    EXPECT_EQ(m.timestamp_ns, last + 1);
    last = m.timestamp_ns;
    ++n;
    return true;
  });
  std::cout << n << " samples in the killed writer's file\n";
  EXPECT_GE(n, 501);
  EXPECT_EQ(n, r.message_count());
}

}  // namespace
}  // namespace parallax::bag
