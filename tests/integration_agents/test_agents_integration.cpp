// Multi-process integration tests of the distributed system: real parallax-robot,
// parallax-human and parallax-initializer processes over loopback Cyclone DDS
// (deploy/cyclonedds/loopback.xml), each test on its own domain id, every child reaped.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>

#include "process_group.hpp"

#include "parallax/eval/map_metrics.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;

const fs::path kBin = PARALLAX_BIN_DIR;
const fs::path kSource = PARALLAX_SOURCE_DIR;

/// One DDS domain per test (k = 1…8, distinct for every test here), fixed: ctest runs these
/// tests as parallel processes, and ids derived from the pid could collide (seen in CI: two
/// runs on one domain, refused as duplicate agent ids). 2…9 is below the 100…219 the DDS
/// tests derive from their pid.
int test_domain(int k) {
  return 1 + k;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "integration" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << "missing " << p;
  if (!in) return nlohmann::json::object();
  return nlohmann::json::parse(in);
}

/// Runs one command to completion (bounded); returns its exit code (-1 on timeout).
int run(const std::vector<std::string>& argv, const fs::path& log, std::chrono::seconds timeout,
        std::vector<std::string>* lines = nullptr) {
  ProcessGroup g;
  g.spawn(ChildSpec{"cmd", argv, log.string()});
  int code = -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (g.poll(
      std::chrono::milliseconds(100),
      [&](std::size_t, const std::string& l) {
        if (lines) lines->push_back(l);
      },
      [&](std::size_t, int c) { code = c; })) {
    if (std::chrono::steady_clock::now() > deadline) {
      g.terminate_all();
      ADD_FAILURE() << argv[0] << " timed out after " << timeout.count() << " s (log " << log << ")";
      return -1;
    }
  }
  return code;
}

struct RobotResult {
  nlohmann::json metrics;
  double mean_depth_error = 0.0;
  std::size_t landmarks = 0;
};

RobotResult robot_result(const fs::path& dir) {
  RobotResult r;
  r.metrics = read_json(dir / "metrics.json");
  const auto lm = eval::read_landmarks_csv((dir / "landmarks.csv").string());
  const auto d = eval::landmark_depth_errors(lm.landmarks, 1.0);
  r.mean_depth_error = d.abs_m.mean;
  r.landmarks = d.with_truth;
  return r;
}

/// `parallax run SCENARIO --solo --deterministic`; returns the run folder.
fs::path launch(const std::string& scenario, const std::string& name, int domain) {
  const fs::path out = fresh_dir(name);
  const int code =
      run({(kBin / "parallax").string(), "run", (kSource / "deploy/scenarios" / scenario).string(), "--solo",
           "--deterministic", "--domain", std::to_string(domain), "--out", (out / "run").string()},
          out / "launcher.log", std::chrono::seconds(600));
  EXPECT_EQ(code, 0) << "parallax run failed; see " << out;
  return out / "run";
}

/// Per cooperative robot of a run: its result and that of its solo twin on the same frames.
struct Pair {
  std::string dir;
  int id = 0;
  RobotResult coop, solo;
};
std::vector<Pair> robot_pairs(const fs::path& run_dir) {
  std::vector<Pair> pairs;
  const auto manifest = read_json(run_dir / "run.json");
  for (const auto& a : manifest["agents"]) {
    if (a["role"] != "robot" || a["mode"] != "coop") continue;
    Pair p;
    p.dir = a["dir"].get<std::string>();
    p.id = a["id"].get<int>();
    p.coop = robot_result(run_dir / p.dir);
    p.solo = robot_result(run_dir / (p.dir + "-solo"));
    std::cout << p.dir << ": mean landmark depth error coop " << p.coop.mean_depth_error << " m (" << p.coop.landmarks
              << " landmarks), solo " << p.solo.mean_depth_error << " m (" << p.solo.landmarks
              << "); cooperative features applied " << p.coop.metrics["coop_features_applied"] << "\n";
    pairs.push_back(std::move(p));
  }
  return pairs;
}

/// Runs each scenario once per test binary invocation (the two office tests share a run).
const fs::path& office_run() {
  static const fs::path run = launch("office.pbtxt", "office", test_domain(1));
  return run;
}
const fs::path& two_robots_run() {
  static const fs::path run = launch("two_robots.pbtxt", "two_robots", test_domain(2));
  return run;
}

