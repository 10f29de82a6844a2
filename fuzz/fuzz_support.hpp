#pragma once
/// Shared by the fuzz targets: a private scratch folder (for loaders that take a path) and
/// quiet logging. Header-only; every target is its own executable.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "parallax/base/log.hpp"

namespace parallax::fuzz {

/// $TMPDIR/parallax_fuzz_<target>_<pid>, created on first use and removed at exit.
inline const std::filesystem::path& scratch_dir(const char* target) {
  struct Dir {
    std::filesystem::path path;
    explicit Dir(const char* t)
        : path(std::filesystem::temp_directory_path() /
               ("parallax_fuzz_" + std::string(t) + "_" + std::to_string(::getpid()))) {
      std::filesystem::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir dir(target);
  return dir.path;
}

inline void write_file(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) __builtin_trap();  // the scratch folder is ours: a failed write is a harness bug
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// Logging off (the loaders warn through parallax::log()).
inline void quiet() {
  init_logging("off");
}

}  // namespace parallax::fuzz
