// Recordings (common/bag/src/bag.cpp): every input is opened as a recording file and read
// through; anything that is not a whole recording must be a ConfigError. Seeds are small
// recordings (fuzz/corpus/bag/).
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"

#include "parallax/bag/bag.hpp"
#include "parallax/base/errors.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  parallax::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const fs::path file = parallax::fuzz::scratch_dir("bag") / "input.db3";
  for (const char* ext : {"-wal", "-shm"}) fs::remove(file.string() + ext);
  parallax::fuzz::write_file(file, parallax::fuzz::as_text(data, size));
  try {
    const parallax::bag::Reader r(file);
    std::int64_t n = 0;
    r.for_each([&](const parallax::bag::Message& m) {
      n += static_cast<std::int64_t>(m.data.size() > 0);
      return true;
    });
    (void)r.message_count();
  } catch (const parallax::ConfigError&) {
  }
  return 0;
}
