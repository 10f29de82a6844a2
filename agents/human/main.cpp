// parallax-human: a camera with a known pose that publishes human keyframes (thin main; see
// human_node.hpp).
#include "human_node.hpp"

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/cli.hpp"
#include "parallax/agent/isa_check.hpp"
#include "parallax/agent/sources.hpp"

int main(int argc, char** argv) {
  using namespace parallax;
  CLI::App app{"parallax-human: publishes keyframes (image + known pose + covariance) at a configurable rate"};
  agent::CommonArgs args;
  std::string encoding;
  double period = 0;
  bool exit_at_end = false;
  bool from_marker = false;
  std::string marker_map;
  agent::add_common_options(app, args, true);
  app.add_flag("--exit-at-end", exit_at_end,
               "Exit after the last frame (default: stay alive until SIGTERM so a restarted initializer still "
               "receives the last keyframes)");
  app.add_option("--image-encoding", encoding, "raw, png or jpeg (default: the config file's, else raw)")
      ->check(CLI::IsMember({"raw", "png", "jpeg"}));
  app.add_flag("--pose-from-marker", from_marker,
               "The pose of each frame from the ArUco markers it sees (the marker map, else the scenario world's "
               "markers) instead of the reported pose; frames without a marker publish no keyframe");
  app.add_option("--marker-map", marker_map, "Marker map file (idl/markers.proto; implies --pose-from-marker)")
      ->check(CLI::ExistingFile);
  app.add_option("--keyframe-period", period, "Seconds between keyframes (default: config, else the scenario's rate)")
      ->check(CLI::PositiveNumber);
  return agent::run_agent_main(argc, argv, app, args, "human", true, [&] {
    agent::AgentConfig cfg = agent::load_agent_config(args.config);
    if (from_marker || !marker_map.empty()) cfg.human.pose_source = agent::HumanConfig::PoseSource::kMarkers;
    if (!marker_map.empty()) cfg.human.marker_map = marker_map;
    agent::HumanSource src = agent::open_human_source(args, cfg);
    dds::ShutdownSignal shutdown;
    human::NodeOptions o;
    o.id = args.id;
    o.name = src.name;
    o.domain = args.domain;
    o.keyframe_period_s = period > 0 ? period : src.keyframe_period_s;
    o.image = cfg.human.image;
    if (encoding == "raw") o.image.encoding = ImageEncoding::kRaw;
    if (encoding == "png") o.image.encoding = ImageEncoding::kPng;
    if (encoding == "jpeg") o.image.encoding = ImageEncoding::kJpeg;
    o.realtime = args.realtime;
    o.wait_for_acks = args.deterministic;
    o.wait_for_initializer_s = args.deterministic ? 10.0 : 0.0;
    o.exit_at_end = exit_at_end;
    o.out_dir = args.out;
    o.status_stdout = args.status_stdout;
    human::HumanNode node(o, std::move(src.source), std::move(src.pose), shutdown);
    return node.run();
  });
}
