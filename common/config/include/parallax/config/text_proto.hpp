#pragma once
/// Protobuf text files (the one configuration system of Parallax).
///
/// load_text_proto() reads a file with google::protobuf::TextFormat::Parser and turns every
/// problem into a parallax::ConfigError that names the file:
///   * missing or unreadable file          → "<file>: cannot read ..."
///   * syntax error, unknown field or enum  → "<file>:<line>:<column>: <parser message>"
///     (line and column 1-based; a tab advances the column to the next multiple of 8, as in
///     protobuf's tokenizer)
/// Unknown fields are rejected (TextFormat's default; never relaxed), so a typo in a field
/// name is an error, not a silently ignored option.
///
/// Semantic checks (ranges, cross-field rules) belong to each converter; they report the
/// field path, e.g. "robots[0].camera.fx", with field_error().
#include <string>

#include <google/protobuf/message.h>

namespace parallax::config {

/// Parse `path` into `msg` (cleared first). Throws ConfigError.
void load_text_proto(const std::string& path, google::protobuf::Message& msg);

/// Parse `text` into `msg`; `source_name` is used as the file name in error messages.
void parse_text_proto(const std::string& text, const std::string& source_name, google::protobuf::Message& msg);

/// The effective configuration as protobuf text, with every field the schema defines shown
/// with its (possibly default) value — what agents log once at start-up.
std::string to_text(const google::protobuf::Message& msg, bool include_defaults = true);

/// Write `msg` as protobuf text to `path` (throws std::runtime_error if it cannot be written).
void save_text_proto(const std::string& path, const google::protobuf::Message& msg,
                     const std::string& header_comment = "");

/// Log "<what>:\n<to_text(msg)>" at info level through parallax::log().
void log_effective_config(const std::string& what, const google::protobuf::Message& msg);

}  // namespace parallax::config
