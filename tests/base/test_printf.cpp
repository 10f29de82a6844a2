// printf_string: the one printf-to-string helper (report, plots, scenario messages).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "parallax/base/printf.hpp"

namespace parallax {
namespace {

TEST(PrintfString, FormatsLikeSnprintf) {
  EXPECT_EQ(printf_string("%.3f", 1.23456), "1.235");
  EXPECT_EQ(printf_string("%.*f", 2, 0.5), "0.50");
  EXPECT_EQ(printf_string("%.6g", 1e-7), "1e-07");
  EXPECT_EQ(printf_string("%s%lld", "-", 42LL), "-42");
  EXPECT_EQ(printf_string("%.1f", NAN), "nan");
  EXPECT_EQ(printf_string("%s", ""), "");
}

TEST(PrintfString, NeverTruncates) {
  const std::string s = printf_string("%.3f", 1e100);  // 101 digits + ".000"
  EXPECT_EQ(s.size(), 105u);
  EXPECT_EQ(s.substr(0, 2), "10");
  EXPECT_EQ(s.substr(s.size() - 4), ".000");
  EXPECT_EQ(printf_string("%s", std::string(200, 'x').c_str()), std::string(200, 'x'));
}

}  // namespace
}  // namespace parallax
