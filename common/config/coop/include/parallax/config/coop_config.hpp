#pragma once
/// The cooperative initializer's options from protobuf text (schema idl/coop.proto, message
/// CoopConfig) ↔ parallax::coop::CoopOptions. This header is protobuf-free.
#include <string>

#include "parallax/coop/initializer.hpp"

namespace parallax::config {

/// Load a CoopConfig text file; throws ConfigError naming the file and field.
coop::CoopOptions load_coop_config(const std::string& path);
/// Parse CoopConfig text (`source_name` in messages).
coop::CoopOptions parse_coop_config(const std::string& text, const std::string& source_name);
/// The options as CoopConfig text (every field, defaults included).
std::string coop_config_text(const coop::CoopOptions& options);

}  // namespace parallax::config
