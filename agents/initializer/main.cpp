// parallax-initializer: the cooperative initializer service (thin main; see initializer_node.hpp).
#include "initializer_node.hpp"

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/cli.hpp"
#include "parallax/agent/isa_check.hpp"
#include "parallax/base/log.hpp"
#include "parallax/config/scenario.hpp"

int main(int argc, char** argv) {
  using namespace parallax;
  CLI::App app{
      "parallax-initializer: matches robot keyframes against human keyframes in their common region "
      "and returns landmark updates to each robot"};
  agent::CommonArgs args;
  agent::add_common_options(app, args, false);
  std::string scenario;
  app.add_option("--scenario", scenario,
                 "Scenario file (optional: only checked and named in the log; the service "
                 "needs no world)")
      ->check(CLI::ExistingFile);
  return agent::run_agent_main(argc, argv, app, args, "initializer", false, [&] {
    const agent::AgentConfig cfg = agent::load_agent_config(args.config);
    if (!scenario.empty()) log().info("scenario {}", config::load_scenario(scenario).scenario.name);
    dds::ShutdownSignal shutdown;
    initializer::NodeOptions o;
    o.id = args.id;
    o.name = "initializer";
    o.domain = args.domain;
    o.config = cfg.initializer;
    o.config.service.causal = args.deterministic;  // the same updates however far ahead a human runs
    o.deterministic = args.deterministic;
    o.out_dir = args.out;
    o.status_stdout = args.status_stdout;
    initializer::InitializerNode node(o, shutdown);
    return node.run();
  });
}
