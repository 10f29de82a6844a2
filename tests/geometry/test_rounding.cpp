// round_half_away / round_to_int are std::round / std::lround without the libm call: they must
// agree exactly, at halves, on both sides of them and for negative values.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "parallax/geometry/rounding.hpp"

using parallax::geometry::round_half_away;
using parallax::geometry::round_to_int;

TEST(Rounding, EqualsStdRoundEverywhere) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5000.0, 5000.0);
  int checked = 0;
  auto check = [&](double x) {
    ASSERT_EQ(round_half_away(x), std::round(x)) << x;
    ASSERT_EQ(round_to_int(x), std::lround(x)) << x;
    const float f = static_cast<float>(x);
    ASSERT_EQ(round_half_away(f), std::round(f)) << f;
    ++checked;
  };
  for (int k = -300; k <= 300; ++k) {
    const double h = k + 0.5;
    for (double x : {h, std::nextafter(h, -1e9), std::nextafter(h, 1e9), static_cast<double>(k), -0.0}) check(x);
    const float hf = static_cast<float>(h);
    ASSERT_EQ(round_half_away(std::nextafter(hf, -1e9f)), std::round(std::nextafter(hf, -1e9f)));
    ASSERT_EQ(round_half_away(std::nextafter(hf, 1e9f)), std::round(std::nextafter(hf, 1e9f)));
  }
  for (int i = 0; i < 100000; ++i) check(u(rng));
  EXPECT_EQ(checked, 601 * 5 + 100000);
  EXPECT_EQ(round_half_away(2.5), 3.0);
  EXPECT_EQ(round_half_away(-2.5), -3.0);
  EXPECT_EQ(round_half_away(0.49999999999999994), 0.0);  // where floor(x + 0.5) gives 1
}
