// parallax-view as a process on loopback DDS (domains 220–229), and a real headless Chromium
// watching a real `parallax run deploy/scenarios/two_robots.pbtxt --view` through the
// DevTools protocol: the page connects, receives state messages, draws the team (the
// screenshot holds the landmarks' and paths' colours), lists every agent, logs no console
// error and says "ended" once the run is over. Bad input: a port in use is exit 2 naming it;
// a client that sends garbage is disconnected and the viewer goes on.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <utility>  // before Boost 1.74: asio/awaitable.hpp uses std::exchange without it (GCC 12, C++20)

#include <boost/asio.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "process_group.hpp"
#include "ws_client.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;
using nlohmann::json;
using namespace std::chrono_literals;

const fs::path kBin = PARALLAX_BIN_DIR;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "view" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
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

/// Reads state messages until `pred` holds for one (returned) or `timeout` passes.
template <class Pred>
std::optional<json> next_state(test::WsClient& c, Pred&& pred, std::chrono::seconds timeout = 20s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    const auto m = c.read(3s);
    if (!m) return std::nullopt;
    const auto j = json::parse(*m, nullptr, false);
    if (j.is_object() && j.value("type", "") == "state" && pred(j)) return j;
  }
  return std::nullopt;
}

const json* find_agent(const json& state, const std::string& name) {
  for (const auto& a : state["agents"])
    if (a["name"] == name) return &a;
  return nullptr;
}

/// parallax-view on `domain`, `port`: started, and its URL once it listens.
struct Viewer {
  ProcessGroup group;
  std::size_t index = 0;
  std::string url;
  int exit_code = -1;
  Viewer(int domain, std::uint16_t port, const fs::path& log) {
    index = group.spawn(ChildSpec{"viewer",
                                  {(kBin / "parallax-view").string(), "--domain", std::to_string(domain), "--port",
                                   std::to_string(port), "--status-stdout"},
                                  log.string()});
    const auto end = std::chrono::steady_clock::now() + 20s;
    while (url.empty() && exit_code < 0 && std::chrono::steady_clock::now() < end) {
      group.poll(
          100ms,
          [&](std::size_t, const std::string& line) {
            const auto j = json::parse(line, nullptr, false);
            if (j.is_object() && j.contains("url")) url = j["url"].get<std::string>();
          },
          [&](std::size_t, int c) { exit_code = c; });
    }
  }
  /// SIGTERM; the exit code.
  int stop() {
    group.terminate(index);
    const auto end = std::chrono::steady_clock::now() + 10s;
    while (exit_code < 0 && std::chrono::steady_clock::now() < end)
      group.poll(
          100ms, [](std::size_t, const std::string&) {}, [&](std::size_t, int c) { exit_code = c; });
    return exit_code;
  }
};

AgentStatus robot_status(std::int64_t seq) {
  AgentStatus s;
  s.agent_id = 7;
  s.role = AgentRole::kRobot;
  s.state = "running";
  s.seq = seq;
  s.frames = 10 * seq;
  s.features = 33;
  s.pose = PoseWithCovariance{geometry::SE3(Quat::Identity(), Vec3(0.5, 1.0, 0.3)), Mat6::Identity() * 1e-4};
  s.path = {Eigen::Vector3f(0, 0, 0.3f), Eigen::Vector3f(0.5f, 1.0f, 0.3f)};
  s.landmarks = {LandmarkSummary{1, Eigen::Vector3f(2, 1, 0.5f), true},
                 LandmarkSummary{2, Eigen::Vector3f(2, 0, 1), false}};
  return s;
}

