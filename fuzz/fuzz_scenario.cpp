// Scenario files (common/config/src/scenario.cpp): parse_scenario() on fuzzed protobuf text,
// as `parallax sim|run` reads a scenario. Bad input must be a ConfigError; anything else
// escaping (another exception, a crash, UB) is a finding.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/scenario.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  parallax::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string source = (parallax::fuzz::scratch_dir("scenario") / "scenario.pbtxt").string();
  try {
    (void)parallax::config::parse_scenario(std::string(parallax::fuzz::as_text(data, size)), source);
  } catch (const parallax::ConfigError&) {
  }
  return 0;
}
