// Robot keyframe → landmark update latency through a real parallax-initializer process on
// loopback DDS (issue 6's "p50 ≤ 15 ms with 100 features, including the initializer's work").
//
//   build/release/bench/bench_latency [--benchmark_repetitions=5]
//
// The benchmark process plays one human and one robot: it publishes a human keyframe (office
// frame 300: image, pose, covariance; transient-local, as parallax-human does), then, per
// iteration, a robot keyframe with 100 features (Shi–Tomasi corners of the robot image with
// BRIEF descriptors, inverse depth perturbed by N(0, (r·ρ)²) and σ_ρ = r·ρ) under a new
// sequence number, and waits for the initializer's LandmarkUpdate in its own partition. The
// time from write to take is the latency; its p50/p90/p99 (ms) are counters, next to the
// sample count. Args: r in percent (10: a feature the robot has tracked for a while, 100: a
// fresh one), and whether the human keyframe carries the reported (noisy) pose with its
// covariance (1) or the true pose with zero covariance (0). The initializer runs with
// default options (2 views, coarse-to-fine search) and logs to bench_latency_initializer.log;
// PARALLAX_BENCH_INITIALIZER_CONFIG=FILE passes `--config FILE` to it (A/B of agent options).
// Every robot keyframe re-sends the same features against the same human keyframe, so with
// the alignment memory (remember_alignment, the default) every keyframe after the first
// starts from the kept alignment: the favourable case.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>

#include "../office_pair.hpp"
#include "process_group.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax {
namespace {

using Clock = std::chrono::steady_clock;
constexpr AgentId kRobot = 7, kHuman = 107, kInitializer = 900;

const test::SimPair& pair(int rel_sigma_pct, bool reported) {
  static std::map<std::pair<int, bool>, test::SimPair> cache;
  if (auto it = cache.find({rel_sigma_pct, reported}); it != cache.end()) return it->second;
  test::SimPair p = bench::office_pair(100, rel_sigma_pct / 100.0, reported);
  p.robot.robot_id = kRobot;
  p.human.stamp = p.robot.stamp;  // the initializer takes any held human keyframe (time_window_s 0)
  return cache.emplace(std::pair{rel_sigma_pct, reported}, std::move(p)).first->second;
}

/// One initializer process and this process's DDS entities, shared by every benchmark.
struct Rig {
  int domain = 150 + static_cast<int>(getpid() % 60);
  cli::ProcessGroup group;
  dds::Participant participant{static_cast<dds_domainid_t>(domain)};
  dds::Topic<parallax_RobotKeyframe> robot_topic{participant, dds::kRobotKeyframeTopic};
  dds::Topic<parallax_HumanKeyframe> human_topic{participant, dds::kHumanKeyframeTopic};
  dds::Topic<parallax_LandmarkUpdate> update_topic{participant, dds::kLandmarkUpdateTopic};
  dds::Writer<parallax_RobotKeyframe> robot_writer{participant, robot_topic, dds::robot_keyframe_qos()};
  dds::Subscriber subscriber{participant, {dds::robot_partition(kRobot)}};
  dds::Reader<parallax_LandmarkUpdate> update_reader{subscriber, update_topic, dds::landmark_update_qos()};
  dds::ReadCondition update_ready{update_reader};
  dds::WaitSet waitset;
  KeyframeSeq next_seq = 0, next_human_seq = 0;
  std::unique_ptr<dds::Writer<parallax_HumanKeyframe>> human_writer;

  Rig() {
    const std::filesystem::path bin =
        std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "bin";
    std::vector<std::string> args{(bin / "parallax-initializer").string(),
                                  "--id",
                                  std::to_string(kInitializer),
                                  "--domain",
                                  std::to_string(domain),
                                  "--log-level",
                                  "info"};
    if (const char* config = std::getenv("PARALLAX_BENCH_INITIALIZER_CONFIG")) {
      args.push_back("--config");
      args.push_back(std::filesystem::absolute(config).string());
    }
    group.spawn(cli::ChildSpec{"initializer", args, "bench_latency_initializer.log"});
    waitset.attach(update_ready, dds::AttachToken{1});
    if (!robot_writer.wait_for_readers(1, std::chrono::seconds(20))) {
      throw std::runtime_error("parallax-initializer did not appear on domain " + std::to_string(domain) +
                               " (see bench_latency_initializer.log)");
    }
  }
  ~Rig() { group.terminate_all(); }