TEST(ViewProcess, ARestartedViewerShowsTheTeamAgainAGarbageClientIsDroppedAVanishedAgentIsGone) {
  const fs::path dir = fresh_dir("restart");
  constexpr int kDomain = 223;
  // A real agent-side writer of the status topic (the agents' own QoS).
  auto participant = std::make_unique<dds::Participant>(kDomain);
  dds::Topic<parallax_AgentStatus> topic(*participant, dds::kAgentStatusTopic);
  auto writer = std::make_unique<dds::Writer<parallax_AgentStatus>>(*participant, topic, dds::agent_status_qos());
  writer->write(*dds::to_msg(robot_status(1)));

  const std::uint16_t port = test::free_port();
  {
    Viewer v(kDomain, port, dir / "viewer1.log");
    ASSERT_FALSE(v.url.empty()) << slurp(dir / "viewer1.log");
    EXPECT_EQ(v.url, "http://127.0.0.1:" + std::to_string(port) + "/");
    test::WsClient c(port, "/ws");
    const auto s = next_state(c, [](const json& j) { return find_agent(j, "robot-7") != nullptr; });
    ASSERT_TRUE(s) << slurp(dir / "viewer1.log");
    const json& a = *find_agent(*s, "robot-7");
    EXPECT_EQ(a["alive"], true);
    EXPECT_EQ(a["landmarks"].size(), 2u);
    EXPECT_EQ(a["landmarks_cooperative"], 1);
    EXPECT_EQ((*s)["run"], "live");

    // A client that sends garbage is dropped; the viewer goes on.
    {
      test::RawSocket raw(port);
      raw.send(
          "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
      // The upgrade answered first: the garbage goes into the WebSocket stream.
      EXPECT_NE(raw.receive_until("\r\n\r\n", 5s).find("101 Switching Protocols"), std::string::npos);
      raw.send(std::string("\x8f\x7f garbage garbage garbage", 25));
      bool closed = false;
      raw.receive_until_closed(5s, closed);
      EXPECT_TRUE(closed);
    }
    writer->write(*dds::to_msg(robot_status(2)));
    EXPECT_TRUE(next_state(c, [](const json& j) {
      const json* a = find_agent(j, "robot-7");
      return a && (*a)["frames"] == 20;
    })) << "the viewer stopped streaming after a garbage client";
    EXPECT_EQ(v.stop(), 0) << slurp(dir / "viewer1.log");
  }
  {  // Restarted: the agent's last status (transient-local) is there at once.
    Viewer v(kDomain, port, dir / "viewer2.log");
    ASSERT_FALSE(v.url.empty()) << slurp(dir / "viewer2.log");
    test::WsClient c(port, "/ws");
    EXPECT_TRUE(next_state(c, [](const json& j) {
      const json* a = find_agent(j, "robot-7");
      return a && (*a)["frames"] == 20 && (*a)["alive"] == true;
    })) << slurp(dir / "viewer2.log");
    // The agent vanishes (its participant is deleted): gone, and the run ended.
    writer.reset();
    participant.reset();
    const auto s = next_state(c, [](const json& j) {
      const json* a = find_agent(j, "robot-7");
      return a && (*a)["alive"] == false;
    });
    ASSERT_TRUE(s) << slurp(dir / "viewer2.log");
    EXPECT_EQ((*s)["run"], "ended");
    EXPECT_EQ(v.stop(), 0);
  }
}

TEST(ViewProcess, APortInUseIsExitTwoNamingThePort) {
  const fs::path dir = fresh_dir("port_in_use");
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::acceptor holder(
      ioc, boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), test::free_port()));
  const std::string port = std::to_string(holder.local_endpoint().port());
  EXPECT_EQ(run({(kBin / "parallax").string(), "view", "--domain", "224", "--port", port}, dir / "view.log", 60s), 2);
  EXPECT_EQ(slurp(dir / "view.log"),
            "error: port " + port + " on 127.0.0.1 is already in use; choose another one with --port\n");
  EXPECT_EQ(
      run({(kBin / "parallax").string(), "run", std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/two_robots.pbtxt",
           "--view", "--view-port", port, "--domain", "225", "--out", (dir / "run").string(), "--no-eval"},
          dir / "run.log", 60s),
      2)
      << slurp(dir / "run.log");
  EXPECT_NE(slurp(dir / "run.log")
                .find("error: --view: the viewer did not start: port " + port +
                      " on 127.0.0.1 is already in use; choose another one with --port"),
            std::string::npos)
      << slurp(dir / "run.log");
}

// ---- a real browser ----------------------------------------------------------------------

std::string base64_decode(const std::string& in) {
  static const std::string chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  int val = 0, bits = -8;
  for (const char c : in) {
    const auto pos = chars.find(c);
    if (pos == std::string::npos) continue;  // '=' and line breaks
    val = (val << 6) + static_cast<int>(pos);
    bits += 6;
    if (bits >= 0) {
      out.push_back(static_cast<char>((val >> bits) & 0xff));
      bits -= 8;
    }
  }
  return out;
}

/// A page of Chromium driven over the DevTools protocol; console errors collected on the way.
class DevTools {
 public:
  DevTools(std::uint16_t port, const std::string& page_path) : ws_(port, page_path) {}
  json call(const std::string& method, json params = json::object()) {
    const int id = next_id_++;
    ws_.write(json{{"id", id}, {"method", method}, {"params", std::move(params)}}.dump());
    const auto end = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < end) {
      const auto m = ws_.read(30s);
      if (!m) throw std::runtime_error("DevTools connection closed during " + method);
      const auto j = json::parse(*m);
      if (j.contains("id") && j["id"] == id) {
        if (j.contains("error")) throw std::runtime_error(method + ": " + j["error"].dump());
        return j["result"];
      }
      note_event(j);
    }
    throw std::runtime_error(method + ": no answer");
  }
  json evaluate(const std::string& expression) {
    const auto r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}});
    if (r.contains("exceptionDetails")) throw std::runtime_error(expression + ": " + r["exceptionDetails"].dump());
    return r["result"].value("value", json());
  }
  const std::vector<std::string>& console_errors() const { return errors_; }

 private:
  void note_event(const json& j) {
    const std::string method = j.value("method", "");
    if (method == "Runtime.exceptionThrown") errors_.push_back(j["params"].dump());
    if (method == "Runtime.consoleAPICalled" && (j["params"]["type"] == "error" || j["params"]["type"] == "assert"))
      errors_.push_back(j["params"].dump());
    if (method == "Log.entryAdded" && j["params"]["entry"]["level"] == "error") errors_.push_back(j["params"].dump());
  }
  test::WsClient ws_;
  int next_id_ = 1;
  std::vector<std::string> errors_;
};

