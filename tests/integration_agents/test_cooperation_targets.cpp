// Does cooperation help, and never hurt? Deterministic `parallax run SCENARIO --solo` runs of
// the shipped scenarios (real robot, human and initializer processes over loopback DDS), each
// cooperative robot against its solo twin on the same frames (report.json `comparisons`,
// eval::compare_cooperation), with the thresholds of the issue "Cooperation that never hurts a
// robot". A target not met yet is a DISABLED_ test with a note: run it with
// --gtest_also_run_disabled_tests.
//
// ctest runs every test as its own process, in parallel: a scenario's run is shared between
// the tests that judge it through a run folder guarded by a lock file (the first test to take
// the lock runs it, the others wait and read it; a folder made by other binaries or another
// scenario file is run again).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/file.h>

#include "process_group.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;

const fs::path kBin = PARALLAX_BIN_DIR;
const fs::path kSource = PARALLAX_SOURCE_DIR;

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return nlohmann::json::object();
  return nlohmann::json::parse(in, nullptr, false);
}

/// What makes a run folder reusable: the binaries' modification times and the inputs' text.
std::string run_key(const std::string& scenario, const std::string& config) {
  std::ostringstream k;
  for (const char* b : {"parallax", "parallax-robot", "parallax-human", "parallax-initializer"}) {
    k << b << ':' << fs::last_write_time(kBin / b).time_since_epoch().count() << ';';
  }
  k << std::hash<std::string>{}(file_text(kSource / "deploy/scenarios" / scenario)) << ';'
    << std::hash<std::string>{}(config);
  return k.str();
}

/// The run folder of `parallax run SCENARIO --solo --deterministic` with the agent config text
/// `config` (empty: defaults), on DDS domain `domain`, made once per build and inputs.
fs::path shared_run(const std::string& scenario, const std::string& name, int domain, const std::string& config = {}) {
  const fs::path dir = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "cooperation" / name;
  fs::create_directories(dir.parent_path());
  const fs::path lock_path = dir.string() + ".lock";
  const int fd = ::open(lock_path.c_str(), O_CREAT | O_RDWR, 0644);
  if (fd < 0 || ::flock(fd, LOCK_EX) != 0) {
    ADD_FAILURE() << "cannot lock " << lock_path;
    return dir / "run";
  }
  const std::string key = run_key(scenario, config);
  if (file_text(dir / "done") != key) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::vector<std::string> argv{(kBin / "parallax").string(),
                                  "run",
                                  (kSource / "deploy/scenarios" / scenario).string(),
                                  "--solo",
                                  "--deterministic",
                                  "--domain",
                                  std::to_string(domain),
                                  "--out",
                                  (dir / "run").string()};
    if (!config.empty()) {
      std::ofstream(dir / "agents.pbtxt") << config;
      argv.insert(argv.end(), {"--config", (dir / "agents.pbtxt").string()});
    }
    ProcessGroup g;
    g.spawn(ChildSpec{"parallax run", argv, (dir / "launcher.log").string()});
    int code = -1;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(900);
    while (g.poll(
        std::chrono::milliseconds(200), [](std::size_t, const std::string&) {},
        [&](std::size_t, int c) { code = c; })) {
      if (std::chrono::steady_clock::now() > deadline) {
        g.terminate_all();
        break;
      }
    }
    if (code == 0) std::ofstream(dir / "done") << key;
    EXPECT_EQ(code, 0) << "parallax run " << scenario << " failed; see " << dir;
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  return dir / "run";
}

double num(const nlohmann::json& j, const char* k) {
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : std::nan("");
}

/// An integer field; protobuf's JSON mapping writes 64-bit integers as strings.
long long integer(const nlohmann::json& j, const char* k) {
  if (!j.contains(k)) return 0;
  if (j[k].is_number()) return j[k].get<long long>();
  if (j[k].is_string()) return std::stoll(j[k].get<std::string>());
  return 0;
}

