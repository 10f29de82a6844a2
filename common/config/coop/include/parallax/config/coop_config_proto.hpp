#pragma once
/// CoopConfig (idl/coop.proto) ↔ parallax::coop::CoopOptions: the one converter each way.
/// coop_config.hpp (protobuf-free) reads and writes files and text through them; tests use
/// them to check the schema's defaults against the struct's (tests/config).
#include <string>

#include "parallax/coop/initializer.hpp"
#include "parallax/proto/coop.pb.h"

namespace parallax::config {

/// Checks every field (ConfigError "<file>: <field>: <rule> (got v)"), then CoopOptions::validate().
coop::CoopOptions coop_options_from_proto(const proto::CoopConfig& c, const std::string& file);
/// Every field of the schema written, defaults included.
proto::CoopConfig to_proto(const coop::CoopOptions& o);

}  // namespace parallax::config
