#pragma once
/// std::round (half away from zero), exactly, inline: with SSE4.1 (PARALLAX_ISA ≥ x86-64-v2)
/// std::trunc is one instruction and x − trunc(x) is exact, where std::round / std::lround
/// are libm calls — 10 % of the cooperative matcher's time before (README, "Per-pixel
/// overhead"). The adjustment is a select, not a branch (its outcome is random per pixel).
#include <cmath>
#include <type_traits>

namespace parallax::geometry {

template <class T>
inline T round_half_away(T x) {
  static_assert(std::is_floating_point_v<T>);
  const T t = std::trunc(x);
  const T up = std::fabs(x - t) >= T(0.5) ? T(1) : T(0);
  return t + std::copysign(up, x);
}

/// round_half_away to int, for |x| < 2^31 (std::lround, without the call).
inline int round_to_int(double x) {
  return static_cast<int>(round_half_away(x));
}

}  // namespace parallax::geometry
