// parallax record / replay with real processes over loopback DDS: a deterministic run recorded
// by `parallax run --record` and replayed into a fresh initializer gives the same matches as
// the live initializer; a recorder killed mid-run leaves a file that reads every sample it had
// committed; bad input is exit 2 naming the file or option. Domains 44–46 (40–49: see
// test_agents_integration.cpp).
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "process_group.hpp"

#include "parallax/bag/bag.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;
using namespace std::chrono_literals;

const fs::path kBin = PARALLAX_BIN_DIR;
const std::string kScenario = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "integration" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> sorted_lines(const fs::path& p) {
  std::vector<std::string> lines;
  std::istringstream in(slurp(p));
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::sort(lines.begin(), lines.end());
  return lines;
}

long long json_int(const fs::path& p, const char* key) {
  std::ifstream in(p);
  if (!in) return -1;
  const auto j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains(key)) return -1;
  return j[key].is_number() ? j[key].get<long long>() : std::stoll(j[key].get<std::string>());
}

/// Runs a command to completion (bounded); its exit code, -1 on timeout.
int run(const std::vector<std::string>& argv, const fs::path& log, std::chrono::seconds timeout) {
  ProcessGroup g;
  g.spawn(ChildSpec{"cmd", argv, log.string()});
  int code = -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (g.poll(
      100ms, [](std::size_t, const std::string&) {}, [&](std::size_t, int c) { code = c; })) {
    if (std::chrono::steady_clock::now() > deadline) {
      g.terminate_all();
      return -1;
    }
  }
  return code;
}

TEST(Recording, ARecordedRunReplayedIntoAFreshInitializerGivesTheSameMatches) {
  const fs::path dir = fresh_dir("recording_replay");
  const fs::path rec = dir / "run.db3";
  ASSERT_EQ(run({(kBin / "parallax").string(), "run", kScenario, "--deterministic", "--frames", "300", "--domain", "44",
                 "--record", rec.string(), "--out", (dir / "run").string(), "--no-eval"},
                dir / "launcher.log", 300s),
            0)
      << slurp(dir / "launcher.log");
  const fs::path live = dir / "run" / "initializer";
  const long long served = json_int(live / "metrics.json", "updates_sent");
  ASSERT_GT(served, 0) << slurp(live / "metrics.json");
  {
    const bag::Reader bag(rec);
    EXPECT_EQ(bag.info().at("domain"), "44");
    EXPECT_GT(bag.message_count(), served);
  }

  // A fresh deterministic initializer on another domain, fed by the replay of the keyframes.
  ProcessGroup g;
  const fs::path fresh = dir / "fresh_initializer";
  g.spawn(ChildSpec{"initializer",
                    {(kBin / "parallax-initializer").string(), "--id", "102", "--scenario", kScenario, "--domain", "45",
                     "--deterministic", "--out", fresh.string()},
                    (dir / "fresh_initializer.log").string()});
  const std::size_t replayer =
      g.spawn(ChildSpec{"replay",
                        {(kBin / "parallax").string(), "replay", rec.string(), "--domain", "45", "--topics",
                         "parallax_robot_keyframe,parallax_human_keyframe", "--linger", "120"},
                        (dir / "replay.log").string()});
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (json_int(fresh / "metrics.json", "updates_sent") < served && std::chrono::steady_clock::now() < deadline) {
    g.poll(
        200ms, [](std::size_t, const std::string&) {}, [](std::size_t, int) {});
  }
  g.terminate(replayer);
  g.terminate_all();
  EXPECT_EQ(json_int(fresh / "metrics.json", "updates_sent"), served) << slurp(dir / "fresh_initializer.log");
  const auto a = sorted_lines(live / "matches.csv"), b = sorted_lines(fresh / "matches.csv");
  EXPECT_GT(a.size(), 1u);
  EXPECT_EQ(a, b) << "the replayed initializer's matches differ from the live one's";
  EXPECT_EQ(slurp(dir / "replay.log").find("refused"), std::string::npos) << slurp(dir / "replay.log");
}

// SIGKILL mid-recording: the recorder commits at least every 0.5 s (before each status line),
// so the file reads, with at least the samples of its last status line.
TEST(Recording, AKilledRecorderLeavesAReadableFile) {
  const fs::path dir = fresh_dir("recording_killed");
  const fs::path rec = dir / "killed.db3";
  ProcessGroup g;
  long long reported = 0;
  const std::size_t recorder = g.spawn(
      ChildSpec{"recorder",
                {(kBin / "parallax").string(), "record", "--domain", "46", "--out", rec.string(), "--status-stdout"},
                (dir / "recorder.log").string()});
  g.spawn(ChildSpec{"human",
                    {(kBin / "parallax-human").string(), "--id", "101", "--scenario", kScenario, "--domain", "46",
                     "--realtime", "--frames", "600", "--out", (dir / "human").string()},
                    (dir / "human.log").string()});
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  pid_t pid = 0;
  while (reported < 6 && std::chrono::steady_clock::now() < deadline) {
    g.poll(
        100ms,
        [&](std::size_t i, const std::string& line) {
          if (i != recorder) return;
          const auto j = nlohmann::json::parse(line, nullptr, false);
          if (j.is_object() && j.contains("samples")) reported = j["samples"].get<long long>();
        },
        [](std::size_t, int) {});
  }
  ASSERT_GE(reported, 6) << slurp(dir / "recorder.log");
  pid = g.pid(recorder);
  ASSERT_GT(pid, 0);
  ::kill(pid, SIGKILL);
  g.terminate_all();
  const bag::Reader bag(rec);
  long long n = 0;
  bag.for_each([&](const bag::Message& m) {
    EXPECT_GT(m.data.size(), 4u);
    ++n;
    return true;
  });
  std::cout << reported << " samples reported before the kill, " << n << " in the file\n";
  EXPECT_GE(n, reported);
}

TEST(Recording, BadInputIsExitTwoNamingTheFileOrOption) {
  const fs::path dir = fresh_dir("recording_bad");
  std::ofstream(dir / "junk.db3") << "not a recording";
  EXPECT_EQ(run({(kBin / "parallax").string(), "replay", (dir / "junk.db3").string(), "--domain", "46",
                 "--wait-for-readers", "0"},
                dir / "junk.log", 30s),
            2);
  EXPECT_NE(slurp(dir / "junk.log").find((dir / "junk.db3").string()), std::string::npos) << slurp(dir / "junk.log");
  EXPECT_EQ(run({(kBin / "parallax").string(), "record", "--domain", "46", "--out", (dir / "junk.db3").string(),
                 "--duration", "1"},
                dir / "exists.log", 30s),
            2);
  EXPECT_NE(slurp(dir / "exists.log").find("exists (a recording is never overwritten)"), std::string::npos)
      << slurp(dir / "exists.log");
  EXPECT_EQ(run({(kBin / "parallax").string(), "record", "--domain", "46", "--out", (dir / "x.db3").string(),
                 "--topics", "parallax_robot_keyframe,bogus", "--duration", "1"},
                dir / "topic.log", 30s),
            2);
  EXPECT_NE(slurp(dir / "topic.log").find("--topics: 'bogus' is not a Parallax topic"), std::string::npos)
      << slurp(dir / "topic.log");
}

}  // namespace
}  // namespace parallax
