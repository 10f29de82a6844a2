// The option files of the cooperative initializer (CoopConfig, common/config/coop) and of
// the EKF (EkfConfig, common/config/ekf): every input is parsed as both. Bad input must be a
// ConfigError; options that parse are written as text and must parse again.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/coop_config.hpp"
#include "parallax/config/ekf_config.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  parallax::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(parallax::fuzz::as_text(data, size));
  try {
    const auto coop = parallax::config::parse_coop_config(text, "coop.pbtxt");
    (void)parallax::config::parse_coop_config(parallax::config::coop_config_text(coop), "coop_again.pbtxt");
  } catch (const parallax::ConfigError& e) {
    if (std::string(e.what()).starts_with("coop_again.pbtxt")) throw;  // round trip broken: a finding
  }
  try {
    const auto ekf = parallax::config::parse_ekf_config(text, "ekf.pbtxt");
    (void)parallax::config::parse_ekf_config(parallax::config::ekf_config_text(ekf), "ekf_again.pbtxt");
  } catch (const parallax::ConfigError& e) {
    if (std::string(e.what()).starts_with("ekf_again.pbtxt")) throw;
  }
  return 0;
}
