#include "view_node.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <sys/resource.h>

#include "web_assets.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::viewer {

const char* const kDefaultThreeDir = PARALLAX_THREE_DIR;

namespace {

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw ConfigError(p.string(), "cannot be read; install Debian's libjs-three (deploy/setup.sh)");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TimestampNs wall_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

}  // namespace

std::map<std::string, view::StaticFile> page_files(const std::filesystem::path& three_dir) {
  const std::string js = "text/javascript; charset=utf-8";
  std::map<std::string, view::StaticFile> files;
  files["/"] = {"text/html; charset=utf-8", kIndexHtml};
  files["/index.html"] = files["/"];
  files["/viewer.js"] = {js, kViewerJs};
  files["/three.min.js"] = {js, read_file(three_dir / "three.min.js")};
  files["/OrbitControls.js"] = {js, read_file(three_dir / "examples" / "js" / "controls" / "OrbitControls.js")};
  return files;
}

struct ViewNode::Transport {
  dds::Participant participant;
  dds::Topic<parallax_AgentStatus> topic;
  dds::Reader<parallax_AgentStatus> reader;
  explicit Transport(int domain)
      : participant(domain),
        topic(participant, dds::kAgentStatusTopic),
        // The agents' own status QoS (transient-local: a restarted viewer gets every agent's
        // last status at once), keep-last 1 per agent: the writers never wait for the viewer.
        reader(participant, topic, dds::agent_status_qos().history_keep_last(1)) {}
};

ViewNode::ViewNode(NodeOptions options, dds::ShutdownSignal& shutdown)
    : options_(std::move(options)),
      shutdown_(shutdown),
      server_(view::ServerOptions{options_.address, options_.port},
              page_files(options_.three_dir.empty() ? std::filesystem::path(kDefaultThreeDir) : options_.three_dir)) {
  if (!(options_.max_rate_hz >= 0.1 && options_.max_rate_hz <= 10.0))
    throw ConfigError("--rate", "must be 0.1 to 10 messages per second, got " + std::to_string(options_.max_rate_hz));
  transport_ = std::make_unique<Transport>(options_.domain);
}

ViewNode::~ViewNode() = default;

std::string ViewNode::url() const {
  return "http://" + server_.address() + ":" + std::to_string(server_.port()) + "/";
}

void ViewNode::take_samples() {
  for (;;) {
    auto samples = transport_->reader.take(64);
    if (samples.empty()) return;
    for (auto& s : samples) {
      if (!s.rejected.empty()) {
        team_.on_rejected(s.rejected);
        log().warn("rejected a status sample: {}", s.rejected);
        continue;
      }
      if (!s.info.valid_data) {  // the writer unregistered (it exited) or its lease expired
        if (s.info.instance_state != dds::InstanceState::kAlive) team_.on_gone(s.data->agent_id);
        continue;
      }
      auto decoded = dds::from_msg(*s.data);
      if (!decoded.ok()) {
        team_.on_rejected(decoded.reason());
        log().warn("rejected a status sample: {}", decoded.reason());
        continue;
      }
      team_.on_status(std::move(decoded.value()));
      if (s.info.instance_state != dds::InstanceState::kAlive) team_.on_gone(s.data->agent_id);
    }
  }
}

void ViewNode::print_status(bool force) {
  const view::RunState run = team_.run_state();
  if (!force && printed_ && run == printed_run_) return;
  printed_ = true;
  printed_run_ = run;
  log().info("team: {} agents, run {}", team_.agent_count(), view::to_string(run));
  if (!options_.status_stdout) return;
  const auto st = server_.stats();
  nlohmann::json j;
  j["agent"] = "viewer";
  j["state"] = shutdown_.requested() ? "finished" : "running";
  j["url"] = url();
  j["run"] = view::to_string(run);
  j["agents"] = team_.agent_count();
  j["clients"] = st.clients_open;
  j["messages_sent"] = st.messages_sent;
  std::fprintf(stdout, "%s\n", j.dump().c_str());
  std::fflush(stdout);
}

int ViewNode::run() {
  server_.start();
  log().info("viewer on DDS domain {}: {}", options_.domain, url());
  print_status(true);
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = cpu_seconds();
  const auto min_period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / options_.max_rate_hz));
  auto last_sent = std::chrono::steady_clock::now() - std::chrono::hours(1);
  std::uint64_t sent_version = 0;
  auto send = [&] {
    server_.publish(team_.snapshot(++seq_, wall_now_ns(), options_.domain).dump());
    last_sent = std::chrono::steady_clock::now();
    sent_version = team_.version();
  };
  while (!shutdown_.requested()) {
    take_samples();
    const auto now = std::chrono::steady_clock::now();
    if ((team_.version() != sent_version && now - last_sent >= min_period) ||
        now - last_sent >= std::chrono::seconds(1))
      send();
    print_status(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  take_samples();
  send();
  print_status(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last state reaches the pages
  server_.stop();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double cpu = cpu_seconds() - cpu0;
  const auto st = server_.stats();
  log().info(
      "viewer: {:.2f} s CPU in {:.1f} s ({:.1f} % of one core); {} state messages sent, {} superseded, "
      "{} clients, {} dropped",
      cpu, wall, wall > 0 ? 100.0 * cpu / wall : 0.0, st.messages_sent, st.messages_superseded, st.clients_connected,
      st.clients_dropped);
  return 0;
}

}  // namespace parallax::viewer