TEST(Agents, OfficeUpdatesArriveAndAreApplied) {
  const auto pairs = robot_pairs(office_run());
  ASSERT_EQ(pairs.size(), 1u);
  const auto& p = pairs[0];
  EXPECT_GT(p.coop.metrics["keyframes_sent"].get<long long>(), 0);
  EXPECT_GT(p.coop.metrics["updates_applied"].get<long long>(), 0);
  EXPECT_GT(p.coop.metrics["coop_features_applied"].get<long long>(), 0);
  EXPECT_EQ(p.solo.metrics["updates_applied"].get<long long>(), 0);
  EXPECT_EQ(p.solo.metrics["keyframes_sent"].get<long long>(), 0);
  EXPECT_GT(p.coop.landmarks, 20u);
  EXPECT_GT(p.solo.landmarks, 20u);
  EXPECT_TRUE(fs::exists(office_run() / "report.html"));
  // The initializer's match picture of the best-matched keyframe that carried its image, and
  // the report embeds it.
  const auto init = read_json(office_run() / "initializer" / "metrics.json");
  ASSERT_TRUE(init.contains("match_picture")) << init.dump();
  EXPECT_GT(init["match_picture"]["initialized"].get<int>(), 0);
  const cv::Mat pic = cv::imread((office_run() / "initializer" / "match.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(pic.empty());
  EXPECT_EQ(pic.cols, 2 * 640);
  const auto report = read_json(office_run() / "report.json");
  EXPECT_EQ(report.value("match_image", false), true) << "report.json does not mark the match image";
}

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << "missing " << p;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Deterministic mode (issue 6): the same scenario twice, on two domains, gives the same
// matches and the same map, bit for bit — however far ahead the human process runs (the
// initializer selects human keyframes causally; the robot applies each update at its
// keyframe's frame + lag). Its own two run folders: ctest runs the tests of this file as
// parallel processes, and office_run()'s folder belongs to the office tests.
TEST(Agents, DeterministicRunsRepeat) {
  const fs::path first = launch("office.pbtxt", "deterministic-1", test_domain(7));
  const fs::path again = launch("office.pbtxt", "deterministic-2", test_domain(8));
  for (const char* f : {"initializer/matches.csv", "robot-1/landmarks.csv", "robot-1/trajectory.txt"}) {
    const std::string a = file_text(first / f), b = file_text(again / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between two deterministic runs";
  }
  EXPECT_EQ(read_json(again / "initializer" / "metrics.json").value("causal_selection", false), true);
}

TEST(Agents, TwoRobotsEachGetOnlyTheirOwnUpdates) {
  const auto pairs = robot_pairs(two_robots_run());
  const auto init = read_json(two_robots_run() / "initializer" / "metrics.json");
  ASSERT_EQ(pairs.size(), 2u);
  for (const auto& p : pairs) {
    const auto& m = p.coop.metrics;
    EXPECT_GT(m["updates_applied"].get<long long>(), 0) << p.dir;
    // Partition + key: no update addressed to the other robot ever reached this one.
    EXPECT_EQ(m["rejected_by_reason"].value("landmark_update.robot_id", 0LL), 0) << p.dir;
    // Every update it applied answers one of its own keyframes, each at most once.
    EXPECT_LE(m["updates_applied"].get<long long>(), m["keyframes_sent"].get<long long>()) << p.dir;
    EXPECT_EQ(init["keyframes_per_robot"].value(std::to_string(p.id), -1LL), m["keyframes_sent"].get<long long>())
        << p.dir;
  }
}

TEST(Agents, MalformedKeyframesAreRejectedAndCountedAndServiceGoesOn) {
  const fs::path out = fresh_dir("malformed");
  const int domain = test_domain(3);
  ProcessGroup g;
  g.spawn(ChildSpec{"initializer",
                    {(kBin / "parallax-initializer").string(), "--id", "900", "--domain", std::to_string(domain),
                     "--out", (out / "initializer").string()},
                    (out / "initializer.log").string()});
  const int code = run({(kBin / "inject_keyframe").string(), "--domain", std::to_string(domain), "--robot-id", "77"},
                       out / "inject.log", std::chrono::seconds(60));
  EXPECT_EQ(code, 0) << "the valid keyframe after the malformed ones was not answered; see " << out;
  g.terminate_all(std::chrono::seconds(10));
  const auto m = read_json(out / "initializer" / "metrics.json");
  EXPECT_EQ(m["messages_rejected"].get<long long>(), 5);
  EXPECT_EQ(m["rejected_by_reason"].value("robot_keyframe.patches missing", 0LL), 1) << m["rejected_by_reason"].dump();
  EXPECT_EQ(m["rejected_by_reason"].value("robot_keyframe.truncated sample", 0LL), 1) << m["rejected_by_reason"].dump();
  EXPECT_EQ(m["robot_keyframes"].get<long long>(), 1);
  EXPECT_EQ(m["updates_sent"].get<long long>(), 1);
  std::cout << "rejections by reason: " << m["rejected_by_reason"].dump() << "\n";
}

// One stranger cannot take the initializer down (it used to grow to 2.2 GB and die on
// 20000x20000 PNG keyframes): images over the size limit, a PNG whose header declares more than
// its sample says, and more humans than it holds are refused, counted by reason, and the
// service answers a robot. Its peak memory stays far below one decoded 12000x12000 image held
// per oversized keyframe (6 x 144 MB).
TEST(Agents, OversizedAndTooManyHumansAreRefusedAndTheInitializerLives) {
  const fs::path out = fresh_dir("oversized");
  const int domain = 40;  // 40-49: apart from test_domain() (2-9), the cooperation runs (20-39), the launcher test
                          // (50-99), the DDS tests (100-219)
  ProcessGroup g;
  g.spawn(ChildSpec{"initializer",
                    {(kBin / "parallax-initializer").string(), "--id", "900", "--domain", std::to_string(domain),
                     "--out", (out / "initializer").string()},
                    (out / "initializer.log").string()});
  const int code =
      run({(kBin / "inject_human").string(), "--domain", std::to_string(domain), "--oversized", "6", "--humans", "20"},
          out / "inject.log", std::chrono::seconds(90));
  EXPECT_EQ(code, 0) << "the robot keyframe after the hostile human keyframes was not answered; see " << out;
  g.terminate_all(std::chrono::seconds(10));
  const auto m = read_json(out / "initializer" / "metrics.json");
  const auto& r = m["rejected_by_reason"];
  EXPECT_EQ(r.value("human_keyframe.intrinsics", 0LL), 6) << r.dump();       // over 4096 px a side
  EXPECT_EQ(r.value("human_keyframe.image.data", 0LL), 6) << r.dump();       // header declares 12000x12000
  EXPECT_EQ(r.value("human_keyframe.too many humans", 0LL), 4) << r.dump();  // 20 humans, 16 held
  EXPECT_EQ(m["human_keyframes"].get<long long>(), 16);
  EXPECT_EQ(m["updates_sent"].get<long long>(), 1);
  EXPECT_LT(m["max_rss_mb"].get<double>(), 400.0);
  std::cout << "initializer peak RSS " << m["max_rss_mb"].get<double>() << " MB; rejections " << r.dump() << "\n";
}

// An agent whose stdout reader is gone (the launcher killed) does not die of SIGPIPE on its
// next status line: it carries on, and on SIGTERM it exits normally and writes its metrics.
TEST(Agents, ClosedStdoutDoesNotKillAnAgent) {
  const fs::path out = fresh_dir("sigpipe");
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const std::string bin = (kBin / "parallax-initializer").string(), domain = std::to_string(test_domain(6));
  const std::string dir = (out / "initializer").string(), log = (out / "initializer.log").string();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(fds[1], STDOUT_FILENO);
    const int err = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) ::dup2(err, STDERR_FILENO);
    ::close(fds[0]);
    ::close(fds[1]);
    ::execl(bin.c_str(), bin.c_str(), "--id", "900", "--domain", domain.c_str(), "--out", dir.c_str(),
            "--status-stdout", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  char first[64];
  ASSERT_GT(::read(fds[0], first, sizeof first), 0) << "no status line; see " << log;
  ::close(fds[0]);                                       // the reader goes away, as with a killed launcher
  std::this_thread::sleep_for(std::chrono::seconds(3));  // status lines keep coming: EPIPE now
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WNOHANG), 0) << "the initializer died without its stdout; see " << log;
  ::kill(pid, SIGTERM);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  if (WIFEXITED(status)) {
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  EXPECT_TRUE(fs::exists(out / "initializer" / "metrics.json"));
}

// A paused human (SIGSTOP for 5 s: longer than the 2 s liveliness lease) is not a dead one:
// the initializer keeps its keyframes through initializer.human_grace_s (30 s) and welcomes it
// back when its liveliness returns.
TEST(Agents, PausedHumanIsWelcomedBack) {
  const fs::path out = fresh_dir("paused");
  const std::string domain = std::to_string(test_domain(9));
  const std::string scenario = (kSource / "deploy/scenarios/office.pbtxt").string();
  ProcessGroup g;
  g.spawn(ChildSpec{"initializer",
                    {(kBin / "parallax-initializer").string(), "--id", "900", "--domain", domain, "--out",
                     (out / "initializer").string()},
                    (out / "initializer.log").string()});
  const std::size_t human =
      g.spawn(ChildSpec{"human",
                        {(kBin / "parallax-human").string(), "--id", "101", "--scenario", scenario, "--domain", domain,
                         "--realtime", "--out", (out / "human").string()},
                        (out / "human.log").string()});
  // Each step waits for what the initializer reports (metrics.json, rewritten every 2 s), not
  // for a fixed time: on a loaded machine the human starts late, the lease (2 s) then expires
  // within seconds, and the grace period (30 s) is far away.
  const fs::path metrics = out / "initializer" / "metrics.json";
  auto wait_for = [&](const char* key, long long at_least, std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      g.poll(
          std::chrono::milliseconds(100), [](std::size_t, const std::string&) {}, [](std::size_t, int) {});
      std::ifstream in(metrics);
      const auto j = nlohmann::json::parse(in, nullptr, false);  // absent or being replaced: try again
      if (!j.is_discarded() && j.value(key, 0LL) >= at_least) return true;
    }
    return false;
  };
  ASSERT_TRUE(wait_for("human_keyframes", 2, std::chrono::seconds(60))) << "no human keyframes; see " << out;
  ASSERT_EQ(::kill(g.pid(human), SIGSTOP), 0);
  const bool lost = wait_for("humans_liveliness_lost", 1, std::chrono::seconds(15));
  ASSERT_EQ(::kill(g.pid(human), SIGCONT), 0);
  EXPECT_TRUE(lost) << "the pause did not outlast the lease; see " << out;
  EXPECT_TRUE(wait_for("humans_back", 1, std::chrono::seconds(20))) << "see " << out;
  g.terminate_all(std::chrono::seconds(10));
  const auto m = read_json(out / "initializer" / "metrics.json");
  EXPECT_GE(m.value("humans_liveliness_lost", 0LL), 1) << "the pause did not outlast the lease; see " << out;
  EXPECT_GE(m.value("humans_back", 0LL), 1) << "see " << out;
  EXPECT_EQ(m.value("humans_dropped", -1LL), 0) << "a paused human's history was dropped; see " << out;
}

TEST(Agents, InitializerRestartMidRunRobotGoesSoloThenResumes) {
  const fs::path out = fresh_dir("restart");
  const int domain = test_domain(4);
  const std::string scenario = (kSource / "deploy/scenarios/office.pbtxt").string();
  auto init_argv = [&] {
    return std::vector<std::string>{(kBin / "parallax-initializer").string(),
                                    "--id",
                                    "900",
                                    "--domain",
                                    std::to_string(domain),
                                    "--out",
                                    (out / "initializer").string()};
  };
  ProcessGroup g;
  g.spawn(ChildSpec{"human",
                    {(kBin / "parallax-human").string(), "--id", "101", "--scenario", scenario, "--domain",
                     std::to_string(domain), "--realtime", "--out", (out / "human").string()},
                    (out / "human.log").string()});
  std::size_t init_index = g.spawn(ChildSpec{"initializer", init_argv(), (out / "initializer-1.log").string()});
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const std::size_t robot = g.spawn(ChildSpec{
      "robot",
      {(kBin / "parallax-robot").string(), "--id", "1", "--scenario", scenario, "--domain", std::to_string(domain),
       "--realtime", "--frames", "450", "--status-stdout", "--out", (out / "robot").string()},
      (out / "robot.log").string()});
  long long frames = 0;
  int robot_code = -1;
  bool killed = false, restarted = false;
  long long killed_at = 0, restarted_at = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  while (robot_code < 0 && std::chrono::steady_clock::now() < deadline) {
    g.poll(
        std::chrono::milliseconds(50),
        [&](std::size_t i, const std::string& l) {
          if (i != robot) return;
          auto j = nlohmann::json::parse(l, nullptr, false);
          if (j.is_object() && j.contains("frames")) frames = j["frames"].get<long long>();
        },
        [&](std::size_t i, int c) {
          if (i == robot) robot_code = c;
        });
    if (!killed && frames >= 120) {
      kill(g.pid(init_index), SIGKILL);
      killed = true;
      killed_at = frames;
    }
    if (killed && !restarted && frames >= 240) {
      init_index = g.spawn(ChildSpec{"initializer-2", init_argv(), (out / "initializer-2.log").string()});
      restarted = true;
      restarted_at = frames;
    }
  }
  g.terminate_all();
  ASSERT_TRUE(killed && restarted) << "robot reached only frame " << frames;
  EXPECT_EQ(robot_code, 0) << "the robot must survive the initializer's death";
  const auto m = read_json(out / "robot" / "metrics.json");
  int before = 0, after = 0;
  for (const auto& u : m["updates_log"]) {
    const long long f = u["frame"].get<long long>();
    before += f <= killed_at;
    after += f > restarted_at;
  }
  EXPECT_GT(before, 0) << "no cooperation before the kill";
  EXPECT_GT(after, 0) << "cooperation did not resume after the restart";
  EXPECT_EQ(m["frames"].get<long long>(), 450);
  std::cout << "updates before kill (frame " << killed_at << "): " << before << ", after restart (frame "
            << restarted_at << "): " << after << "\n";
}

TEST(Agents, AgentIdUsedTwiceIsRefused) {
  const fs::path out = fresh_dir("duplicate_id");
  const int domain = test_domain(5);
  ProcessGroup g;
  g.spawn(ChildSpec{"first",
                    {(kBin / "parallax-initializer").string(), "--id", "5", "--domain", std::to_string(domain)},
                    (out / "first.log").string()});
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const int code = run({(kBin / "parallax-initializer").string(), "--id", "5", "--domain", std::to_string(domain)},
                       out / "second.log", std::chrono::seconds(30));
  g.terminate_all();
  EXPECT_EQ(code, 2);
  std::ifstream log(out / "second.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("already used"), std::string::npos) << text;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Two runs on one domain used to mix (run A's initializer served run B's robot): a launcher now
// refuses a domain someone is on, before it starts anything.
TEST(Agents, RunOnADomainInUseIsRefusedBeforeAnythingStarts) {
  const fs::path out = fresh_dir("busy_domain");
  const int domain = 41;  // see the oversized-human test
  ProcessGroup g;
  g.spawn(ChildSpec{"other run's initializer",
                    {(kBin / "parallax-initializer").string(), "--id", "3", "--domain", std::to_string(domain)},
                    (out / "other.log").string()});
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const int code = run({(kBin / "parallax").string(), "run", (kSource / "deploy/scenarios/two_robots.pbtxt").string(),
                        "--domain", std::to_string(domain), "--frames", "20", "--out", (out / "run").string()},
                       out / "launcher.log", std::chrono::seconds(60));
  g.terminate_all();
  EXPECT_EQ(code, 2);
  const std::string log = read_text(out / "launcher.log");
  EXPECT_NE(log.find("DDS domain 41 is in use"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out / "run" / "robot-1")) << "an agent was started";
}

// An agent refused at start (here: a configuration only the agents read) stops the whole run
// with one error naming it, before the robots start (they used to be started regardless).
TEST(Agents, AnAgentRefusedAtStartStopsTheWholeRun) {
  const fs::path out = fresh_dir("refused_agent");
  {
    std::ofstream cfg(out / "agents.pbtxt");
    cfg << "initializer { max_humans: 0 }\n";
  }
  const int code =
      run({(kBin / "parallax").string(), "run", (kSource / "deploy/scenarios/two_robots.pbtxt").string(), "--domain",
           "42", "--frames", "20", "--config", (out / "agents.pbtxt").string(), "--out", (out / "run").string()},
          out / "launcher.log", std::chrono::seconds(60));
  EXPECT_EQ(code, 1);
  const std::string log = read_text(out / "launcher.log");
  EXPECT_NE(log.find("stopped the run: "), std::string::npos) << log;
  EXPECT_NE(log.find("max_humans"), std::string::npos) << log;
  EXPECT_NE(log.find("robot-1            not run"), std::string::npos) << "the progress display's last word; " << log;
  const auto manifest = read_json(out / "run" / "run.json");
  EXPECT_TRUE(manifest.contains("stopped_because")) << manifest.dump();
  for (const auto& a : manifest["agents"]) {
    if (a["role"] == "robot") {
      EXPECT_EQ(a["exit_code"].get<int>(), -1) << a["name"] << " was started";
    }
  }
}

}  // namespace
}  // namespace parallax
