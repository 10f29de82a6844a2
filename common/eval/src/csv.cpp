#include "parallax/eval/csv.hpp"

#include <charconv>
#include <fstream>
#include <limits>

#include "parallax/base/errors.hpp"

namespace parallax::eval {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    std::string field = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    // Trim spaces and a trailing '\r' (files written on other systems).
    const auto b = field.find_first_not_of(" \t\r");
    const auto e = field.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : field.substr(b, e - b + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

CsvTable CsvTable::read(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "cannot open file");
  CsvTable t;
  t.path_ = path;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") != std::string::npos) break;
  }
  if (line_no == 0 || line.find_first_not_of(" \t\r") == std::string::npos) {
    throw ConfigError(path, "empty file (no header line)");
  }
  t.header_ = split(line);
  for (const auto& name : required) {
    if (!t.column(name)) throw ConfigError(path, "missing column '" + name + "' in header line");
  }
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    // Every row Parallax writes ends with a line end: a last row without one was cut off
    // (a killed writer, a full disk), even where it happens to end at a field boundary.
    if (in.eof()) {
      t.rejected_.push_back({line_no, "truncated: the file ends inside this row (no line end)"});
      continue;
    }
    auto fields = split(line);
    if (fields.size() != t.header_.size()) {
      t.rejected_.push_back({line_no, "expected " + std::to_string(t.header_.size()) + " fields, found " +
                                          std::to_string(fields.size())});
      continue;
    }
    t.rows_.push_back(std::move(fields));
    t.lines_.push_back(line_no);
  }
  return t;
}

std::optional<std::size_t> CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return i;
  }
  return std::nullopt;
}

std::optional<double> parse_double(std::string_view s) {
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long long> parse_int(std::string_view s) {
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

double RowReader::num(std::size_t col) {
  const auto v = parse_double(t_.text(r_, col));
  if (!v) {
    if (error_.empty()) error_ = "column " + t_.header()[col] + ": '" + t_.text(r_, col) + "' is not a number";
    return std::numeric_limits<double>::quiet_NaN();
  }
  return *v;
}

double RowReader::num_or_nan(const std::optional<std::size_t>& col) {
  return col ? num(*col) : std::numeric_limits<double>::quiet_NaN();
}

long long RowReader::integer(std::size_t col) {
  const auto v = parse_int(t_.text(r_, col));
  if (!v) {
    if (error_.empty()) error_ = "column " + t_.header()[col] + ": '" + t_.text(r_, col) + "' is not an integer";
    return 0;
  }
  return *v;
}

}  // namespace parallax::eval
