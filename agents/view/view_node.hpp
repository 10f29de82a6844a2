#pragma once
/// parallax-view's node: a read-only DDS participant that follows the team's AgentStatus
/// topic and streams it to web pages (docs/viewer.md).
///
/// It never slows an agent: its only reader is of the status topic, whose samples are small
/// and arrive at most every kStatusPeriod per agent; the reader keeps the last sample per
/// agent (keep-last 1: a sample not taken yet is overwritten, the writer never waits on the
/// viewer), and it writes nothing. The page gets the team's state (view::TeamState) at most
/// `max_rate_hz` times a second, and once a second when nothing changed; a page that reads
/// slowly gets only the newest state (view::WebServer).
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "parallax/dds/entity.hpp"
#include "parallax/view/team_state.hpp"
#include "parallax/view/web_server.hpp"

namespace parallax::viewer {

/// Where Debian's libjs-three installs three.js (CMake cache PARALLAX_THREE_DIR).
extern const char* const kDefaultThreeDir;

struct NodeOptions {
  int domain = 0;
  std::string address = "127.0.0.1";
  std::uint16_t port = 8090;
  double max_rate_hz = 5.0;         ///< state messages per second to the page, at most (0.1 to 10)
  std::filesystem::path three_dir;  ///< where three.min.js is (default: kDefaultThreeDir)
  bool status_stdout = false;       ///< one JSON line per change of the run's state (for `parallax run`)
};

/// The files the page loads: /, /viewer.js, /three.min.js, /OrbitControls.js. Throws
/// ConfigError naming the file when three.js is not installed in `three_dir`.
std::map<std::string, view::StaticFile> page_files(const std::filesystem::path& three_dir);

class ViewNode {
 public:
  /// Binds the web server (ConfigError when the port is in use) and joins the DDS domain.
  ViewNode(NodeOptions options, dds::ShutdownSignal& shutdown);
  ~ViewNode();
  /// Follows the domain until shutdown is requested. Returns the exit code.
  int run();
  std::string url() const;

 private:
  struct Transport;
  void take_samples();
  void print_status(bool force);

  NodeOptions options_;
  dds::ShutdownSignal& shutdown_;
  view::WebServer server_;
  std::unique_ptr<Transport> transport_;
  view::TeamState team_;
  std::int64_t seq_ = 0;
  view::RunState printed_run_ = view::RunState::kWaiting;
  bool printed_ = false;
};

}  // namespace parallax::viewer
