// What real processes leave behind when writing fails or when they are killed:
//  * on a full filesystem (a small tmpfs, filled), parallax-robot, `parallax slam` and
//    `parallax run` exit 1 naming the file and "No space left on device" (they used to print
//    their summary and exit 0 over 0-byte files);
//  * a robot, a human and an initializer SIGKILLed mid-run leave whole files: the last
//    metrics.json they wrote, and their streamed logs ending at a row boundary, which the
//    report loader reads without a problem.
// Each test has its own DDS domain (50-59, apart from the other integration tests) and folder.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "full_tmpfs.hpp"
#include "process_group.hpp"

#include "parallax/eval/csv.hpp"
#include "parallax/eval/trajectory.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;

const fs::path kBin = PARALLAX_BIN_DIR;
const fs::path kSource = PARALLAX_SOURCE_DIR;
const std::string kOffice = (kSource / "deploy/scenarios/office.pbtxt").string();

int test_domain(int k) {
  return 50 + k;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "io" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string text_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Runs one command to completion (bounded); returns its exit code (-1 on timeout).
int run(const std::vector<std::string>& argv, const fs::path& log, std::chrono::seconds timeout) {
  ProcessGroup g;
  g.spawn(ChildSpec{"cmd", argv, log.string()});
  int code = -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (g.poll(
      std::chrono::milliseconds(100), [](std::size_t, const std::string&) {}, [&](std::size_t, int c) { code = c; })) {
    if (std::chrono::steady_clock::now() > deadline) {
      g.terminate_all();
      ADD_FAILURE() << argv[0] << " timed out (log " << log << ")";
      return -1;
    }
  }
  return code;
}

// --- full disk ----------------------------------------------------------------------------

/// Runs `argv` with its output folder `out` (made first) on a full tmpfs; expects exit 1 and a
/// message naming a file in `out` with the OS error.
void expect_full_disk_failure(const std::string& name, std::vector<std::string> argv, const std::string& out_rel) {
  const fs::path base = fresh_dir(name);
  test::FullTmpfs tmpfs(base / "mnt", 256);
  if (!tmpfs.ok()) GTEST_SKIP() << tmpfs.why_not();
  const fs::path out = tmpfs.dir() / out_rel;
  fs::create_directories(out);
  ASSERT_TRUE(tmpfs.fill());
  argv.push_back("--out");
  argv.push_back(out.string());
  const fs::path log = base / "log.txt";  // off the full filesystem
  const int code = run(argv, log, std::chrono::seconds(120));
  const std::string text = text_of(log);
  EXPECT_EQ(code, 1) << text;
  EXPECT_NE(text.find("error: " + out.string() + "/"), std::string::npos)
      << "no error naming a file in " << out << ":\n"
      << text;
  EXPECT_NE(text.find(": No space left on device"), std::string::npos) << text;
  if (const auto at = text.rfind("error: "); at != std::string::npos) std::cout << "message: " << text.substr(at);
}

TEST(FullDisk, RobotExitsOneNamingTheFile) {
  expect_full_disk_failure(
      "full-robot",
      {(kBin / "parallax-robot").string(), "--id", "1", "--solo", "--scenario", kOffice, "--frames", "20"}, "robot");
}

TEST(FullDisk, SlamExitsOneNamingTheFile) {
  expect_full_disk_failure("full-slam", {(kBin / "parallax").string(), "slam", "--scenario", kOffice, "--frames", "20"},
                           "slam");
}

TEST(FullDisk, LauncherExitsOneNamingTheFile) {
  // Every agent fails on its first write (exit 1); the launcher then cannot write run.json.
  expect_full_disk_failure(
      "full-run",
      {(kBin / "parallax").string(), "run", kOffice, "--frames", "20", "--domain", std::to_string(test_domain(1))},
      "run");
}

// --- killed agents ------------------------------------------------------------------------

/// pid of the child of `parent` running `exe` (a path ending in it), or -1.
pid_t child_running(pid_t parent, const std::string& exe) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string pid = e.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid != parent) continue;
    std::ifstream cmd(e.path() / "cmdline");
    std::string argv0;
    std::getline(cmd, argv0, '\0');
    if (argv0.size() >= exe.size() && argv0.compare(argv0.size() - exe.size(), exe.size(), exe) == 0) {
      return static_cast<pid_t>(std::stol(pid));
    }
  }
  return -1;
}

/// Data rows of a CSV file as the report's loader reads it; every row must be whole.
std::size_t whole_rows(const fs::path& p, const std::vector<std::string>& columns) {
  const eval::CsvTable t = eval::CsvTable::read(p.string(), columns);
  EXPECT_TRUE(t.rejected().empty()) << p << ": " << t.rejected().front().reason;
  return t.rows();
}

