#pragma once
/// Output files whose every write, flush, close and rename is checked: a failure throws
/// IoError ("<file>: <strerror(errno)>", e.g. "map.csv: No space left on device"), which
/// the mains turn into exit code 1. Two modes:
///
///  * atomic — whole-file results (metrics.json, map.csv, report.json, run.json, TUM
///    trajectories, text protos...). Written to "<name>.tmp" in the same folder and renamed
///    over <name> by commit(), so a reader (or a kill, or a full disk) sees either the
///    previous complete version or the new one, never a part. Destroyed without commit()
///    (an exception on the way), the .tmp is removed and <name> is left as it was.
///  * streaming — per-row logs that must survive a kill (frames.csv, matches.csv...). Written
///    under the final name; flush() hands the rows buffered so far to the kernel, so after a
///    SIGKILL the file holds every row flushed before it, whole (rows are only written up to
///    their line end). The destructor flushes what is buffered, ignoring errors; commit()
///    flushes and closes, checked.
///
/// Text is buffered in memory and written with write(2) at flush() (and whenever 64 KiB are
/// buffered), so a row costs no system call of its own.
#include <concepts>
#include <filesystem>
#include <string>
#include <string_view>

#include <spdlog/fmt/fmt.h>

#include "parallax/base/errors.hpp"

namespace parallax {

class OutFile {
 public:
  enum class Mode { kAtomic, kStreaming };

  /// Opens (creates or truncates) the file; throws IoError if it cannot.
  OutFile(std::filesystem::path path, Mode mode);
  static OutFile atomic(std::filesystem::path path) { return OutFile(std::move(path), Mode::kAtomic); }
  static OutFile streaming(std::filesystem::path path) { return OutFile(std::move(path), Mode::kStreaming); }
  OutFile() = default;  ///< not open
  ~OutFile();
  OutFile(OutFile&& other) noexcept;
  OutFile& operator=(OutFile&& other) noexcept;
  OutFile(const OutFile&) = delete;
  OutFile& operator=(const OutFile&) = delete;

  bool is_open() const { return fd_ >= 0; }
  /// The final name (what error messages name).
  const std::filesystem::path& path() const { return path_; }

  void write(std::string_view text);
  OutFile& operator<<(std::string_view text) {
    write(text);
    return *this;
  }
  OutFile& operator<<(const char* text) { return *this << std::string_view(text); }
  OutFile& operator<<(const std::string& text) { return *this << std::string_view(text); }
  OutFile& operator<<(char c) { return *this << std::string_view(&c, 1); }
  /// Integers in decimal. (Floating point has no operator: say how many digits with print().)
  template <std::integral T>
  requires(!std::same_as<T, char> && !std::same_as<T, bool>) OutFile& operator<<(T v) {
    fmt::format_to(std::back_inserter(buf_), "{}", v);
    maybe_flush();
    return *this;
  }
  /// fmt-formatted text.
  template <class... Args>
  void print(fmt::format_string<Args...> format, Args&&... args) {
    fmt::format_to(std::back_inserter(buf_), format, std::forward<Args>(args)...);
    maybe_flush();
  }

  /// Writes everything buffered. Throws IoError.
  void flush();
  /// Flushes and closes; atomic mode then renames the temp file over the final name.
  /// Throws IoError (the temp file is removed; the final name keeps its previous content).
  void commit();

 private:
  void maybe_flush();
  void write_out(std::size_t n);  ///< the first n buffered bytes
  void discard() noexcept;        ///< close without committing (atomic: remove the temp file)
  void release() noexcept;        ///< what the destructor does (streaming: flush, ignoring errors)

  std::filesystem::path path_;  ///< the final name
  std::filesystem::path tmp_;   ///< atomic mode: the name written
  Mode mode_ = Mode::kAtomic;
  int fd_ = -1;
  std::string buf_;
};

/// Writes `content` as `path` atomically (OutFile::atomic + commit). Throws IoError.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

}  // namespace parallax
