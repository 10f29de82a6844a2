#pragma once
/// The one place every Cyclone DDS return code is checked.
///
/// Cyclone's C API returns a dds_return_t (< 0: error code) or a dds_entity_t (< 0: error
/// code, > 0: handle). check() passes non-negative values through and turns negative ones
/// into a DdsError carrying dds_strretcode(rc). Library code never calls DDS_FATAL nor ends
/// the process itself; the error goes up to main() (exit code 1), except configuration problems, which
/// are parallax::ConfigError (exit 2, see config.hpp).
#include <stdexcept>
#include <string>
#include <string_view>

#include <dds/dds.h>

namespace parallax::dds {

class DdsError : public std::runtime_error {
 public:
  DdsError(dds_return_t code, std::string_view what);
  dds_return_t code() const { return code_; }

 private:
  dds_return_t code_;
};

/// Returns rc when rc ≥ 0; throws DdsError("<what>: <dds_strretcode(rc)>") otherwise.
dds_return_t check(dds_return_t rc, std::string_view what);

}  // namespace parallax::dds