  /// Replaces the held human keyframe: a fresh writer, as a new human (the old writer's
  /// liveliness ends, so the initializer drops the old human and its view).
  AgentId publish_human(HumanKeyframe kf) {
    human_writer.reset();
    kf.human_id = kHuman + static_cast<AgentId>(next_human_seq++);
    kf.seq = 0;
    human_writer =
        std::make_unique<dds::Writer<parallax_HumanKeyframe>>(participant, human_topic, dds::human_keyframe_qos());
    human_writer->wait_for_readers(1, std::chrono::seconds(10));
    human_writer->write(*dds::to_msg(kf));
    return kf.human_id;
  }

  /// Writes the keyframe under a new seq; the latency (ms) of its update, or < 0 on timeout.
  double round_trip(RobotKeyframe kf, LandmarkUpdate* out = nullptr) {
    kf.seq = next_seq++;
    const auto msg = dds::to_msg(kf);
    const auto t0 = Clock::now();
    robot_writer.write(*msg);
    while (Clock::now() - t0 < std::chrono::seconds(30)) {
      waitset.wait(std::chrono::milliseconds(200));
      for (auto& s : update_reader.take(8)) {
        if (!s.info.valid_data || s.data->keyframe_seq != kf.seq) continue;
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (out) {
          auto u = dds::from_msg(*s.data);
          if (u.ok()) *out = u.value();
        }
        return ms;
      }
    }
    return -1.0;
  }
};

Rig& rig() {
  static Rig r;
  return r;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::clamp(q * (v.size() - 1) + 0.5, 0.0, v.size() - 1.0))];
}

void BM_KeyframeToUpdate(benchmark::State& state) {
  const test::SimPair& p = pair(static_cast<int>(state.range(0)), state.range(1) != 0);
  Rig& r = rig();
  const AgentId human = r.publish_human(p.human);
  LandmarkUpdate first;
  // Until the initializer answers with this human's view only (the previous benchmark's human
  // is dropped when its writer's liveliness ends; until then both may be held).
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < give_up) {
    if (r.round_trip(p.robot, &first) < 0) {
      state.SkipWithError("no landmark update within 30 s");
      return;
    }
    if (first.views.size() == 1 && first.views[0].agent_id == human) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (first.views.size() != 1 || first.views[0].agent_id != human) {
    state.SkipWithError("the initializer never answered with this benchmark's human keyframe alone");
    return;
  }
  std::vector<double> ms;
  for (auto _ : state) {
    LandmarkUpdate u;
    const double t = r.round_trip(p.robot, &u);
    if (t < 0) {
      state.SkipWithError("no landmark update within 30 s");
      return;
    }
    if (u.views.empty()) {
      state.SkipWithError("the initializer answered without the human keyframe (dropped?)");
      return;
    }
    ms.push_back(t);
    state.SetIterationTime(t / 1000.0);
  }
  int initialized = 0;
  for (const auto& m : first.matches) initialized += m.status == MatchStatus::kInitialized;
  state.counters["features"] = static_cast<double>(p.robot.features.size());
  state.counters["initialized"] = initialized;
  state.counters["p50_ms"] = percentile(ms, 0.5);
  state.counters["p90_ms"] = percentile(ms, 0.9);
  state.counters["p99_ms"] = percentile(ms, 0.99);
}
BENCHMARK(BM_KeyframeToUpdate)
    ->ArgsProduct({{10, 100}, {0, 1}})
    ->ArgNames({"sigma_pct", "reported"})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace
}  // namespace parallax

BENCHMARK_MAIN();
