// `parallax view --domain D [--port P] [--address A] [--rate R]`: the live viewer of a running
// team. The viewer is its own program (parallax-view, agents/view: a read-only DDS
// participant and the web server); this subcommand replaces itself with it (execv), so that
// signals and the exit code are the viewer's own.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "command.hpp"
#include "launch.hpp"

namespace parallax::cli {
namespace {

struct ViewArgs {
  int domain = 0;
  int port = 8090;
  std::string address = "127.0.0.1";
  double rate = 5.0;
  std::string log_level = "info";
};

int exec_viewer(const ViewArgs& a) {
  const std::filesystem::path exe = agent_bin_dir() / "parallax-view";
  std::vector<std::string> args = {exe.string(),
                                   "--domain",
                                   std::to_string(a.domain),
                                   "--port",
                                   std::to_string(a.port),
                                   "--address",
                                   a.address,
                                   "--rate",
                                   std::to_string(a.rate),
                                   "--log-level",
                                   a.log_level};
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  ::execv(exe.c_str(), argv.data());
  throw std::runtime_error(exe.string() + ": cannot be started: " + std::strerror(errno));
}

const CommandRegistrar kView{Command{
    "view", "Serve a web page showing a running team live: paths, landmarks, cameras, status (docs/viewer.md)",
    [](CLI::App& sub) -> std::function<int()> {
      auto a = std::make_shared<ViewArgs>();
      sub.add_option("--domain", a->domain, "DDS domain id of the run (parallax run prints it)")
          ->required()
          ->check(CLI::Range(0, 232));
      sub.add_option("--port", a->port, "TCP port of the page")->check(CLI::Range(1, 65535))->capture_default_str();
      sub.add_option("--address", a->address, "Address to listen on (another than 127.0.0.1 exposes the page)")
          ->capture_default_str();
      sub.add_option("--rate", a->rate, "State messages per second to each page, at most (0.1 to 10)")
          ->check(CLI::Range(0.1, 10.0))
          ->capture_default_str();
      sub.add_option("--viewer-log-level", a->log_level, "Log level of the viewer")->capture_default_str();
      return [a] { return exec_viewer(*a); };
    }}};

}  // namespace
}  // namespace parallax::cli
