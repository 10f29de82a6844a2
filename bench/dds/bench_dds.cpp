// Keyframe latency and throughput through common/dds between two processes on loopback,
// comparable with `ddsperf ping`/`pong` and `pub`/`sub` (see README, "DDS transport
// benchmark"). The benchmark re-executes itself with --pong as the echo process.
//
//   CYCLONEDDS_URI=file://$PWD/deploy/cyclonedds/loopback.xml build/release/bench/bench_dds
//
// Round trip: write a wire sample on *_ping, the echo process takes it and writes it back
// on *_pong (reliable, keep-last 1, as ddsperf's ping/pong), wait on a WaitSet until it is
// back, take it. Per-sample round-trip times are recorded: p50/p90/p99 counters (µs).
// Throughput: bursts of 64 human keyframes (reliable keep-all), the echo process acks the
// last one of each burst.
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <sys/wait.h>

#include "sample_data.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

extern char** environ;

namespace parallax::dds {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kRobotFeatures = 100;
constexpr int kBurst = 64;

std::string name(const char* base, const std::string& what, const std::string& suffix) {
  std::string s(base);
  s += what;
  s += suffix;
  return s;
}

Qos ping_qos() {
  return Qos::reliable_keep_last(1, 10s);
}
Qos flood_qos() {
  return Qos::reliable_keep_all(kBurst, 1, kBurst, 10s);
}

/// The echo process.
int run_pong(int domain, const std::string& sfx) {
  ShutdownSignal shutdown;
  Participant p(domain);
  Topic<parallax_RobotKeyframe> rping(p, name(kRobotKeyframeTopic, "_ping", sfx)),
      rpong(p, name(kRobotKeyframeTopic, "_pong", sfx));
  Topic<parallax_HumanKeyframe> hping(p, name(kHumanKeyframeTopic, "_ping", sfx)),
      hpong(p, name(kHumanKeyframeTopic, "_pong", sfx));
  Topic<parallax_HumanKeyframe> flood(p, name(kHumanKeyframeTopic, "_flood", sfx));
  Topic<parallax_AgentStatus> ack(p, name(kAgentStatusTopic, "_ack", sfx));
  Reader<parallax_RobotKeyframe> r_rping(p, rping, ping_qos());
  Writer<parallax_RobotKeyframe> w_rpong(p, rpong, ping_qos());
  Reader<parallax_HumanKeyframe> r_hping(p, hping, ping_qos());
  Writer<parallax_HumanKeyframe> w_hpong(p, hpong, ping_qos());
  Reader<parallax_HumanKeyframe> r_flood(p, flood, flood_qos());
  Writer<parallax_AgentStatus> w_ack(p, ack, ping_qos());
  w_rpong.set_count_bytes(false);  // the echo side does not count: count_bytes=1 in the
  w_hpong.set_count_bytes(false);  // parent then shows what a real publisher pays
  ReadCondition c1(r_rping), c2(r_hping), c3(r_flood);
  WaitSet ws;
  ws.attach(c1, AttachToken{1});
  ws.attach(c2, AttachToken{2});
  ws.attach(c3, AttachToken{3});
  ws.attach(shutdown.guard(), AttachToken{0});
  auto status = to_msg(test::make_status());
  std::vector<Sample<parallax_RobotKeyframe>> rbuf(4);
  std::vector<Sample<parallax_HumanKeyframe>> hbuf(4), fbuf(kBurst);
  while (!shutdown.requested()) {
    ws.wait(1s);
    for (std::size_t i = 0, n = r_rping.take_into(rbuf); i < n; ++i)
      if (rbuf[i].info.valid_data) w_rpong.write(rbuf[i].data);
    for (std::size_t i = 0, n = r_hping.take_into(hbuf); i < n; ++i)
      if (hbuf[i].info.valid_data) w_hpong.write(hbuf[i].data);
    for (std::size_t i = 0, n = r_flood.take_into(fbuf); i < n; ++i) {
      if (fbuf[i].info.valid_data && fbuf[i].data->seq % kBurst == kBurst - 1) {
        status->seq = fbuf[i].data->seq;
        w_ack.write(status);
      }
    }
  }
  return 0;
}

/// Parent side: the echo child and this process's entities.
struct Rig {
  pid_t child = -1;
  std::unique_ptr<Participant> p;
  std::unique_ptr<Topic<parallax_RobotKeyframe>> rping, rpong;
  std::unique_ptr<Topic<parallax_HumanKeyframe>> hping, hpong, flood;
  std::unique_ptr<Topic<parallax_AgentStatus>> ack;
  std::unique_ptr<Writer<parallax_RobotKeyframe>> w_rping;
  std::unique_ptr<Reader<parallax_RobotKeyframe>> r_rpong;
  std::unique_ptr<Writer<parallax_HumanKeyframe>> w_hping, w_flood;
  std::unique_ptr<Reader<parallax_HumanKeyframe>> r_hpong;
  std::unique_ptr<Reader<parallax_AgentStatus>> r_ack;

