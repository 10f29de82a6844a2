#pragma once
/// EkfConfig (idl/ekf.proto) ↔ parallax::ekf::EkfOptions: the one converter each way.
/// ekf_config.hpp (protobuf-free) reads and writes files and text through them; tests use
/// them to check the schema's defaults against the struct's (tests/config).
#include <string>

#include "parallax/ekf/options.hpp"
#include "parallax/proto/ekf.pb.h"

namespace parallax::config {

/// EkfOptions::validate() reported as ConfigError "<file>: <field>: <rule> (got v)".
ekf::EkfOptions ekf_options_from_proto(const proto::EkfConfig& c, const std::string& file);
/// Every field of the schema written, defaults included.
proto::EkfConfig to_proto(const ekf::EkfOptions& o);

}  // namespace parallax::config
