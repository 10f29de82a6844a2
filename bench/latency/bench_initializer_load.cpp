// One parallax-initializer serving N robots and M humans at a fixed keyframe rate each (issue
// 6: "4 robots and 2 humans at 2 keyframes/s each keeps up, with its CPU share reported").
//
//   build/release/bench/bench_initializer_load [--robots 4] [--humans 2] [--rate 2] [--seconds 20]
//                                              [--features 100] [--sigma-pct 30] [--reported 1]
//
// This process plays every robot and human over loopback DDS: humans publish office keyframes
// (image + pose + covariance, raw) at --rate Hz each; robots publish keyframes of --features
// features (σ_ρ = sigma-pct % of ρ) at --rate Hz each, round-robin in time, and take their
// updates from their own partitions. The initializer is a real process (default options) with
// --out; at the end its metrics.json gives its CPU time and largest backlog. Printed: keyframes
// sent / answered, keyframe → update latency p50/p90/p99/max, initializer CPU share of one core,
// max backlog, and whether it kept up (every keyframe answered, latency not growing: the last
// quarter's p50 within 2× the first quarter's).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "../office_pair.hpp"
#include "process_group.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

using namespace parallax;
using Clock = std::chrono::steady_clock;

namespace {

double pct(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::clamp(q * (v.size() - 1) + 0.5, 0.0, v.size() - 1.0))];
}

struct RobotLink {
  AgentId id;
  std::unique_ptr<dds::Subscriber> sub;
  std::unique_ptr<dds::Reader<parallax_LandmarkUpdate>> reader;
  std::map<KeyframeSeq, Clock::time_point> sent;
  std::vector<std::pair<double, double>> latency;  ///< (send time s, latency ms)
  KeyframeSeq next = 0;
};

}  // namespace