  ~Rig() {
    if (child > 0) {
      ::kill(child, SIGTERM);
      for (int i = 0; i < 200; ++i) {
        int st = 0;
        if (::waitpid(child, &st, WNOHANG) == child) return;
        std::this_thread::sleep_for(10ms);
      }
      ::kill(child, SIGKILL);
      int st = 0;
      ::waitpid(child, &st, 0);
    }
  }
};
Rig* g_rig = nullptr;

/// Waits for one valid sample, taken into `buf[0]` (reused: no allocation per sample).
template <class T>
bool wait_one(Reader<T>& r, WaitSet& ws, std::vector<Sample<T>>& buf) {
  for (int tries = 0; tries < 50; ++tries) {
    ws.wait(100ms);
    if (r.take_into(buf) == 1 && buf[0].info.valid_data) return true;
  }
  return false;
}

void set_percentiles(benchmark::State& state, std::vector<double>& us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  auto at = [&](double q) {
    return us[std::min(us.size() - 1, static_cast<std::size_t>(q * static_cast<double>(us.size())))];
  };
  state.counters["p50_us"] = at(0.50);
  state.counters["p90_us"] = at(0.90);
  state.counters["p99_us"] = at(0.99);
}

/// Round trip of a wire sample. `convert`: also to_msg before writing and from_msg after.
template <class T, class Domain, class MakeMsg>
void round_trip(benchmark::State& state, Writer<T>& w, Reader<T>& r, const Domain& domain, MakeMsg make_msg,
                bool convert, bool count_bytes) {
  w.set_count_bytes(count_bytes);
  ReadCondition rc(r);
  WaitSet ws;
  ws.attach(rc, AttachToken{1});
  auto msg = make_msg(domain);
  std::vector<double> us;
  us.reserve(100000);
  std::vector<Sample<T>> back(1);
  for (auto _ : state) {
    const auto t0 = Clock::now();
    if (convert) msg = make_msg(domain);
    w.write(msg);
    if (!wait_one(r, ws, back)) {
      state.SkipWithError("no echo within 5 s");
      break;
    }
    if (convert) {
      auto d = from_msg(*back[0].data);
      benchmark::DoNotOptimize(d);
      if (!d.ok()) state.SkipWithError(d.reason().c_str());
    }
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  const auto bytes = detail::CdrSizer(TopicTraits<T>::descriptor()).size(msg.get());
  state.counters["sample_bytes"] = bytes;
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * 2 * bytes);
  set_percentiles(state, us);
  w.set_count_bytes(true);
}

void BM_RoundTripRobotKeyframe(benchmark::State& state) {
  const auto kf = test::make_robot_keyframe(1, kRobotFeatures);
  round_trip(
      state, *g_rig->w_rping, *g_rig->r_rpong, kf, [](const RobotKeyframe& k) { return to_msg(k); },
      state.range(0) != 0, state.range(1) != 0);
}
BENCHMARK(BM_RoundTripRobotKeyframe)
    ->ArgNames({"convert", "count_bytes"})
    ->Args({0, 1})
    ->Args({0, 0})
    ->Args({1, 1})
    ->UseRealTime()
    ->MinTime(1.0);

void BM_RoundTripHumanKeyframeRaw(benchmark::State& state) {
  const auto kf = test::make_human_keyframe(2);
  round_trip(
      state, *g_rig->w_hping, *g_rig->r_hpong, kf, [](const HumanKeyframe& k) { return to_msg(k); },
      state.range(0) != 0, state.range(1) != 0);
}
BENCHMARK(BM_RoundTripHumanKeyframeRaw)
    ->ArgNames({"convert", "count_bytes"})
    ->Args({0, 1})
    ->Args({0, 0})
    ->Args({1, 1})
    ->UseRealTime()
    ->MinTime(1.0);

/// Baseline: the same entities driven through the raw C API (dds_write, a C waitset,
/// dds_take with a loan + dds_return_loan): what common/dds adds is the difference.
template <class T>
void raw_c_round_trip(benchmark::State& state, dds_entity_t w, dds_entity_t r, const T& msg, bool loan = true) {
  Owned<T> own;
  const dds_entity_t rc = dds_create_readcondition(r, DDS_ANY_STATE);
  const dds_entity_t ws = dds_create_waitset(DDS_CYCLONEDDS_HANDLE);
  dds_waitset_attach(ws, rc, 1);
  std::vector<double> us;
  us.reserve(100000);
  for (auto _ : state) {
    const auto t0 = Clock::now();
    if (dds_write(w, &msg) < 0) {
      state.SkipWithError("dds_write failed");
      break;
    }
    bool got = false;
    for (int tries = 0; tries < 50 && !got; ++tries) {
      dds_attach_t x;
      dds_waitset_wait(ws, &x, 1, DDS_MSECS(100));
      void* buf[1] = {loan ? nullptr : own.get()};
      dds_sample_info_t si[1];
      const dds_return_t n = dds_take(r, buf, si, 1, 1);
      if (n > 0) {
        got = si[0].valid_data;
        benchmark::DoNotOptimize(buf[0]);
        if (loan) dds_return_loan(r, buf, n);
      }
    }
    if (!got) {
      state.SkipWithError("no echo within 5 s");
      break;
    }
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  dds_delete(ws);
  dds_delete(rc);
  set_percentiles(state, us);
}

void BM_RoundTripRobotKeyframeRawC(benchmark::State& state) {
  const auto msg = to_msg(test::make_robot_keyframe(1, kRobotFeatures));
  raw_c_round_trip(state, g_rig->w_rping->handle(), g_rig->r_rpong->handle(), *msg, state.range(0) != 0);
}
BENCHMARK(BM_RoundTripRobotKeyframeRawC)->ArgName("loan")->Arg(1)->Arg(0)->UseRealTime()->MinTime(1.0);

void BM_RoundTripHumanKeyframeRawC(benchmark::State& state) {
  const auto msg = to_msg(test::make_human_keyframe(2));
  raw_c_round_trip(state, g_rig->w_hping->handle(), g_rig->r_hpong->handle(), *msg);
}
BENCHMARK(BM_RoundTripHumanKeyframeRawC)->UseRealTime()->MinTime(1.0);

void BM_ThroughputHumanKeyframeRaw(benchmark::State& state) {
  auto msg = to_msg(test::make_human_keyframe(3));
  auto& w = *g_rig->w_flood;
  auto& r = *g_rig->r_ack;
  ReadCondition rc(r);
  WaitSet ws;
  ws.attach(rc, AttachToken{1});
  std::int64_t seq = 0;
  std::vector<Sample<parallax_AgentStatus>> ack(1);
  for (auto _ : state) {
    for (int i = 0; i < kBurst; ++i) {
      msg->seq = seq++;
      w.write(msg);
    }
    bool got = false;
    while (!got) {
      if (!wait_one(r, ws, ack)) {
        state.SkipWithError("no ack within 5 s");
        break;
      }
      got = ack[0].data->seq == seq - 1;
    }
    if (!got) break;
  }
  const double bytes =
      static_cast<double>(detail::CdrSizer(TopicTraits<parallax_HumanKeyframe>::descriptor()).size(msg.get()));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kBurst);
  state.SetBytesProcessed(static_cast<std::int64_t>(static_cast<double>(state.iterations()) * kBurst * bytes));
  state.counters["Gbit_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kBurst * bytes * 8e-9, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ThroughputHumanKeyframeRaw)->UseRealTime()->MinTime(1.0);

// ---- converters alone (no DDS) ----------------------------------------------------------
void BM_ToMsgRobotKeyframe(benchmark::State& state) {
  const auto kf = test::make_robot_keyframe(4, kRobotFeatures);
  for (auto _ : state) benchmark::DoNotOptimize(to_msg(kf));
}
BENCHMARK(BM_ToMsgRobotKeyframe);

/// Cyclone's serializer on the sample: the cost of the byte counter (one extra pass).
void BM_CdrSizeRobotKeyframe(benchmark::State& state) {
  const auto msg = to_msg(test::make_robot_keyframe(4, kRobotFeatures));
  detail::CdrSizer sizer(TopicTraits<parallax_RobotKeyframe>::descriptor());
  for (auto _ : state) benchmark::DoNotOptimize(sizer.size(msg.get()));
}
BENCHMARK(BM_CdrSizeRobotKeyframe);

void BM_CdrSizeHumanKeyframeRaw(benchmark::State& state) {
  const auto msg = to_msg(test::make_human_keyframe(4));
  detail::CdrSizer sizer(TopicTraits<parallax_HumanKeyframe>::descriptor());
  for (auto _ : state) benchmark::DoNotOptimize(sizer.size(msg.get()));
}
BENCHMARK(BM_CdrSizeHumanKeyframeRaw);

void BM_FromMsgRobotKeyframe(benchmark::State& state) {
  const auto msg = to_msg(test::make_robot_keyframe(4, kRobotFeatures));
  for (auto _ : state) benchmark::DoNotOptimize(from_msg(*msg));
}
BENCHMARK(BM_FromMsgRobotKeyframe);

void BM_HumanKeyframeEncodeDecode(benchmark::State& state) {
  const auto kf = test::make_human_keyframe(5);
  const ImageOptions opt{static_cast<ImageEncoding>(state.range(0))};
  std::uint32_t bytes = 0;
  for (auto _ : state) {
    auto msg = to_msg(kf, opt);
    bytes = msg->image.data._length;
    benchmark::DoNotOptimize(from_msg(*msg));
  }
  state.counters["image_bytes"] = bytes;
}
BENCHMARK(BM_HumanKeyframeEncodeDecode)
    ->ArgName("raw0_png1_jpeg2")
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMicrosecond);

int run_benchmarks(int argc, char** argv) {
  const int domain = 20 + static_cast<int>(::getpid() % 60);
  const std::string sfx = test::isolated_suffix();
  Rig rig;
  g_rig = &rig;
  rig.p = std::make_unique<Participant>(domain);  // before spawning: configure_environment()
  const std::string dom = std::to_string(domain);
  std::vector<std::string> args = {"/proc/self/exe", "--pong", dom, sfx};
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  if (posix_spawn(&rig.child, "/proc/self/exe", nullptr, nullptr, cargs.data(), environ) != 0) {
    std::fprintf(stderr, "cannot spawn the echo process\n");
    return kExitFailure;
  }
  auto& p = *rig.p;
  rig.rping = std::make_unique<Topic<parallax_RobotKeyframe>>(p, name(kRobotKeyframeTopic, "_ping", sfx));
  rig.rpong = std::make_unique<Topic<parallax_RobotKeyframe>>(p, name(kRobotKeyframeTopic, "_pong", sfx));
  rig.hping = std::make_unique<Topic<parallax_HumanKeyframe>>(p, name(kHumanKeyframeTopic, "_ping", sfx));
  rig.hpong = std::make_unique<Topic<parallax_HumanKeyframe>>(p, name(kHumanKeyframeTopic, "_pong", sfx));
  rig.flood = std::make_unique<Topic<parallax_HumanKeyframe>>(p, name(kHumanKeyframeTopic, "_flood", sfx));
  rig.ack = std::make_unique<Topic<parallax_AgentStatus>>(p, name(kAgentStatusTopic, "_ack", sfx));
  rig.w_rping = std::make_unique<Writer<parallax_RobotKeyframe>>(p, *rig.rping, ping_qos());
  rig.r_rpong = std::make_unique<Reader<parallax_RobotKeyframe>>(p, *rig.rpong, ping_qos());
  rig.w_hping = std::make_unique<Writer<parallax_HumanKeyframe>>(p, *rig.hping, ping_qos());
  rig.r_hpong = std::make_unique<Reader<parallax_HumanKeyframe>>(p, *rig.hpong, ping_qos());
  rig.w_flood = std::make_unique<Writer<parallax_HumanKeyframe>>(p, *rig.flood, flood_qos());
  rig.r_ack = std::make_unique<Reader<parallax_AgentStatus>>(p, *rig.ack, ping_qos());
  if (!rig.w_rping->wait_for_readers(1, 20s) || !rig.r_rpong->wait_for_writers(1, 20s) ||
      !rig.w_hping->wait_for_readers(1, 20s) || !rig.r_hpong->wait_for_writers(1, 20s) ||
      !rig.w_flood->wait_for_readers(1, 20s) || !rig.r_ack->wait_for_writers(1, 20s)) {
    std::fprintf(stderr, "echo process did not match within 20 s\n");
    return kExitFailure;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return kExitOk;
}

}  // namespace
}  // namespace parallax::dds

int main(int argc, char** argv) {
  try {
    if (argc == 4 && std::strcmp(argv[1], "--pong") == 0) return parallax::dds::run_pong(std::atoi(argv[2]), argv[3]);
    return parallax::dds::run_benchmarks(argc, argv);
  } catch (const parallax::ConfigError& e) {
    std::fprintf(stderr, "bench_dds: %s\n", e.what());
    return parallax::kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_dds: %s\n", e.what());
    return parallax::kExitFailure;
  }
}
