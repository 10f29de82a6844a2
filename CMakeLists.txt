cmake_minimum_required(VERSION 3.22)
project(parallax VERSION 0.1.0 LANGUAGES C CXX)

# Parallax: cooperative monocular SLAM over Cyclone DDS.
# Three tiers: common/<lib> (pure libraries; algorithm targets never link CycloneDDS::ddsc
# nor protobuf), agents/<agent> (one node class per process + thin main), idl/ (schemas).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PARALLAX_BUILD_TESTS "Build the gtest suites and integration tests" ON)
option(PARALLAX_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
# libFuzzer targets in fuzz/ (clang only; the `fuzz` preset): Parallax's own code is then
# compiled with -fsanitize=fuzzer-no-link for coverage (docs/DEVELOPING.md, "Fuzzing").
option(PARALLAX_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
# ISA level passed as -march= to Parallax's own targets (never 'native': the binaries must run on
# any machine of the level). x86-64-v3 = AVX2 + FMA (+ BMI2, POPCNT): Eigen's GEMM kernels run
# ~2× faster than with SSE only, which the EKF update needs (README, "EKF per-frame cost").
# This VM and CI have it. For an older CPU (SSE4.2/POPCNT only), configure with
# -DPARALLAX_ISA=x86-64-v2; the executables check at start-up and say so (agents/common
# isa_check.hpp), tests and benchmarks die with SIGILL (docs/DEVELOPING.md, "Target ISA").
set(PARALLAX_ISA "x86-64-v3" CACHE STRING "ISA level passed as -march= (x86-64-v3: AVX2+FMA; x86-64-v2 for older CPUs; never 'native')")
set(PARALLAX_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined")

include(cmake/ParallaxTarget.cmake)

find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d calib3d)
find_package(Protobuf CONFIG QUIET)
if(NOT Protobuf_FOUND)
  find_package(Protobuf MODULE REQUIRED)   # Debian 12 ships no protobuf CMake config
endif()
find_package(CycloneDDS CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(yaml-cpp CONFIG REQUIRED)   # EuRoC sensor.yaml (parallax::dataset)
find_package(SQLite3 REQUIRED)           # recordings (parallax::bag)
find_package(Threads REQUIRED)

# Absolute paths handed to code and tests (never the working directory).
set(PARALLAX_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(PARALLAX_DEFAULT_DDS_CONFIG ${CMAKE_CURRENT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(agents)

if(PARALLAX_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(PARALLAX_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
if(PARALLAX_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
