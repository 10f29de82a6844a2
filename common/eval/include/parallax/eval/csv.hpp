#pragma once
/// Minimal tolerant CSV reader for Parallax's output files (docs/run_folder.md): one header
/// line of column names, comma-separated values, no quoting (none of our files need it).
///
/// Missing file or missing required column → ConfigError naming the file (and column).
/// A row with the wrong number of fields, or a last row without a line end (the file was cut
/// off there, even at a field boundary: every row Parallax writes ends with one), is rejected
/// with a reason and its line number, and the rest of the file is still read.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::eval {

/// A rejected input row: 1-based line number in its file and why.
struct RowProblem {
  std::size_t line = 0;
  std::string reason;
};

class CsvTable {
 public:
  /// Reads `path`; every name in `required` must be a column.
  static CsvTable read(const std::string& path, const std::vector<std::string>& required);

  const std::string& path() const { return path_; }
  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_.size(); }
  /// 1-based line number of row r in the file.
  std::size_t line(std::size_t r) const { return lines_[r]; }
  /// Column index, or nullopt when the optional column is absent.
  std::optional<std::size_t> column(std::string_view name) const;
  const std::string& text(std::size_t r, std::size_t c) const { return rows_[r][c]; }
  /// Rows with a wrong field count, already removed from rows().
  const std::vector<RowProblem>& rejected() const { return rejected_; }

 private:
  std::string path_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<std::size_t> lines_;
  std::vector<RowProblem> rejected_;
};

/// Parses a decimal number ("nan", "inf", exponents accepted); nullopt if the field is not one.
std::optional<double> parse_double(std::string_view s);
/// Parses an integer; nullopt if not one.
std::optional<long long> parse_int(std::string_view s);

/// Typed row access with per-row error collection: each getter records the first bad field.
class RowReader {
 public:
  RowReader(const CsvTable& table, std::size_t row) : t_(table), r_(row) {}
  /// Number in a required column (nan allowed).
  double num(std::size_t col);
  /// Number in an optional column; nan when the column is absent.
  double num_or_nan(const std::optional<std::size_t>& col);
  long long integer(std::size_t col);
  const std::string& str(std::size_t col) const { return t_.text(r_, col); }
  bool ok() const { return error_.empty(); }
  /// "column <name>: '<text>' is not a number" for the first bad field.
  const std::string& error() const { return error_; }

 private:
  const CsvTable& t_;
  std::size_t r_;
  std::string error_;
};

}  // namespace parallax::eval
