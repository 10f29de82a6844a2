#pragma once
/// Start-up check that this CPU has the instruction set the executable was compiled for
/// (PARALLAX_ISA, default x86-64-v3 = AVX2 + FMA + BMI2; docs/DEVELOPING.md "Target ISA").
/// Include it in exactly one file of an executable (its main.cpp). The check runs as a static
/// constructor of priority 101, before the executable's other static initialisers and main, and
/// is itself compiled for baseline x86-64, so on an older CPU the program prints what is missing
/// and how to rebuild, and exits with code 2 (kExitUsage), instead of dying later with SIGILL.
/// (Shared libraries such as OpenCV initialise earlier, but they are built for baseline x86-64.)
#if defined(__x86_64__) && defined(__GNUC__)
#include <unistd.h>

#include <cstring>

namespace parallax::agent::isa_detail {

[[gnu::target("arch=x86-64")]] inline void fail(const char* feature) {
  const char* parts[] = {"parallax: this CPU lacks ", feature,
                         ", which this build requires (CMake PARALLAX_ISA); rebuild with "
                         "-DPARALLAX_ISA=x86-64-v2 (docs/DEVELOPING.md, \"Target ISA\")\n"};
  for (const char* p : parts) {
    if (::write(2, p, std::strlen(p)) < 0) break;
  }
  ::_exit(2);
}

[[gnu::constructor(101), gnu::target("arch=x86-64")]] static void check_isa() {
  __builtin_cpu_init();
#if defined(__SSE4_2__)
  if (!__builtin_cpu_supports("sse4.2")) fail("SSE4.2");
#endif
#if defined(__POPCNT__)
  if (!__builtin_cpu_supports("popcnt")) fail("POPCNT");
#endif
#if defined(__AVX__)
  if (!__builtin_cpu_supports("avx")) fail("AVX");
#endif
#if defined(__AVX2__)
  if (!__builtin_cpu_supports("avx2")) fail("AVX2");
#endif
#if defined(__FMA__)
  if (!__builtin_cpu_supports("fma")) fail("FMA");
#endif
#if defined(__BMI2__)
  if (!__builtin_cpu_supports("bmi2")) fail("BMI2");
#endif
#if defined(__AVX512F__)
  if (!__builtin_cpu_supports("avx512f")) fail("AVX-512F");
#endif
}

}  // namespace parallax::agent::isa_detail
#endif
