#pragma once
/// The EKF's options from protobuf text (schema idl/ekf.proto, message EkfConfig) ↔
/// parallax::ekf::EkfOptions. This header is protobuf-free.
#include <string>

#include "parallax/ekf/options.hpp"

namespace parallax::config {

/// Load an EkfConfig text file; throws ConfigError naming the file (and line/column for syntax
/// errors and unknown fields, the field for out-of-range values).
ekf::EkfOptions load_ekf_config(const std::string& path);
/// Parse EkfConfig text (`source_name` in messages).
ekf::EkfOptions parse_ekf_config(const std::string& text, const std::string& source_name);
/// The options as EkfConfig text (every field, defaults included).
std::string ekf_config_text(const ekf::EkfOptions& options);

}  // namespace parallax::config