std::size_t data_lines(const fs::path& p) {
  const std::string t = text_of(p);
  const auto n = static_cast<std::size_t>(std::count(t.begin(), t.end(), '\n'));
  return n > 0 ? n - 1 : 0;  // less the header
}

TEST(Kill, KilledAgentsLeaveWholeFiles) {
  const fs::path base = fresh_dir("kill");
  const fs::path run_dir = base / "run";
  ProcessGroup g;
  g.spawn(ChildSpec{"launcher",
                    {(kBin / "parallax").string(), "run", kOffice, "--realtime", "--domain",
                     std::to_string(test_domain(2)), "--out", run_dir.string()},
                    (base / "launcher.log").string()});
  const pid_t launcher = g.pid(0);
  // Wait until each agent has produced output: a served keyframe's matches, a human keyframe,
  // a few seconds of robot frames (past the first periodic rewrite of metrics.json).
  const fs::path robot = run_dir / "robot-1", init = run_dir / "initializer";
  fs::path human;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  bool ready = false;
  int launcher_code = -1;
  auto pump = [&] {
    g.poll(
        std::chrono::milliseconds(100), [](std::size_t, const std::string&) {},
        [&](std::size_t, int c) { launcher_code = c; });
  };
  while (!ready && launcher_code < 0 && std::chrono::steady_clock::now() < deadline) {
    pump();
    if (human.empty() && fs::is_directory(run_dir)) {
      for (const auto& e : fs::directory_iterator(run_dir))
        if (e.path().filename().string().rfind("human-", 0) == 0) human = e.path();
    }
    ready = !human.empty() && data_lines(init / "matches.csv") > 0 && data_lines(human / "keyframes.csv") > 0 &&
            data_lines(robot / "frames.csv") > 75;  // 2.5 s at 30 Hz
  }
  ASSERT_TRUE(ready) << "the agents produced no output in time; see " << base;
  std::map<std::string, pid_t> pids;
  for (const char* exe : {"parallax-robot", "parallax-human", "parallax-initializer"}) {
    pids[exe] = child_running(launcher, exe);
    ASSERT_GT(pids[exe], 0) << exe << " not found among the launcher's children";
  }
  for (const auto& [exe, pid] : pids) ::kill(pid, SIGKILL);
  // The launcher sees the agents die, stops, writes run.json and evaluates.
  while (launcher_code < 0 && std::chrono::steady_clock::now() < deadline + std::chrono::seconds(30)) pump();
  EXPECT_EQ(launcher_code, 1) << "see " << base / "launcher.log";

  // metrics.json: the last complete version, rewritten while running (not only the first).
  for (const fs::path& d : {robot, human, init}) {
    const std::string m = text_of(d / "metrics.json");
    const auto j = nlohmann::json::parse(m, nullptr, false);
    EXPECT_TRUE(j.is_object()) << d / "metrics.json"
                               << " is not whole JSON: " << m;
  }
  const auto rm = nlohmann::json::parse(text_of(robot / "metrics.json"), nullptr, false);
  if (rm.is_object()) {
    EXPECT_GT(rm.value("frames", 0LL), 30) << "metrics.json not rewritten while running";
  }
  // Streamed logs: whole rows, read by the loaders.
  EXPECT_GT(whole_rows(robot / "frames.csv", {"frame", "coop_applied", "time_ms"}), 75u);
  EXPECT_GT(whole_rows(init / "matches.csv", {"robot_id", "keyframe_seq", "feature_id", "status"}), 0u);
  EXPECT_GT(whole_rows(human / "keyframes.csv", {"seq", "stamp"}), 0u);
  for (const fs::path& f : {robot / "trajectory.txt", robot / "groundtruth.txt", human / "trajectory.txt"}) {
    const eval::TumFile t = eval::read_tum(f.string());
    EXPECT_TRUE(t.rejected.empty()) << f << ": " << t.rejected.front().reason;
    EXPECT_GT(t.trajectory.size(), 0u) << f;
  }
  // The launcher's evaluation read them: its report finds none of those files missing or
  // malformed (what it says about matches.csv for want of the robot's final landmarks.csv,
  // which a killed robot does not write, is not about the file).
  const auto report = nlohmann::json::parse(text_of(run_dir / "report.json"), nullptr, false);
  ASSERT_TRUE(report.is_object()) << "no report.json; see " << base;
  for (const auto& p : report.value("problems", nlohmann::json::array())) {
    const std::string file = p.value("file", ""), reason = p.value("reason", "");
    for (const char* f : {"metrics.json", "frames.csv", "matches.csv", "keyframes.csv", "trajectory.txt"}) {
      if (file.find(f) == std::string::npos) continue;
      for (const char* bad : {"missing", "rejected", "truncated", "JSON", "no valid", "cannot"}) {
        EXPECT_EQ(reason.find(bad), std::string::npos) << "report problem: " << p.dump();
      }
    }
  }
}

}  // namespace
}  // namespace parallax