int main(int argc, char** argv) {
  int robots = 4, humans = 2, features = 100, sigma_pct = 30, reported = 1;
  double rate = 2.0, seconds = 20.0;
  CLI::App app("One parallax-initializer under N robots and M humans at a fixed keyframe rate");
  app.add_option("--robots", robots)->check(CLI::Range(1, 16));
  app.add_option("--humans", humans)->check(CLI::Range(1, 8));
  app.add_option("--rate", rate, "keyframes per second, per robot and per human")->check(CLI::Range(0.1, 30.0));
  app.add_option("--seconds", seconds)->check(CLI::Range(1.0, 600.0));
  app.add_option("--features", features)->check(CLI::Range(1, 400));
  app.add_option("--sigma-pct", sigma_pct, "σ_ρ as % of ρ")->check(CLI::Range(1, 100));
  app.add_option("--reported", reported, "1: the humans' noisy reported pose + covariance; 0: true pose")
      ->check(CLI::Range(0, 1));
  std::string config;
  app.add_option("--config", config, "agent configuration file passed to the initializer (idl/agent.proto)")
      ->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);

  const test::SimPair pair = bench::office_pair(features, sigma_pct / 100.0, reported != 0);

  const int domain = 150 + static_cast<int>(getpid() % 60);
  const std::filesystem::path out = std::filesystem::absolute("bench_initializer_load");
  std::filesystem::remove_all(out);
  const std::filesystem::path bin = std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "bin";
  cli::ProcessGroup group;
  std::vector<std::string> init_args{(bin / "parallax-initializer").string(),
                                     "--id",
                                     "900",
                                     "--domain",
                                     std::to_string(domain),
                                     "--out",
                                     out.string(),
                                     "--log-level",
                                     "warn"};
  if (!config.empty()) {
    init_args.push_back("--config");
    init_args.push_back(std::filesystem::absolute(config).string());
  }
  group.spawn(cli::ChildSpec{"initializer", init_args, (out.string() + ".log")});

  dds::Participant participant(static_cast<dds_domainid_t>(domain));
  dds::Topic<parallax_RobotKeyframe> robot_topic(participant, dds::kRobotKeyframeTopic);
  dds::Topic<parallax_HumanKeyframe> human_topic(participant, dds::kHumanKeyframeTopic);
  dds::Topic<parallax_LandmarkUpdate> update_topic(participant, dds::kLandmarkUpdateTopic);
  dds::Writer<parallax_RobotKeyframe> robot_writer(participant, robot_topic, dds::robot_keyframe_qos());
  std::vector<std::unique_ptr<dds::Writer<parallax_HumanKeyframe>>> human_writers;
  for (int h = 0; h < humans; ++h) {
    human_writers.push_back(
        std::make_unique<dds::Writer<parallax_HumanKeyframe>>(participant, human_topic, dds::human_keyframe_qos()));
  }
  std::vector<RobotLink> links(static_cast<std::size_t>(robots));
  for (int r = 0; r < robots; ++r) {
    auto& l = links[static_cast<std::size_t>(r)];
    l.id = r + 1;
    l.sub = std::make_unique<dds::Subscriber>(participant, std::vector<std::string>{dds::robot_partition(l.id)});
    l.reader = std::make_unique<dds::Reader<parallax_LandmarkUpdate>>(*l.sub, update_topic, dds::landmark_update_qos());
  }
  // Start when the initializer says it is serving (after its id claim), not merely when its
  // reader exists: keyframes sent before would queue and count as latency.
  {
    dds::Topic<parallax_AgentStatus> status_topic(participant, dds::kAgentStatusTopic);
    dds::Reader<parallax_AgentStatus> status_reader(participant, status_topic, dds::agent_status_qos());
    const auto give_up = Clock::now() + std::chrono::seconds(20);
    bool running = false;
    while (!running && Clock::now() < give_up) {
      for (auto& s : status_reader.take(16)) {
        if (!s.info.valid_data) continue;
        auto st = dds::from_msg(*s.data);
        running = running || (st.ok() && st.value().agent_id == 900 && st.value().state == "running");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!running || !robot_writer.wait_for_readers(1, std::chrono::seconds(5))) {
      std::fprintf(stderr, "parallax-initializer did not start serving (see %s.log)\n", out.string().c_str());
      return 1;
    }
  }
  for (auto& w : human_writers) w->wait_for_readers(1, std::chrono::seconds(10));

  // Messages prepared once; seq and stamp set per send.
  HumanKeyframe hk = pair.human;
  RobotKeyframe rk = pair.robot;
  const auto t0 = Clock::now();
  const double period = 1.0 / rate;
  std::vector<double> next_human(static_cast<std::size_t>(humans)), next_robot(static_cast<std::size_t>(robots));
  for (int h = 0; h < humans; ++h) next_human[static_cast<std::size_t>(h)] = period * h / humans;
  for (int r = 0; r < robots; ++r)
    next_robot[static_cast<std::size_t>(r)] = 0.5 + period * r / robots;  // after a human view
  std::vector<KeyframeSeq> human_seq(static_cast<std::size_t>(humans), 0);
  long long sent = 0, answered = 0;
  auto now_s = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto drain = [&] {
    for (auto& l : links) {
      for (auto& s : l.reader->take(16)) {
        if (!s.info.valid_data || s.data->robot_id != l.id) continue;
        auto it = l.sent.find(s.data->keyframe_seq);
        if (it == l.sent.end()) continue;
        l.latency.emplace_back(std::chrono::duration<double>(it->second - t0).count(),
                               std::chrono::duration<double, std::milli>(Clock::now() - it->second).count());
        l.sent.erase(it);
        ++answered;
      }
    }
  };
  while (now_s() < seconds) {
    const double t = now_s();
    for (int h = 0; h < humans; ++h) {
      auto& nh = next_human[static_cast<std::size_t>(h)];
      if (t < nh) continue;
      hk.human_id = 101 + h;
      hk.seq = human_seq[static_cast<std::size_t>(h)]++;
      hk.stamp = pair.human.stamp + static_cast<TimestampNs>(t * 1e9);
      human_writers[static_cast<std::size_t>(h)]->write(*dds::to_msg(hk));
      nh += period;
    }
    for (int r = 0; r < robots; ++r) {
      auto& nr = next_robot[static_cast<std::size_t>(r)];
      if (t < nr) continue;
      auto& l = links[static_cast<std::size_t>(r)];
      rk.robot_id = l.id;
      rk.seq = l.next++;
      rk.stamp = pair.robot.stamp + static_cast<TimestampNs>(t * 1e9);
      const auto msg = dds::to_msg(rk);
      l.sent[rk.seq] = Clock::now();
      robot_writer.write(*msg);
      ++sent;
      nr += period;
    }
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Let the last answers arrive (bounded).
  const auto grace = Clock::now() + std::chrono::seconds(10);
  while (answered < sent && Clock::now() < grace) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  group.terminate_all();

  std::vector<double> all, first_q, last_q;
  for (const auto& l : links) {
    for (const auto& [at, ms] : l.latency) {
      all.push_back(ms);
      if (at < seconds / 4) first_q.push_back(ms);
      if (at > 3 * seconds / 4) last_q.push_back(ms);
    }
  }
  nlohmann::json m;
  std::ifstream(out / "metrics.json") >> m;
  const double cpu = m.value("cpu_s", std::nan("")), dur = m.value("duration_s", std::nan(""));
  const bool kept_up = answered == sent && pct(last_q, 0.5) <= 2 * pct(first_q, 0.5);
  std::printf(
      "initializer load: %d robots + %d humans at %.1f keyframes/s each, %d features (σ_ρ %d %% of ρ), %s human pose, "
      "%.0f s\n",
      robots, humans, rate, features, sigma_pct, reported ? "reported" : "true", seconds);
  std::printf(
      "  robot keyframes sent %lld, answered %lld; latency p50 %.1f ms, p90 %.1f, p99 %.1f, max %.1f "
      "(first quarter p50 %.1f, last quarter p50 %.1f)\n",
      sent, answered, pct(all, 0.5), pct(all, 0.9), pct(all, 0.99), pct(all, 1.0), pct(first_q, 0.5), pct(last_q, 0.5));
  std::printf("  initializer: CPU %.2f s in %.2f s (%.0f %% of one core), max backlog %lld, human keyframes %lld\n",
              cpu, dur, 100 * cpu / dur, m.value("max_backlog", -1LL), m.value("human_keyframes", -1LL));
  std::printf("  kept up: %s\n", kept_up ? "yes" : "no");
  return kept_up ? 0 : 3;
}
