#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <sys/prctl.h>
#include <sys/wait.h>

#include "launch.hpp"
#include "process_group.hpp"
#include "progress.hpp"

#include "parallax/base/errors.hpp"

namespace parallax::cli {
namespace {

std::string tmp_log() {
  const auto dir = std::filesystem::path(PARALLAX_TEST_OUTPUT_DIR) / "launcher";
  std::filesystem::create_directories(dir);
  return (dir / ("child-" + std::to_string(getpid()) + ".log")).string();
}

bool process_exists(pid_t pid) {
  // A zombie still has /proc/<pid>; it counts as gone once its state is Z (nobody reaps it here).
  std::FILE* f = std::fopen(("/proc/" + std::to_string(pid) + "/stat").c_str(), "r");
  if (!f) return false;
  int p = 0;
  char comm[256], state = '?';
  const int n = std::fscanf(f, "%d %255s %c", &p, comm, &state);
  std::fclose(f);
  return n == 3 && state != 'Z';
}

TEST(ProcessGroup, ReadsLinesAndExitCodes) {
  ProcessGroup g;
  g.spawn({"a", {"/bin/sh", "-c", "echo '{\"x\":1}'; echo second; echo oops >&2; exit 3"}, tmp_log()});
  std::vector<std::string> lines;
  int code = -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (g.poll(
             std::chrono::milliseconds(50), [&](std::size_t, const std::string& l) { lines.push_back(l); },
             [&](std::size_t, int c) { code = c; }) &&
         std::chrono::steady_clock::now() < deadline) {
  }
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "{\"x\":1}");
  EXPECT_EQ(lines[1], "second");
  EXPECT_EQ(code, 3);
  EXPECT_FALSE(g.running(0));
}

TEST(ProcessGroup, TerminateAllEscalatesToSigkill) {
  ProcessGroup g;
  g.spawn({"polite", {"/bin/sleep", "100"}, tmp_log()});
  g.spawn({"stubborn", {"/bin/sh", "-c", "trap '' TERM; exec /bin/sleep 100"}, tmp_log()});
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const pid_t p0 = g.pid(0), p1 = g.pid(1);
  const auto t0 = std::chrono::steady_clock::now();
  g.terminate_all(std::chrono::milliseconds(500));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(took, std::chrono::seconds(5));
  EXPECT_FALSE(g.running(0));
  EXPECT_FALSE(g.running(1));
  EXPECT_FALSE(process_exists(p0));
  EXPECT_FALSE(process_exists(p1));
}

TEST(ProcessGroup, ChildrenDieWithTheLauncher) {
  // A stand-in launcher process starts a long-running child, reports its pid, then is
  // SIGKILLed (no chance to clean up): PR_SET_PDEATHSIG must still stop the child. The test
  // makes itself the subreaper, so the orphan is re-parented here (and not to whatever init
  // this machine runs, which might reap or kill it for its own reasons).
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t launcher = fork();
  ASSERT_GE(launcher, 0);
  if (launcher == 0) {
    close(fds[0]);
    ProcessGroup g;
    g.spawn({"child", {"/bin/sleep", "100"}, tmp_log()});
    const pid_t child = g.pid(0);
    if (write(fds[1], &child, sizeof child) != sizeof child) _exit(2);
    pause();
    _exit(0);
  }
  close(fds[1]);
  pid_t child = -1;
  ASSERT_EQ(read(fds[0], &child, sizeof child), static_cast<ssize_t>(sizeof child));
  close(fds[0]);
  ASSERT_TRUE(process_exists(child));
  kill(launcher, SIGKILL);
  int status = 0;
  waitpid(launcher, &status, 0);
  bool gone = false;
  for (int i = 0; i < 100 && !gone; ++i) {
    gone = !process_exists(child);
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(gone) << "child " << child << " outlived its launcher";
  if (!gone) kill(child, SIGKILL);
  waitpid(child, &status, 0);  // the orphan is ours to reap
  prctl(PR_SET_CHILD_SUBREAPER, 0);
}

TEST(ProcessGroup, MissingExecutableIsReportedAsExit127) {
  ProcessGroup g;
  g.spawn({"nothing", {"/nonexistent/parallax-robot"}, tmp_log()});
  int code = -1;
  while (g.poll(std::chrono::milliseconds(50), nullptr, [&](std::size_t, int c) { code = c; })) {
  }
  EXPECT_EQ(code, 127);
}

TEST(ProgressDisplay, PlainModePrintsOnlyChangedLines) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* mem = open_memstream(&buf, &len);
  {
    ProgressDisplay d(mem, 0);
    d.add_agent("robot-1");
    d.update("robot-1",
             {{"role", "robot"}, {"state", "running"}, {"frames", 10}, {"total_frames", 600}, {"features", 31}});
    d.render(true);
    d.render(true);  // unchanged: nothing more
    d.update("robot-1", {{"frames", 20}});
    d.render(true);
  }
  std::fclose(mem);
  const std::string out(buf, len);
  std::free(buf);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 2) << out;
  EXPECT_NE(out.find("frame    10/600"), std::string::npos) << out;
  EXPECT_NE(out.find("frame    20/600"), std::string::npos) << out;
  EXPECT_EQ(out.find("\033["), std::string::npos);
}

