// Publisher process of the two-process DDS test: publishes deterministic robot keyframes
// (seed = seq) and human keyframes with raw 640×480 images (seed = 1000 + seq), then waits
// until every sample is acknowledged. --hold keeps it alive (status writer asserting
// liveliness) until SIGTERM, for the test that kills it.
#include <chrono>
#include <iostream>

#include <CLI/CLI.hpp>

#include "sample_data.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

using namespace parallax;
using namespace std::chrono_literals;

int main(int argc, char** argv) {
  CLI::App app("two-process DDS test publisher");
  int domain = 0;
  std::string suffix;
  int robots = 200, features = 200, humans = 200;
  bool hold = false;
  app.add_option("--domain", domain)->required();
  app.add_option("--suffix", suffix)->required();
  app.add_option("--robots", robots);
  app.add_option("--features", features);
  app.add_option("--humans", humans);
  app.add_flag("--hold", hold);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    dds::ShutdownSignal shutdown;
    dds::Participant p(domain);
    dds::Topic<parallax_RobotKeyframe> tr(p, dds::kRobotKeyframeTopic + suffix);
    dds::Topic<parallax_HumanKeyframe> th(p, dds::kHumanKeyframeTopic + suffix);
    dds::Topic<parallax_AgentStatus> ts(p, dds::kAgentStatusTopic + suffix);
    const dds::Qos q = dds::Qos::reliable_keep_all(16, 1, 16, 30s);
    dds::Writer<parallax_RobotKeyframe> wr(p, tr, q);
    dds::Writer<parallax_HumanKeyframe> wh(p, th, q);
    dds::Writer<parallax_AgentStatus> ws(p, ts, dds::agent_status_qos());
    if (!wr.wait_for_readers(1, 20s) || !wh.wait_for_readers(1, 20s) || !ws.wait_for_readers(1, 20s)) {
      std::cerr << "publisher: no reader matched within 20 s\n";
      return kExitFailure;
    }
    for (int i = 0; i < std::max(robots, humans); ++i) {
      if (shutdown.requested()) return kExitFailure;
      if (i < robots) wr.write(dds::to_msg(test::make_robot_keyframe(static_cast<std::uint64_t>(i), features, 3, i)));
      if (i < humans) wh.write(dds::to_msg(test::make_human_keyframe(1000 + static_cast<std::uint64_t>(i), 9, i)));
    }
    AgentStatus st = test::make_status();
    st.state = "finished";
    st.keyframes_sent = robots + humans;
    st.bytes_sent = static_cast<std::int64_t>(wr.bytes_written() + wh.bytes_written());
    ws.write(dds::to_msg(st));
    if (wr.wait_for_acks(30s) != dds::AckStatus::kAcknowledged ||
        wh.wait_for_acks(30s) != dds::AckStatus::kAcknowledged ||
        ws.wait_for_acks(30s) != dds::AckStatus::kAcknowledged) {
      std::cerr << "publisher: samples not acknowledged within 30 s\n";
      return kExitFailure;
    }
    std::cout << "published " << robots << " robot keyframes (" << wr.bytes_written() << " B) and " << humans
              << " human keyframes (" << wh.bytes_written() << " B)" << std::endl;
    if (hold) {
      dds::WaitSet waitset;
      waitset.attach(shutdown.guard(), dds::AttachToken{0});
      while (!shutdown.requested()) waitset.wait(10s);
    }
    return kExitOk;
  } catch (const ConfigError& e) {
    std::cerr << "publisher: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "publisher: " << e.what() << "\n";
    return kExitFailure;
  }
}