std::vector<nlohmann::json> comparisons(const fs::path& run) {
  const auto report = read_json(run / "report.json");
  std::vector<nlohmann::json> out;
  for (const auto& c : report.value("comparisons", nlohmann::json::array())) out.push_back(c);
  return out;
}

/// Never worse: for every robot, coop paired depth error ≤ 1.05 × solo and coop trajectory
/// error (no alignment) ≤ 1.05 × solo.
void expect_never_worse(const fs::path& run, std::size_t robots) {
  const auto cs = comparisons(run);
  ASSERT_EQ(cs.size(), robots) << "one comparison per robot in " << run / "report.json";
  for (const auto& c : cs) {
    const int id = c.value("robot_id", -1);
    const double dc = num(c, "coop_paired_depth_error_m"), ds = num(c, "solo_paired_depth_error_m");
    const double ac = num(c, "coop_ate_m"), as = num(c, "solo_ate_m");
    std::cout << "robot " << id << ": paired depth error coop " << dc << " m, solo " << ds << " m ("
              << integer(c, "paired_landmarks") << " pairs); trajectory error coop " << ac << " m, solo " << as
              << " m; updates applied " << integer(c, "coop_updates_applied") << ", reverted "
              << integer(c, "coop_updates_reverted") << ", corrupted matches " << integer(c, "corrupted_matches")
              << "\n";
    ASSERT_TRUE(std::isfinite(dc) && std::isfinite(ds) && std::isfinite(ac) && std::isfinite(as)) << c.dump();
    EXPECT_LE(dc, 1.05 * ds) << "robot " << id << ": cooperation made the landmarks' depth worse";
    EXPECT_LE(ac, 1.05 * as) << "robot " << id << ": cooperation made the trajectory worse";
  }
}

/// Live match precision ≥ 95 % (the matcher's own matches: fault-injected rows excluded).
void expect_precision(const fs::path& run) {
  const auto m = read_json(run / "report.json")["matches"]["all"];
  const double p = num(m, "precision"), r = num(m, "recall");
  std::cout << "live matches: precision " << 100 * p << " % (" << integer(m, "correct") << " of "
            << integer(m, "judged") << "), recall " << 100 * r << " % (criterion " << m.value("criterion", "") << ")\n";
  ASSERT_GT(integer(m, "judged"), 0) << "no judged match";
  EXPECT_EQ(m.value("criterion", ""), "pixel");
  EXPECT_GE(p, 0.95);
}

/// Consistency: the cooperative robot's mean position NEES (3 dof, metrics.json) stays inside
/// the 95 % interval its solo twin is judged by — that of a χ²(3) variable, [0.216, 9.35], the
/// interval for one run, whose frames' errors are too correlated in time to count as
/// independent samples. Where the solo twin itself is outside it (the EKF's own
/// overconfidence, not cooperation's: DISABLED_FiltersInsideTheirNeesInterval), the
/// cooperative robot must not be more overconfident than its twin, within the never-worse
/// tolerance (≤ 1.05 × the twin's).
constexpr double kNeesLow = 0.216, kNeesHigh = 9.35;
void expect_consistent(const fs::path& run, bool both_inside = false) {
  const auto manifest = read_json(run / "run.json");
  for (const auto& a : manifest.value("agents", nlohmann::json::array())) {
    if (a.value("role", "") != "robot" || a.value("mode", "") != "coop") continue;
    const std::string dir = a["dir"].get<std::string>();
    const double coop = num(read_json(run / dir / "metrics.json"), "mean_nees_position");
    const double solo = num(read_json(run / (dir + "-solo") / "metrics.json"), "mean_nees_position");
    std::cout << dir << ": mean position NEES coop " << coop << ", solo " << solo << " (95 % interval [" << kNeesLow
              << ", " << kNeesHigh << "])\n";
    ASSERT_TRUE(std::isfinite(coop) && std::isfinite(solo)) << dir;
    EXPECT_GE(coop, kNeesLow) << dir;
    if (both_inside || solo <= kNeesHigh) {
      EXPECT_LE(coop, kNeesHigh) << dir << ": the cooperative filter is overconfident";
      if (both_inside) {
        EXPECT_LE(solo, kNeesHigh) << dir << ": the solo filter is overconfident";
      }
    } else {
      EXPECT_LE(coop, 1.05 * solo) << dir << ": cooperation made the (already overconfident) filter more overconfident";
    }
  }
}

