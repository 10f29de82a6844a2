#pragma once
// One source of truth for configuration: a converter fills a message from a default-constructed
// options struct, and every field of that message must then hold its schema default. A default
// changed on one side only (the .proto or the C++ struct) fails the test, naming the field.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

namespace parallax::test {

/// The value of a singular scalar or enum field as text (its default when unset).
inline std::string field_text(const google::protobuf::Message& m, const google::protobuf::FieldDescriptor* f) {
  namespace pb = google::protobuf;
  const pb::Reflection* r = m.GetReflection();
  std::ostringstream s;
  s.precision(17);
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: s << r->GetInt32(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_INT64: s << r->GetInt64(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_UINT32: s << r->GetUInt32(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_UINT64: s << r->GetUInt64(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: s << r->GetDouble(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_FLOAT: s << r->GetFloat(m, f); break;
    case pb::FieldDescriptor::CPPTYPE_BOOL: s << (r->GetBool(m, f) ? "true" : "false"); break;
    case pb::FieldDescriptor::CPPTYPE_ENUM: s << r->GetEnum(m, f)->name(); break;
    case pb::FieldDescriptor::CPPTYPE_STRING: s << '"' << r->GetString(m, f) << '"'; break;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: s << "{...}"; break;
  }
  return s.str();
}

/// "<field>: <problem>" for each field with a schema default ([default = ...]) in
/// `from_struct` (a message a converter filled from a default-constructed struct) that holds
/// another value, recursing into sub-messages. With `require_written`, such a field must also
/// be written by the converter (so that a field it forgets is not passed over). Fields
/// without a schema default (required values, paths, "unset: derived") and repeated fields
/// are skipped. Doubles compare to a relative 1e-12 (unit conversions: degrees ↔ radians).
inline std::vector<std::string> default_mismatches(const google::protobuf::Message& from_struct,
                                                   const std::string& prefix = "", bool require_written = true) {
  namespace pb = google::protobuf;
  std::vector<std::string> out;
  const std::unique_ptr<pb::Message> schema(from_struct.New());  // every field at its default
  const pb::Descriptor* d = from_struct.GetDescriptor();
  const pb::Reflection* r = from_struct.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    const std::string name = prefix + f->name();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      const auto sub = default_mismatches(r->GetMessage(from_struct, f), name + ".", require_written);
      out.insert(out.end(), sub.begin(), sub.end());
      continue;
    }
    if (!f->has_default_value()) continue;
    const std::string want = field_text(*schema, f);
    if (!r->HasField(from_struct, f)) {
      if (require_written) out.push_back(name + ": not written by the converter (schema default " + want + ")");
      continue;
    }
    bool same = field_text(from_struct, f) == want;
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_DOUBLE) {
      const double a = r->GetDouble(from_struct, f), b = f->default_value_double();
      same = a == b || std::abs(a - b) <= 1e-12 * std::max(std::abs(a), std::abs(b));
    }
    if (!same) {
      out.push_back(name + ": the C++ default is " + field_text(from_struct, f) + ", the schema default " + want);
    }
  }
  return out;
}

}  // namespace parallax::test