TEST(ProgressDisplay, TerminalModeRedrawsInPlace) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* mem = open_memstream(&buf, &len);
  {
    ProgressDisplay d(mem, 1);
    d.add_agent("robot-1");
    d.add_agent("human-2");
    d.render();
    d.finished("robot-1", 0);
    d.render();
  }
  std::fclose(mem);
  const std::string out(buf, len);
  std::free(buf);
  EXPECT_NE(out.find("\033[2A"), std::string::npos) << "second draw moves the cursor up over both lines";
  EXPECT_NE(out.find("done"), std::string::npos);
}

TEST(ProgressDisplay, AnAgentTheRunNeverStartedSaysSo) {
  ProgressDisplay d(stderr, 0);
  d.add_agent("robot-1");
  d.add_agent("initializer");
  d.finished("initializer", 2);
  EXPECT_NE(d.line("robot-1").find("starting"), std::string::npos) << d.line("robot-1");
  d.not_started("robot-1");
  EXPECT_NE(d.line("robot-1").find("not run"), std::string::npos) << d.line("robot-1");
  EXPECT_NE(d.line("initializer").find("exit 2"), std::string::npos) << d.line("initializer");
}

TEST(LaunchPlan, StartsServicesFirstAndSoloTwins) {
  const auto scenario = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/two_robots.pbtxt");
  LaunchSettings s;
  s.bin_dir = "/opt/bin";
  s.run_dir = "/tmp/run";
  s.scenario_path = "/x/two_robots.pbtxt";
  s.domain = 42;
  s.solo = true;
  const LaunchPlan plan = make_plan(scenario, s);
  int robots = 0, humans = 0, solo = 0, init = 0;
  bool seen_robot = false;
  for (const auto& a : plan.agents) {
    if (a.stage == AgentStage::kRobot) seen_robot = true;
    if (a.stage == AgentStage::kService) {
      EXPECT_FALSE(seen_robot) << "services must come before robots";
    }
    robots += a.role == "robot";
    humans += a.role == "human";
    init += a.role == "initializer";
    solo += a.mode == "solo";
    EXPECT_EQ(a.argv[0].rfind("/opt/bin/parallax-", 0), 0u);
    const auto dom = std::find(a.argv.begin(), a.argv.end(), "--domain");
    ASSERT_NE(dom, a.argv.end());
    EXPECT_EQ(*(dom + 1), "42");
    if (a.mode == "solo") {
      EXPECT_NE(std::find(a.argv.begin(), a.argv.end(), "--solo"), a.argv.end());
    }
  }
  EXPECT_EQ(init, 1);
  EXPECT_EQ(humans, 1);
  EXPECT_EQ(robots, 4);  // two robots, each cooperative and solo
  EXPECT_EQ(solo, 2);
}

// Runs cannot collide: a launcher takes a domain no one is on. Another participant (as another
// run's launcher or agent would be) on the first candidate sends it to a later one, and an
// explicitly requested busy domain is refused with the reason.
TEST(LaunchPlan, ClaimsADomainNoOneIsOn) {
  // A seed whose first candidate is in 60..99, a range no other test uses by design.
  std::uint32_t seed = 1;
  while (domain_candidates(seed)[0] < 60 || domain_candidates(seed)[0] > 99) ++seed;
  const int busy = domain_candidates(seed)[0];
  const auto order = domain_candidates(seed);
  EXPECT_EQ(order.size(), 200u);
  EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), 200u);
  EXPECT_EQ(*std::min_element(order.begin(), order.end()), 1);
  EXPECT_EQ(*std::max_element(order.begin(), order.end()), 200);
  {
    const DomainClaim free_claim = claim_domain(-1, std::chrono::milliseconds(500), seed);
    EXPECT_EQ(free_claim.domain, busy) << "nobody on it yet: the first candidate";
  }
  dds::Participant other(busy);
  const DomainClaim claim = claim_domain(-1, std::chrono::milliseconds(500), seed);
  EXPECT_NE(claim.domain, busy);
  ASSERT_TRUE(claim.holder);
  EXPECT_EQ(claim.holder->domain_id(), claim.domain);
  EXPECT_EQ(claim.holder->count_other_participants(std::chrono::milliseconds(200)), 0u);
  try {
    claim_domain(busy, std::chrono::milliseconds(500));
    ADD_FAILURE() << "a busy requested domain was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("DDS domain " + std::to_string(busy) + " is in use"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace parallax::cli