int domain(int k) {
  return 20 + k;
}  // 20–39: apart from the other integration tests (2–9) and the pid-derived 100–219

const std::string kCorrupt = "initializer { corrupt_fraction: 0.2 }\n";

// --- every shipped scenario: never worse, precise, consistent -------------------------------

TEST(Cooperation, OfficeNeverWorse) {
  const auto run = shared_run("office.pbtxt", "office", domain(1));
  expect_never_worse(run, 1);
  expect_precision(run);
  expect_consistent(run);
}

// NOT met since the view blocks (docs/results.md, "The view's pose error as a state block"):
// robot-2 paired depth error 13.3 vs 12.4 mm (limit 13.0). The whole difference is one
// landmark without a cooperative update (id 17, at the image's edge, depth σ > 1 m all its
// life): 285 mm wrong solo, 321 mm with cooperation, moved through its correlation with the
// 13 features the frame-6 update fused; the 19 updated landmarks differ by +0.04 mm.
TEST(Cooperation, DISABLED_TwoRobotsNeverWorse) {
  expect_never_worse(shared_run("two_robots.pbtxt", "two_robots", domain(2)), 2);
}

TEST(Cooperation, TwoRobotsPrecise) {
  expect_precision(shared_run("two_robots.pbtxt", "two_robots", domain(2)));
}

TEST(Cooperation, TwoRobotsConsistent) {
  expect_consistent(shared_run("two_robots.pbtxt", "two_robots", domain(2)));
}

TEST(Cooperation, FourRobotsNeverWorse) {
  const auto run = shared_run("four_robots.pbtxt", "four_robots", domain(3));
  expect_never_worse(run, 4);
}

TEST(Cooperation, FourRobotsPrecise) {
  expect_precision(shared_run("four_robots.pbtxt", "four_robots", domain(3)));
}

TEST(Cooperation, FourRobotsConsistent) {
  expect_consistent(shared_run("four_robots.pbtxt", "four_robots", domain(3)));
}

TEST(Cooperation, MarkerWallNeverWorse) {
  const auto run = shared_run("marker_wall.pbtxt", "marker_wall", domain(4));
  expect_never_worse(run, 1);
  expect_precision(run);
  expect_consistent(run);
}

TEST(Cooperation, CorridorNeverWorse) {
  const auto run = shared_run("corridor.pbtxt", "corridor", domain(5));
  expect_never_worse(run, 1);
  expect_consistent(run);
}

TEST(Cooperation, CorridorPrecise) {
  expect_precision(shared_run("corridor.pbtxt", "corridor", domain(5)));
}

TEST(Cooperation, NoTargetNeverWorse) {
  const auto run = shared_run("no_target.pbtxt", "no_target", domain(6));
  expect_never_worse(run, 1);
  expect_precision(run);
  expect_consistent(run);
}

TEST(Cooperation, TurnInPlaceNeverWorse) {
  const auto run = shared_run("turn_in_place.pbtxt", "turn_in_place", domain(7));
  expect_never_worse(run, 1);
  expect_consistent(run);
}

// Met since the view blocks: 95.2 % (40 of 42); it was 94.6 % (35 of 37), two of the three
// wrong matches of features whose true point is outside the human's image.
TEST(Cooperation, TurnInPlacePrecise) {
  expect_precision(shared_run("turn_in_place.pbtxt", "turn_in_place", domain(7)));
}

