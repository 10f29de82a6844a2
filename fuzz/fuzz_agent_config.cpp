// Agent configuration files (agents/common/src/agent_config.cpp, idl/agent.proto):
// load_agent_config() on a fuzzed file, as every agent reads --config. The scratch folder
// holds valid `ekf.pbtxt` and `coop.pbtxt` so that robot.ekf_config / coop_config can name
// them. Bad input must be a ConfigError.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/agent/agent_config.hpp"
#include "parallax/base/errors.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  parallax::fuzz::quiet();
  const auto& dir = parallax::fuzz::scratch_dir("agent_config");
  parallax::fuzz::write_file(dir / "ekf.pbtxt", "");
  parallax::fuzz::write_file(dir / "coop.pbtxt", "");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = (parallax::fuzz::scratch_dir("agent_config") / "agents.pbtxt").string();
  parallax::fuzz::write_file(path, parallax::fuzz::as_text(data, size));
  try {
    (void)parallax::agent::load_agent_config(path);
  } catch (const parallax::ConfigError&) {
  }
  return 0;
}
