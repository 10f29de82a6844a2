// The run report on generated run folders: numbers in report.json against the known truth,
// the HTML page's series, bad input (missing/truncated files, non-run folders).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "run_fixture.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/proto/report.pb.h"
#include "parallax/report/report.hpp"

namespace parallax::report {
namespace {
namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  return fs::path(PARALLAX_TEST_OUTPUT_DIR) / "report" / name;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

proto::Report read_report(const fs::path& p) {
  proto::Report r;
  const auto st = google::protobuf::util::JsonStringToMessage(slurp(p), &r);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return r;
}

const proto::Agent& agent(const proto::Report& r, const std::string& name) {
  for (const auto& a : r.agents()) {
    if (a.name() == name) return a;
  }
  ADD_FAILURE() << "no agent " << name;
  static proto::Agent none;
  return none;
}

const proto::TrajectoryError& ate(const proto::Agent& a, const std::string& al) {
  for (const auto& t : a.ate()) {
    if (t.alignment() == al) return t;
  }
  ADD_FAILURE() << a.name() << ": no ATE " << al;
  static proto::TrajectoryError none;
  return none;
}

/// plot id → number of <g class="series"> inside its <svg>.
std::map<std::string, int> series_in_html(const std::string& html) {
  std::map<std::string, int> out;
  const std::regex svg_re(R"re(<svg class="plot" id="([^"]+)")re");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), svg_re); it != std::sregex_iterator(); ++it) {
    const std::size_t start = static_cast<std::size_t>(it->position());
    const std::size_t end = html.find("</svg>", start);
    const std::string body = html.substr(start, end - start);
    int n = 0;
    for (std::size_t p = body.find("<g class=\"series\""); p != std::string::npos;
         p = body.find("<g class=\"series\"", p + 1))
      ++n;
    out[(*it)[1]] = n;
  }
  return out;
}

bool has_problem(const proto::Report& r, const std::string& file, const std::string& reason_part) {
  for (const auto& p : r.problems()) {
    if (p.file() == file && p.reason().find(reason_part) != std::string::npos) return true;
  }
  return false;
}

std::string problems_text(const proto::Report& r) {
  std::string s;
  for (const auto& p : r.problems()) s += p.file() + ":" + std::to_string(p.line()) + ": " + p.reason() + "\n";
  return s;
}

TEST(Report, CompleteGeneratedRun) {
  test::RunFixture f;
  f.dir = out_dir("complete");
  test::write_run_folder(f);
  const RunSummary s = evaluate_run(f.dir);
  EXPECT_EQ(s.report_json, fs::weakly_canonical(f.dir) / "report.json");
  ASSERT_TRUE(fs::exists(s.report_html));
  const proto::Report r = read_report(s.report_json);
  EXPECT_EQ(r.problems_size(), 0) << problems_text(r);
  EXPECT_EQ(r.scenario(), "scenarios/two_robots.pbtxt");
  EXPECT_EQ(r.ground_plane(), "x-y");  // z-up world
  ASSERT_EQ(r.agents_size(), 6);

  // Cooperative robot: estimate = truth + N(0, σ²I) → ATE RMSE ≈ √3 σ; Sim(3) scale ≈ 1.
  const proto::Agent& c1 = agent(r, "robot-1");
  EXPECT_EQ(ate(c1, "none").pairs(), static_cast<unsigned>(f.frames));
  EXPECT_NEAR(ate(c1, "none").translation_m().rmse(), std::sqrt(3.0) * f.coop_noise_m,
              0.15 * std::sqrt(3.0) * f.coop_noise_m);
  EXPECT_LT(ate(c1, "sim3").scale_error(), 0.01);
  // Solo robot: in a frame scaled by 0.7 → Sim(3) finds s = 1/0.7, and the aligned error is the noise.
  const proto::Agent& s1 = agent(r, "robot-1-solo");
  EXPECT_NEAR(ate(s1, "sim3").scale(), 1.0 / f.solo_scale, 0.01);
  EXPECT_NEAR(ate(s1, "sim3").scale_error(), 1.0 / f.solo_scale - 1.0, 0.01);
  EXPECT_NEAR(ate(s1, "sim3").translation_m().rmse(), std::sqrt(3.0) * f.solo_noise_m,
              0.15 * std::sqrt(3.0) * f.solo_noise_m);
  EXPECT_GT(ate(s1, "none").translation_m().rmse(), 0.5);
  EXPECT_TRUE(s1.rpe().valid());
  // Coop landmarks: depth = gt·(1 ± 4 %), so the mean relative depth error is exactly 0.04.
  EXPECT_EQ(c1.landmarks().landmarks_in_map(), static_cast<unsigned>(f.landmarks_per_robot));
  EXPECT_NEAR(c1.landmarks().relative_depth_error().mean(), f.coop_depth_rel_error, 1e-6);
  EXPECT_NEAR(c1.landmarks().position_error_m().rmse(), std::sqrt(3.0) * f.coop_landmark_noise_m,
              0.25 * std::sqrt(3.0) * f.coop_landmark_noise_m);
  // Solo depths are 0.7× the truth: the Sim(3)-scaled error is much smaller than the raw one.
  EXPECT_LT(s1.landmarks().depth_error_scaled_m().mean(), 0.5 * s1.landmarks().depth_error_m().mean());
  EXPECT_EQ(c1.landmarks().converged(), static_cast<unsigned>(f.landmarks_per_robot));
  EXPECT_EQ(s1.landmarks().converged(), static_cast<unsigned>(f.landmarks_per_robot - f.landmarks_per_robot / 4));
  // Counters, bandwidth, latency.
  EXPECT_EQ(c1.updates_applied(), static_cast<unsigned>(f.frames / 10 - 2));
  EXPECT_EQ(c1.frames_with_coop_update(), static_cast<unsigned>(f.frames / 10));
  EXPECT_NEAR(c1.bytes_per_s_sent(), (3'000'000 + 6'000) / 30.0, 1e-6);
  EXPECT_NEAR(c1.latency_ms().median(), 19.5, 1e-9);  // 10 … 29
  const proto::Agent& init = agent(r, "initializer");
  EXPECT_NEAR(init.latency_ms().max(), 40.0, 1e-12);
  EXPECT_NEAR(init.bytes_per_s_received(), 15'000'000 / 30.0, 1e-6);
  EXPECT_NEAR(ate(agent(r, "human-1"), "none").translation_m().rmse(), std::sqrt(3.0) * 0.01, 0.003);

  // Matches: pixel criterion through the human's camera.pbtxt and true pose.
  ASSERT_TRUE(r.has_matches());
  const auto& m = r.matches().all();
  EXPECT_EQ(m.criterion(), "pixel");
  const unsigned accepted = static_cast<unsigned>(f.robots * (f.matches_correct + f.matches_wrong));
  const unsigned correct = static_cast<unsigned>(f.robots * f.matches_correct);
  const unsigned possible = static_cast<unsigned>(f.robots * (f.matches_correct + f.matches_wrong + f.matches_missed));
  EXPECT_EQ(m.accepted(), accepted);
  EXPECT_EQ(m.correct(), correct);
  EXPECT_EQ(m.possible(), possible);
  EXPECT_DOUBLE_EQ(m.precision(), static_cast<double>(correct) / accepted);
  EXPECT_DOUBLE_EQ(m.recall(), static_cast<double>(correct) / possible);
  EXPECT_EQ(m.by_status().at("outside_common_region"), static_cast<unsigned>(f.robots * f.matches_outside));
  EXPECT_EQ(r.matches().per_robot_size(), f.robots);

  // Cooperative vs solo.
  ASSERT_EQ(r.comparisons_size(), f.robots);
  EXPECT_LT(r.comparisons(0).coop_ate_m(), r.comparisons(0).solo_ate_m());
  EXPECT_LT(r.comparisons(0).coop_scale_error(), r.comparisons(0).solo_scale_error());
  // The fixture's twins create the same landmarks (same birth frame and pixel), so every one
  // pairs and the paired means are the all-landmark means.
  for (const auto& c : r.comparisons()) {
    EXPECT_EQ(c.paired_landmarks(), f.landmarks_per_robot);
    EXPECT_NEAR(c.coop_paired_depth_error_m(), c.coop_depth_error_m(), 1e-9);
    EXPECT_NEAR(c.solo_paired_depth_error_m(), c.solo_depth_error_m(), 1e-9);
  }
  ASSERT_EQ(s.comparisons.size(), static_cast<std::size_t>(f.robots));
  EXPECT_EQ(s.comparisons[0].paired_landmarks, static_cast<std::size_t>(f.landmarks_per_robot));

  // The page: one series per truth (per robot id), per estimate, per landmark set, per human.
  const std::string html = slurp(s.report_html);
  const auto series = series_in_html(html);
  const int robot_agents = 2 * f.robots;
  EXPECT_EQ(series.at("plot-map"), f.robots + robot_agents + robot_agents + 1);
  EXPECT_EQ(series.at("plot-error"), robot_agents);
  EXPECT_EQ(series.at("plot-sigma"), robot_agents);
  EXPECT_EQ(series.at("plot-depth"), robot_agents);
  EXPECT_TRUE(r.match_image());
  EXPECT_NE(html.find("data:image/png;base64,iVBORw0KGgo"), std::string::npos);  // PNG signature in base64
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));      // no external resources
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_NE(html.find("Every expected file was present"), std::string::npos);
}

TEST(Report, MissingAndTruncatedFilesAreListedAndTheRestRenders) {
  test::RunFixture f;
  f.dir = out_dir("damaged");
  f.with_match_png = false;
  test::write_run_folder(f);
  // Damage: a missing map, a trajectory cut mid-line, a truncated metrics.json, a missing
  // camera file (→ 3-D match criterion), a missing agent folder, a failed process.
  fs::remove(f.dir / "robot-2-solo" / "map.csv");
  {
    const std::string t = slurp(f.dir / "robot-1" / "trajectory.txt");
    // Cut 30 characters into the line after the middle: "<stamp> <tx> <ty…" has 3 fields.
    std::ofstream(f.dir / "robot-1" / "trajectory.txt", std::ios::binary)
        << t.substr(0, t.find('\n', t.size() / 2) + 31);
  }
  {
    const std::string j = slurp(f.dir / "initializer" / "metrics.json");
    std::ofstream(f.dir / "initializer" / "metrics.json", std::ios::binary) << j.substr(0, j.size() / 2);
  }
  fs::remove(f.dir / "human-1" / "camera.pbtxt");
  fs::remove_all(f.dir / "robot-2");
  {
    const std::string run = slurp(f.dir / "run.json");
    std::ofstream(f.dir / "run.json") << std::regex_replace(
        run, std::regex(R"re("exit_code": 0,\s*"id": 1,\s*"mode": "solo")re"),
        "\"exit_code\": 3, \"id\": 1, \"mode\": \"solo\"");
  }
  const fs::path out = out_dir("damaged_out");
  fs::remove_all(out);
  const RunSummary s = evaluate_run(f.dir, out);
  ASSERT_TRUE(fs::exists(out / "report.html"));
  const proto::Report r = read_report(out / "report.json");
  const std::string all = problems_text(r);
  EXPECT_TRUE(has_problem(r, "robot-2-solo/map.csv", "missing")) << all;
  EXPECT_TRUE(has_problem(r, "robot-1/trajectory.txt", "truncated")) << all;
  EXPECT_TRUE(has_problem(r, "initializer/metrics.json", "not valid JSON")) << all;
  EXPECT_TRUE(has_problem(r, "human-1/camera.pbtxt", "missing")) << all;
  EXPECT_TRUE(has_problem(r, "robot-2", "agent folder missing")) << all;
  EXPECT_TRUE(has_problem(r, "robot-1-solo", "exited with code 3")) << all;
  EXPECT_TRUE(has_problem(r, "initializer/matches.csv", "3-D criterion")) << all;
  EXPECT_EQ(s.problems.size(), static_cast<std::size_t>(r.problems_size()));

  // What remains is evaluated: robot-1 on the first half of its trajectory.
  const proto::Agent& c1 = agent(r, "robot-1");
  EXPECT_TRUE(ate(c1, "none").valid());
  EXPECT_NEAR(static_cast<double>(ate(c1, "none").pairs()), f.frames / 2.0, f.frames * 0.05);
  EXPECT_EQ(r.matches().all().criterion(), "3d");
  EXPECT_FALSE(agent(r, "robot-2-solo").landmarks().has_landmarks_in_map());
  EXPECT_TRUE(agent(r, "robot-2-solo").landmarks().has_landmarks_created());

  const std::string html = slurp(out / "report.html");
  EXPECT_NE(html.find("robot-2-solo/map.csv"), std::string::npos);
  const auto series = series_in_html(html);
  // robot-2 (coop) is gone: truths 2 (robot-2's from the solo agent), estimates 3, landmark sets 2, human 1.
  EXPECT_EQ(series.at("plot-map"), 2 + 3 + 2 + 1);
  EXPECT_EQ(series.at("plot-error"), 3);
  EXPECT_FALSE(r.match_image());
}

TEST(Report, MatchPictureNotAPngIsReportedAndTheInitializersIsEmbedded) {
  test::RunFixture f;
  f.dir = out_dir("bad_match_png");
  f.robots = 1;
  test::write_run_folder(f);
  std::ofstream(f.dir / "match.png") << "GIF89a not a png";
  const RunSummary s = evaluate_run(f.dir);
  const proto::Report r = read_report(s.report_json);
  EXPECT_TRUE(has_problem(r, "match.png", "not a PNG")) << problems_text(r);
  EXPECT_TRUE(r.match_image());  // initializer/match.png
  fs::remove(f.dir / "initializer" / "match.png");
  const proto::Report r2 = read_report(evaluate_run(f.dir).report_json);
  EXPECT_FALSE(r2.match_image());
}

TEST(Report, UnparsableRunJsonFallsBackToFolderNames) {
  test::RunFixture f;
  f.dir = out_dir("bad_run_json");
  f.robots = 1;
  test::write_run_folder(f);
  std::ofstream(f.dir / "run.json") << "{\"scenario\": \"x\", \"agents\": [";
  const RunSummary s = evaluate_run(f.dir);
  const proto::Report r = read_report(s.report_json);
  EXPECT_TRUE(has_problem(r, "run.json", "not valid JSON")) << problems_text(r);
  EXPECT_EQ(r.agents_size(), 4);  // robot-1, robot-1-solo, human-1, initializer
  EXPECT_EQ(agent(r, "robot-1-solo").mode(), "solo");
}

TEST(Report, NotARunFolderIsAConfigError) {
  const fs::path d = out_dir("not_a_run");
  fs::remove_all(d);
  fs::create_directories(d / "robot-1");
  try {
    evaluate_run(d);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no run.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(evaluate_run(d / "does-not-exist"), ConfigError);
  EXPECT_FALSE(fs::exists(d / "report.html"));
}

TEST(Report, CliExitCodes) {
  const fs::path exe = fs::path(PARALLAX_BIN_DIR) / "parallax";
  if (!fs::exists(exe)) GTEST_SKIP() << exe << " not built (build the `parallax` target to run this test)";
  const fs::path d = out_dir("cli_not_a_run");
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string log = (out_dir("cli.log")).string();
  int rc = std::system((exe.string() + " eval " + d.string() + " > " + log + " 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_NE(slurp(log).find("no run.json"), std::string::npos) << slurp(log);

  test::RunFixture f;
  f.dir = out_dir("cli_run");
  f.robots = 1;
  test::write_run_folder(f);
  const fs::path out = out_dir("cli_run_out");
  fs::remove_all(out);
  rc = std::system(
      (exe.string() + " eval " + f.dir.string() + " --out " + out.string() + " > " + log + " 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 0) << slurp(log);
  EXPECT_TRUE(fs::exists(out / "report.html"));
  EXPECT_NE(slurp(log).find("robot-1 (coop): ATE"), std::string::npos) << slurp(log);

  // A result file cut mid-row, or a required file gone: the report is still written, the error
  // named, and the exit code says results are lost (it used to be 0).
  for (const char* damage : {"cut", "gone"}) {
    test::RunFixture g;
    g.dir = out_dir(std::string("cli_run_") + damage);
    g.robots = 1;
    test::write_run_folder(g);
    const fs::path map = g.dir / "robot-1" / "map.csv";
    ASSERT_TRUE(fs::exists(map));
    if (std::string(damage) == "cut") {
      const std::string text = slurp(map);
      std::ofstream(map, std::ios::trunc) << text.substr(0, text.size() - 7);
    } else {
      fs::remove(map);
    }
    rc = std::system((exe.string() + " eval " + g.dir.string() + " > " + log + " 2>&1").c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 1) << damage << ": " << slurp(log);
    EXPECT_NE(slurp(log).find("robot-1/map.csv"), std::string::npos) << slurp(log);
    EXPECT_NE(slurp(log).find("error(s): results of this run are lost"), std::string::npos) << slurp(log);
    EXPECT_TRUE(fs::exists(g.dir / "report.html"));
  }
}

}  // namespace
}  // namespace parallax::report