TEST(LiveView, AHeadlessBrowserFollowsATwoRobotsRunToItsEnd) {
  if (!fs::exists(PARALLAX_CHROMIUM)) {
    GTEST_SKIP() << PARALLAX_CHROMIUM << " is not installed (deploy/setup.sh installs Debian's chromium)";
  }
  const fs::path dir = fresh_dir("browser");
  ProcessGroup g;
  // 1. The browser, on a blank page, with its DevTools port on 127.0.0.1.
  const fs::path profile = dir / "profile", chromium_log = dir / "chromium.log";
  const std::size_t browser =
      g.spawn(ChildSpec{"chromium",
                        {PARALLAX_CHROMIUM, "--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                         "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                         "--disable-sync", "--no-first-run", "--disable-default-apps", "--disable-extensions",
                         "--window-size=1400,900", "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
                         "--user-data-dir=" + profile.string(), "about:blank"},
                        chromium_log.string()});
  std::uint16_t devtools_port = 0;
  const std::regex listening(R"(DevTools listening on ws://127\.0\.0\.1:(\d+)/)");
  for (auto end = std::chrono::steady_clock::now() + 30s;
       devtools_port == 0 && std::chrono::steady_clock::now() < end;) {
    g.poll(
        200ms, [](std::size_t, const std::string&) {}, [](std::size_t, int) {});
    std::smatch m;
    const std::string log = slurp(chromium_log);
    if (std::regex_search(log, m, listening)) devtools_port = static_cast<std::uint16_t>(std::stoi(m[1].str()));
  }
  ASSERT_NE(devtools_port, 0) << slurp(chromium_log);

  // 2. The run, with its viewer.
  const std::uint16_t view_port = test::free_port();
  const fs::path launcher_log = dir / "launcher.log", run_dir = dir / "run";
  const std::size_t launcher = g.spawn(ChildSpec{
      "run",
      {(kBin / "parallax").string(), "run", std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/two_robots.pbtxt",
       "--view", "--view-port", std::to_string(view_port), "--domain", "221", "--frames", "240", "--out",
       run_dir.string(), "--no-eval"},
      launcher_log.string()});
  int launcher_code = -1;
  auto pump = [&](std::chrono::milliseconds t) {
    g.poll(
        t, [](std::size_t, const std::string&) {},
        [&](std::size_t i, int c) {
          if (i == launcher) launcher_code = c;
        });
  };
  const std::string url = "http://127.0.0.1:" + std::to_string(view_port) + "/";
  for (auto end = std::chrono::steady_clock::now() + 60s;
       slurp(launcher_log).find("live view at " + url) == std::string::npos && launcher_code < 0 &&
       std::chrono::steady_clock::now() < end;)
    pump(200ms);
  ASSERT_NE(slurp(launcher_log).find("live view at " + url), std::string::npos) << slurp(launcher_log);

  // 3. The page, opened over DevTools with console reporting on from the start.
  const auto targets = json::parse(test::http_get(devtools_port, "/json/list").body);
  std::string page_ws;
  for (const auto& t : targets)
    if (t.value("type", "") == "page") page_ws = t.value("webSocketDebuggerUrl", "");
  ASSERT_FALSE(page_ws.empty()) << targets.dump();
  const std::string prefix = "ws://127.0.0.1:" + std::to_string(devtools_port);
  ASSERT_EQ(page_ws.rfind(prefix, 0), 0u) << page_ws;
  DevTools page(devtools_port, page_ws.substr(prefix.size()));
  page.call("Runtime.enable");
  page.call("Log.enable");
  page.call("Page.enable");
  page.call("Page.navigate", {{"url", url}});

  // 4. Follow the page until it says the run ended (and the launcher is done).
  json stats, seen_live;
  int max_agents = 0;
  std::string run_text;
  for (auto end = std::chrono::steady_clock::now() + 600s; std::chrono::steady_clock::now() < end;) {
    pump(500ms);
    stats = page.evaluate("window.parallaxViewer ? JSON.parse(JSON.stringify(window.parallaxViewer)) : null");
    run_text =
        page.evaluate("document.getElementById('run-state') ? document.getElementById('run-state').textContent : ''")
            .get<std::string>();
    if (stats.is_object() && stats["run"] == "live") seen_live = stats;
    if (stats.is_object()) max_agents = std::max<int>(max_agents, static_cast<int>(stats["agents"].size()));
    if (run_text == "ended" && launcher_code >= 0) break;
  }
  ASSERT_EQ(launcher_code, 0) << slurp(launcher_log);
  ASSERT_TRUE(stats.is_object()) << "the page script did not run";
  EXPECT_EQ(run_text, "ended") << stats.dump();
  EXPECT_FALSE(seen_live.is_null()) << "the page never showed the run live";
  EXPECT_GE(stats["messages"].get<int>(), 10) << stats.dump();
  EXPECT_GT(stats["renders"].get<int>(), 0);
  EXPECT_GT(stats["landmarks"].get<int>(), 20) << stats.dump();
  // Every agent of the run in the status table.
  const auto rows = page.evaluate(
      "Array.from(document.querySelectorAll('#agents tbody tr')).map(function (r) { return r.dataset.agent; })");
  const auto manifest = json::parse(slurp(run_dir / "run.json"));
  ASSERT_EQ(manifest["agents"].size(), 4u) << manifest.dump();  // robot-1, robot-2, human-101, initializer
  for (const auto& a : manifest["agents"]) {
    const std::string name = a["role"].get<std::string>() + "-" + std::to_string(a["id"].get<int>());
    EXPECT_NE(std::find(rows.begin(), rows.end(), name), rows.end()) << name << " not in " << rows.dump();
  }
  EXPECT_EQ(rows.size(), 4u) << rows.dump();

  // 5. The scene is drawn: the canvas holds the landmarks' and the paths' colours.
  const json canvas = page.evaluate(
      "(function () { const r = document.querySelector('#scene canvas').getBoundingClientRect();"
      " return {x: r.left, y: r.top, width: r.width, height: r.height}; })()");
  ASSERT_GT(canvas["width"].get<double>(), 100) << canvas.dump();
  ASSERT_GT(canvas["height"].get<double>(), 100) << canvas.dump();
  const auto shot = page.call("Page.captureScreenshot", {{"format", "png"}});  // the whole page, for a person
  const cv::Rect scene_px(static_cast<int>(canvas["x"].get<double>()), static_cast<int>(canvas["y"].get<double>()),
                          static_cast<int>(canvas["width"].get<double>()),
                          static_cast<int>(canvas["height"].get<double>()));
  const std::string png = base64_decode(shot["data"].get<std::string>());
  {
    std::ofstream f(dir / "live_view.png", std::ios::binary);
    f << png;
  }
  const cv::Mat page_img = cv::imdecode(std::vector<uchar>(png.begin(), png.end()), cv::IMREAD_COLOR);
  ASSERT_FALSE(page_img.empty());
  ASSERT_TRUE((scene_px & cv::Rect(0, 0, page_img.cols, page_img.rows)) == scene_px) << canvas.dump();
  const cv::Mat img = page_img(scene_px);  // the 3-D view only (the table's colour swatches left out)
  auto count_near = [&](int r, int gr, int b) {
    int n = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
        if (std::abs(p[2] - r) < 40 && std::abs(p[1] - gr) < 40 && std::abs(p[0] - b) < 40) ++n;
      }
    return n;
  };
  const int own = count_near(0xe0, 0x7b, 0x00), coop = count_near(0x12, 0xa1, 0x50);
  const int robot1 = count_near(0x2b, 0x7b, 0xd8), robot2 = count_near(0xd8, 0x3b, 0x2b);
  EXPECT_GT(own + coop, 100) << "landmark pixels: own " << own << ", cooperative " << coop;
  EXPECT_GT(robot1, 20) << "robot-1's path";
  EXPECT_GT(robot2, 20) << "robot-2's path";
  EXPECT_TRUE(page.console_errors().empty()) << [&] {
    std::string all;
    for (const auto& e : page.console_errors()) all += e + "\n";
    return all;
  }();

  // The viewer's own account of its cost.
  std::smatch m;
  const std::string vlog = slurp(run_dir / "viewer.log");
  EXPECT_TRUE(
      std::regex_search(vlog, m, std::regex(R"(viewer: ([0-9.]+) s CPU in ([0-9.]+) s \(([0-9.]+) % of one core\))")))
      << vlog;
  if (!m.empty()) {
    RecordProperty("viewer_cpu_percent", m[3].str());
    std::cout << "viewer CPU: " << m[1] << " s in " << m[2] << " s (" << m[3]
              << " % of one core); page: " << stats["messages"] << " messages, " << stats["landmarks"]
              << " landmarks\n";
  }
  g.terminate(browser);
  g.terminate_all();
}

}  // namespace
}  // namespace parallax
