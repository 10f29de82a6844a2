// Opens report.html in a real headless browser (Debian's chromium): no console errors, the
// page script ran and counted the expected series in every plot, and a screenshot is
// written to PARALLAX_TEST_OUTPUT_DIR/report.png.
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_fixture.hpp"

#include "parallax/report/report.hpp"

namespace parallax::report {
namespace {
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs chromium headless on `url` with extra flags; stdout → out, stderr → err. Returns the exit status.
int run_chromium(const std::string& flags, const std::string& url, const fs::path& work, const fs::path& out,
                 const fs::path& err) {
  const fs::path profile = work / "profile";
  fs::remove_all(profile);
  fs::create_directories(profile);
  const std::string cmd = std::string("timeout 90 ") + PARALLAX_CHROMIUM +
                          " --headless --no-sandbox --disable-gpu --disable-background-networking"
                          " --disable-component-update --disable-sync --no-first-run --disable-default-apps"
                          " --disable-extensions --user-data-dir=" +
                          profile.string() + " " + flags + " '" + url + "' > " + out.string() + " 2> " + err.string();
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(Browser, ReportRendersWithoutConsoleErrors) {
  if (!fs::exists(PARALLAX_CHROMIUM)) {
    GTEST_SKIP() << PARALLAX_CHROMIUM << " is not installed (deploy/setup.sh installs Debian's chromium)";
  }
  const fs::path work = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "report" / "browser";
  test::RunFixture f;
  f.dir = work / "run";
  test::write_run_folder(f);
  const RunSummary s = evaluate_run(f.dir);
  const std::string url = "file://" + s.report_html.string();

  // 1. DOM after the page script ran, with console output on stderr.
  const fs::path dom = work / "dom.html", log = work / "chromium.log";
  ASSERT_EQ(run_chromium("--enable-logging=stderr --v=0 --virtual-time-budget=3000 --dump-dom", url, work, dom, log), 0)
      << slurp(log);
  const std::string d = slurp(dom), l = slurp(log);
  // Console messages are logged as "…:INFO:CONSOLE:330] "message", source: …" (older
  // versions: "CONSOLE(330)]"); any of them — log, warning, error — fails the test.
  const std::regex console_re(R"(CONSOLE[:(]\d+\)?\][^\n]*)");
  std::string console;
  for (auto it = std::sregex_iterator(l.begin(), l.end(), console_re); it != std::sregex_iterator(); ++it)
    console += it->str() + "\n";
  EXPECT_TRUE(console.empty()) << "console output:\n" << console;
  EXPECT_EQ(l.find("Uncaught"), std::string::npos) << l;

  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(d, m, std::regex(R"re(<div id="report-status" data-ready="1"[^>]*data-series="([^"]*)")re")) ||
      std::regex_search(d, m,
                        std::regex(R"re(<div id="report-status"[^>]*data-series="([^"]*)"[^>]*data-ready="1")re")))
      << "the page script did not mark the report ready:\n"
      << d.substr(d.find("report-status") == std::string::npos ? 0 : d.find("report-status"), 300);
  const std::string counts_json = std::regex_replace(m[1].str(), std::regex("&quot;"), "\"");
  const auto counts = nlohmann::json::parse(counts_json);
  const int robot_agents = 2 * f.robots;
  EXPECT_EQ(counts.at("plot-map").get<int>(), f.robots + 2 * robot_agents + 1) << counts_json;
  EXPECT_EQ(counts.at("plot-error").get<int>(), robot_agents) << counts_json;
  EXPECT_EQ(counts.at("plot-sigma").get<int>(), robot_agents) << counts_json;
  EXPECT_EQ(counts.at("plot-depth").get<int>(), robot_agents) << counts_json;

  // 2. Screenshot for a person to look at.
  const fs::path png = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "report.png";
  fs::remove(png);
  ASSERT_EQ(run_chromium("--hide-scrollbars --window-size=1400,2000 --screenshot=" + png.string(), url, work,
                         work / "shot.out", work / "shot.log"),
            0)
      << slurp(work / "shot.log");
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 20'000u);  // a blank page compresses to a few kB
}

}  // namespace
}  // namespace parallax::report
