#include "parallax/config/text_proto.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/base/out_file.hpp"

namespace parallax::config {
namespace {

namespace pb = google::protobuf;

/// Records the first error the parser reports (it stops at the first one anyway);
/// warnings are logged.
class FirstErrorCollector : public pb::io::ErrorCollector {
 public:
  FirstErrorCollector(std::string source, const std::string& text) : source_(std::move(source)), text_(text) {}

  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    if (has_error_) return;
    has_error_ = true;
    // The tokenizer counts from 0; -1 means "no position" (e.g. missing required fields).
    line_ = line >= 0 ? line + 1 : 0;
    column_ = column >= 0 ? column + 1 : 0;
    message_ = message;
    point_at_unknown_name(line);
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    log().warn("{}:{}:{}: {}", source_, line + 1, column + 1, message);
  }

  [[noreturn]] void raise() const {
    if (line_ > 0) throw ConfigError(source_, line_, column_, message_);
    throw ConfigError(source_, message_);
  }
  bool has_error() const { return has_error_; }

 private:
  /// For an unknown field the parser reports the token after the name; point at the name
  /// itself (the typo) when it is found earlier on the same line and no tabs intervene.
  void point_at_unknown_name(int line0) {
    static const std::string kMarker = "has no field named \"";
    const auto m = message_.find(kMarker);
    if (m == std::string::npos || line0 < 0) return;
    const auto end = message_.find('"', m + kMarker.size());
    if (end == std::string::npos) return;
    const std::string name = message_.substr(m + kMarker.size(), end - m - kMarker.size());
    std::size_t begin = 0;
    for (int l = 0; l < line0; ++l) {
      begin = text_.find('\n', begin);
      if (begin == std::string::npos) return;
      ++begin;
    }
    const std::string line_text = text_.substr(begin, text_.find('\n', begin) - begin);
    if (line_text.find('\t') != std::string::npos) return;
    const auto at = line_text.rfind(name, static_cast<std::size_t>(std::max(0, column_ - 1)));
    if (at != std::string::npos) column_ = static_cast<int>(at) + 1;
  }

  std::string source_;
  const std::string& text_;
  bool has_error_ = false;
  int line_ = 0;
  int column_ = 0;
  std::string message_;
};

/// Set every unset singular scalar/enum field of `msg` (and of its set sub-messages) to its
/// schema default, so the printed text shows the effective value of every option.
void fill_defaults(pb::Message& msg) {
  const pb::Descriptor* d = msg.GetDescriptor();
  const pb::Reflection* r = msg.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) {
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        for (int k = 0; k < r->FieldSize(msg, f); ++k) fill_defaults(*r->MutableRepeatedMessage(&msg, f, k));
      }
      continue;
    }
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (r->HasField(msg, f)) fill_defaults(*r->MutableMessage(&msg, f));
      continue;
    }
    if (f->real_containing_oneof() != nullptr || r->HasField(msg, f) || !f->has_presence()) continue;
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_INT32: r->SetInt32(&msg, f, f->default_value_int32()); break;
      case pb::FieldDescriptor::CPPTYPE_INT64: r->SetInt64(&msg, f, f->default_value_int64()); break;
      case pb::FieldDescriptor::CPPTYPE_UINT32: r->SetUInt32(&msg, f, f->default_value_uint32()); break;
      case pb::FieldDescriptor::CPPTYPE_UINT64: r->SetUInt64(&msg, f, f->default_value_uint64()); break;
      case pb::FieldDescriptor::CPPTYPE_DOUBLE: r->SetDouble(&msg, f, f->default_value_double()); break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT: r->SetFloat(&msg, f, f->default_value_float()); break;
      case pb::FieldDescriptor::CPPTYPE_BOOL: r->SetBool(&msg, f, f->default_value_bool()); break;
      case pb::FieldDescriptor::CPPTYPE_ENUM: r->SetEnum(&msg, f, f->default_value_enum()); break;
      case pb::FieldDescriptor::CPPTYPE_STRING: r->SetString(&msg, f, f->default_value_string()); break;
      case pb::FieldDescriptor::CPPTYPE_MESSAGE: break;
    }
  }
}

}  // namespace

void parse_text_proto(const std::string& text, const std::string& source_name, pb::Message& msg) {
  msg.Clear();
  FirstErrorCollector errors(source_name, text);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  // Defaults kept deliberately: unknown fields and extensions are errors, a non-repeated
  // field given twice is an error.
  if (!parser.ParseFromString(text, &msg)) {
    if (errors.has_error()) errors.raise();
    throw ConfigError(source_name, "cannot parse as " + msg.GetTypeName());
  }
}

void load_text_proto(const std::string& path, pb::Message& msg) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, "cannot open file (missing or unreadable)");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "read error");
  parse_text_proto(ss.str(), path, msg);
}

std::string to_text(const pb::Message& msg, bool include_defaults) {
  std::string out;
  pb::TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  if (include_defaults) {
    std::unique_ptr<pb::Message> copy(msg.New());
    copy->CopyFrom(msg);
    fill_defaults(*copy);
    printer.PrintToString(*copy, &out);
  } else {
    printer.PrintToString(msg, &out);
  }
  return out;
}

void save_text_proto(const std::string& path, const pb::Message& msg, const std::string& header_comment) {
  OutFile out = OutFile::atomic(path);
  if (!header_comment.empty()) {
    std::istringstream lines(header_comment);
    for (std::string l; std::getline(lines, l);) out << "# " << l << "\n";
  }
  out << to_text(msg, false);
  out.commit();
}

void log_effective_config(const std::string& what, const pb::Message& msg) {
  log().info("{} (effective, {}):\n{}", what, msg.GetTypeName(), to_text(msg, true));
}

}  // namespace parallax::config
