#pragma once
// Helpers for the config tests: temp files under PARALLAX_TEST_OUTPUT_DIR.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace parallax::test {

/// A fresh folder PARALLAX_TEST_OUTPUT_DIR/<suite>/<test>.
inline std::filesystem::path fresh_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path d =
      std::filesystem::path(PARALLAX_TEST_OUTPUT_DIR) / "config" / info->test_suite_name() / info->name();
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::string write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

/// Runs fn, expects it to throw E, returns what().
template <class E, class Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an exception";
  return "";
}

}  // namespace parallax::test
