// parallax-view: the live viewer of a running team (thin main; see view_node.hpp).
#include <signal.h>

#include <iostream>

#include <CLI/CLI.hpp>

#include "view_node.hpp"

#include "parallax/agent/isa_check.hpp"
#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

int main(int argc, char** argv) {
  using namespace parallax;
  ::signal(SIGPIPE, SIG_IGN);  // a closed stdout or socket is an error code, not a reason to die
  CLI::App app{
      "parallax-view: a read-only DDS participant that serves a web page showing the team of a DDS domain "
      "live (paths, landmarks, cameras, status); docs/viewer.md"};
  viewer::NodeOptions o;
  int port = o.port;
  std::string log_level = "info";
  app.add_option("--domain", o.domain, "DDS domain id of the team")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--port", port, "TCP port of the web page")->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--address", o.address, "Address to listen on (another than 127.0.0.1 exposes the page)")
      ->capture_default_str();
  app.add_option("--rate", o.max_rate_hz, "State messages per second to each page, at most (0.1 to 10)")
      ->check(CLI::Range(0.1, 10.0))
      ->capture_default_str();
  std::string three_dir = viewer::kDefaultThreeDir;
  app.add_option(
      "--three-dir", three_dir,
      std::string("Folder of three.min.js (Debian's libjs-three; default ") + viewer::kDefaultThreeDir + ")");
  app.add_flag("--status-stdout", o.status_stdout,
               "Print a JSON line (url, run state) at start and on every change of the run's state (for the launcher)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    init_logging(log_level, "viewer");
    o.port = static_cast<std::uint16_t>(port);
    o.three_dir = three_dir;
    dds::ShutdownSignal shutdown;
    viewer::ViewNode node(o, shutdown);
    return node.run();
  } catch (const ConfigError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}
