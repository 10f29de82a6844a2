// parallax-robot: the robot agent (thin main; see robot_node.hpp).
#include "robot_node.hpp"

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/cli.hpp"
#include "parallax/agent/isa_check.hpp"
#include "parallax/agent/sources.hpp"
#include "parallax/base/log.hpp"
#include "parallax/coop/scorer.hpp"

int main(int argc, char** argv) {
  using namespace parallax;
  CLI::App app{
      "parallax-robot: inverse-depth EKF monocular SLAM that publishes keyframes of uncertain features "
      "and applies the cooperative landmark updates addressed to it"};
  agent::CommonArgs args;
  bool solo = false;
  agent::add_common_options(app, args, true);
  app.add_flag("--solo", solo, "No cooperation and no DDS: the EKF alone on the same frames");
  return agent::run_agent_main(argc, argv, app, args, solo ? "robot-solo" : "robot", true, [&] {
    agent::AgentConfig cfg = agent::load_agent_config(args.config);
    agent::RobotSource src = agent::open_robot_source(args, cfg);
    dds::ShutdownSignal shutdown;
    robot::NodeOptions o;
    o.id = args.id;
    o.name = src.name + (solo ? "-solo" : "");
    o.domain = args.domain;
    o.solo = solo;
    o.deterministic = args.deterministic;
    o.realtime = args.realtime;
    o.config = cfg.robot;
    o.config.ekf = src.ekf;  // the scenario's per-robot file, at the scenario's frame rate
    o.describe = coop::describe_options(cfg.initializer.service.coop);
    o.every_keyframe_image = coop::needs_robot_image(cfg.initializer.service.coop);
    o.out_dir = args.out;
    o.status_stdout = args.status_stdout;
    robot::RobotNode node(o, std::move(src.source), src.T_w_c0, std::move(src.known_points), shutdown);
    return node.run();
  });
}