// The EKF's own consistency, solo and cooperative: NOT met (docs/results.md, "EKF"): the
// office-room robots' mean position NEES is 16–45 in these runs (solo too), the filter is
// overconfident once its errors are a few millimetres.
TEST(Cooperation, DISABLED_FiltersInsideTheirNeesInterval) {
  expect_consistent(shared_run("two_robots.pbtxt", "two_robots", domain(2)), true);
  expect_consistent(shared_run("four_robots.pbtxt", "four_robots", domain(3)), true);
}

// --- where cooperation should pay ---------------------------------------------------------

// Scale: without a known target, the human's known pose is the robot's only metric
// information: trajectory error without alignment ≥ 5× lower than solo, scale error ≤ 2 %
// (the estimated path length over the true one).
TEST(Cooperation, NoTargetGainsMetricScale) {
  const auto cs = comparisons(shared_run("no_target.pbtxt", "no_target", domain(6)));
  ASSERT_EQ(cs.size(), 1u);
  const auto& c = cs[0];
  const double ac = num(c, "coop_ate_m"), as = num(c, "solo_ate_m"), ratio = num(c, "coop_length_ratio");
  std::cout << "trajectory error coop " << ac << " m, solo " << as << " m (" << as / ac << "x); path length ratio coop "
            << ratio << ", solo " << num(c, "solo_length_ratio") << "\n";
  EXPECT_LE(5.0 * ac, as);
  EXPECT_LE(std::abs(ratio - 1.0), 0.02);
}

// Parallax: the corridor robot's features ahead get their depth from the human at once:
// paired depth error at age 10 frames ≥ 3× lower than solo, ≥ 2× lower on the final map.
void expect_corridor_parallax(bool final_map) {
  const auto cs = comparisons(shared_run("corridor.pbtxt", "corridor", domain(5)));
  ASSERT_EQ(cs.size(), 1u);
  const auto& c = cs[0];
  double coop10 = std::nan(""), solo10 = std::nan("");
  for (const auto& e : c.value("paired_at_age", nlohmann::json::array())) {
    if (e.value("age", 0) == 10) coop10 = num(e, "coop_m"), solo10 = num(e, "solo_m");
  }
  const double fc = num(c, "coop_final_map_depth_error_m"), fs_ = num(c, "solo_final_map_depth_error_m");
  std::cout << "paired depth error at age 10: coop " << coop10 << " m, solo " << solo10 << " m (" << solo10 / coop10
            << "x); final map: coop " << fc << " m, solo " << fs_ << " m (" << fs_ / fc << "x, "
            << integer(c, "final_map_pairs") << " pairs)\n";
  if (final_map) {
    EXPECT_LE(2.0 * fc, fs_);
  } else {
    EXPECT_LE(3.0 * coop10, solo10);
  }
}

TEST(Cooperation, CorridorFinalMapTwiceBetter) {
  expect_corridor_parallax(true);
}

// A straight path: Sim(3) is degenerate there, and the evaluation says so instead of printing
// a zero (`parallax eval` here; `parallax run`'s table shows "-" from the same summary).
TEST(Cooperation, CorridorSummaryMarksTheDegenerateSim3) {
  const auto run = shared_run("corridor.pbtxt", "corridor", domain(5));
  const fs::path out = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "cooperation" / "corridor_eval";
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cmd = (kBin / "parallax").string() + " eval " + run.string() + " --out " + out.string() + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  ASSERT_EQ(::pclose(p), 0) << text;
  for (const char* robot : {"robot-1 (coop): ATE ", "robot-1-solo (solo): ATE "}) {
    const auto at = text.find(robot);
    ASSERT_NE(at, std::string::npos) << text;
    const std::string line = text.substr(at, text.find('\n', at) - at);
    EXPECT_NE(line.find("Sim(3) degenerate"), std::string::npos) << line;
  }
}

// NOT met yet (docs/results.md, "Cooperation"): at age 10 frames most of the corridor robot's
// features have not received their update yet (a keyframe every 10 frames, the update 5
// frames later, about a third of them matched), so the age-10 gain is 1.45× (0.180 vs 0.261 m).
TEST(Cooperation, DISABLED_CorridorTenFramesOldThreeTimesBetter) {
  expect_corridor_parallax(false);
}

// --- the human's pose from the marker it sees ------------------------------------------------

// The seed's set-up: the human camera's pose from the ArUco marker on the wall instead of its
// simulated tracker (human { pose_source: MARKERS }). Cooperation helps as much as with the
// reported pose, within 20 % (the gain: solo over coop paired depth error), and never hurts.
TEST(Cooperation, MarkerPoseHumanHelpsAsMuchAsTheReportedPose) {
  const auto reported = comparisons(shared_run("marker_wall.pbtxt", "marker_wall", domain(4)));
  const auto run =
      shared_run("marker_wall.pbtxt", "marker_wall_markers", domain(14), "human { pose_source: MARKERS }\n");
  expect_never_worse(run, 1);
  const auto markers = comparisons(run);
  ASSERT_EQ(reported.size(), 1u);
  ASSERT_EQ(markers.size(), 1u);
  const double g_rep = num(reported[0], "solo_paired_depth_error_m") / num(reported[0], "coop_paired_depth_error_m");
  const double g_mk = num(markers[0], "solo_paired_depth_error_m") / num(markers[0], "coop_paired_depth_error_m");
  const auto human = read_json(run / "human-101" / "metrics.json");
  std::cout << "gain with the reported pose " << g_rep << "x, with the marker pose " << g_mk << "x; "
            << integer(human, "keyframes_sent") << " keyframes, " << integer(human, "frames_without_pose")
            << " frames without a pose\n";
  ASSERT_TRUE(std::isfinite(g_rep) && std::isfinite(g_mk));
  EXPECT_LE(std::abs(g_mk - g_rep), 0.2 * g_rep);
  EXPECT_GT(integer(human, "keyframes_sent"), 0);
}

// --- robust: 20 % of the matches corrupted by the initializer's fault injection --------------

TEST(Cooperation, OfficeCorruptedNeverWorse) {
  expect_never_worse(shared_run("office.pbtxt", "office_corrupted", domain(11), kCorrupt), 1);
}

TEST(Cooperation, TwoRobotsCorruptedNeverWorse) {
  expect_never_worse(shared_run("two_robots.pbtxt", "two_robots_corrupted", domain(12), kCorrupt), 2);
}

TEST(Cooperation, CorridorCorruptedNeverWorse) {
  expect_never_worse(shared_run("corridor.pbtxt", "corridor_corrupted", domain(13), kCorrupt), 1);
}

// The fault injection itself: about a fifth of the initialized matches are marked corrupted,
// and the robots' probation takes some of them back.
TEST(Cooperation, FaultInjectionCorruptsAFifthAndIsCounted) {
  const auto run = shared_run("corridor.pbtxt", "corridor_corrupted", domain(13), kCorrupt);
  const auto m = read_json(run / "report.json")["matches"]["all"];
  const long long corrupted = integer(m, "corrupted"), accepted = integer(m, "accepted");
  std::cout << corrupted << " corrupted of " << corrupted + accepted << " initialized\n";
  ASSERT_GT(corrupted + accepted, 20);
  const double f = static_cast<double>(corrupted) / static_cast<double>(corrupted + accepted);
  EXPECT_GT(f, 0.10);
  EXPECT_LT(f, 0.30);
  const auto init = read_json(run / "initializer" / "metrics.json");
  EXPECT_EQ(integer(init, "matches_corrupted"), corrupted);
  const auto cs = comparisons(run);
  ASSERT_EQ(cs.size(), 1u);
  EXPECT_EQ(integer(cs[0], "corrupted_matches"), corrupted);
  EXPECT_GT(integer(cs[0], "coop_updates_reverted"), 0) << "the probation reverted none of the corrupted matches";
}

}  // namespace
}  // namespace parallax
