# libFuzzer targets (docs/DEVELOPING.md, "Fuzzing"): configure with the `fuzz` preset
# (clang++-14, -fsanitize=fuzzer,address,undefined), build the `fuzzers` target, run with
# deploy/fuzz.sh. Seed corpora: fuzz/corpus/<target>/, dictionaries: fuzz/dict/<target>.dict.
# No target creates a DDS participant; each links only the libraries its parser needs.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PARALLAX_BUILD_FUZZERS needs clang (libFuzzer): use the `fuzz` preset (clang++-14)")
endif()

add_custom_target(fuzzers)

# parallax_fuzzer(<name> SOURCES ... LINKS ...): build/fuzz/fuzz/<name>, part of `fuzzers`.
function(parallax_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  parallax_target_defaults(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(fuzzers ${name})
endfunction()

parallax_fuzzer(fuzz_dds_convert SOURCES fuzz_dds_convert.cpp LINKS parallax::dds)
parallax_fuzzer(fuzz_scenario SOURCES fuzz_scenario.cpp LINKS parallax::config parallax::base)
parallax_fuzzer(fuzz_camera_file SOURCES fuzz_camera_file.cpp LINKS parallax::config parallax::base)
parallax_fuzzer(fuzz_agent_config SOURCES fuzz_agent_config.cpp LINKS parallax::agent parallax::base)
parallax_fuzzer(fuzz_coop_config SOURCES fuzz_coop_config.cpp
  LINKS parallax::coop_config parallax::ekf_config parallax::base)
parallax_fuzzer(fuzz_features_csv SOURCES fuzz_features_csv.cpp LINKS parallax::dataset parallax::types parallax::base)
parallax_fuzzer(fuzz_tum SOURCES fuzz_tum.cpp LINKS parallax::dataset parallax::base opencv_imgcodecs)
parallax_fuzzer(fuzz_euroc SOURCES fuzz_euroc.cpp LINKS parallax::dataset parallax::base opencv_imgcodecs)
parallax_fuzzer(fuzz_bag SOURCES fuzz_bag.cpp LINKS parallax::bag parallax::base)
parallax_fuzzer(fuzz_image_decode SOURCES fuzz_image_decode.cpp
  LINKS parallax::dataset parallax::dds parallax::base opencv_imgcodecs)

# Writes the generated seeds (tools/make_seeds.cpp; not run by deploy/fuzz.sh: the corpus is
# kept in the repository).
add_executable(make_seeds tools/make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE parallax::dds parallax::coop_config parallax::ekf_config opencv_core opencv_imgcodecs)
target_include_directories(make_seeds PRIVATE ${PARALLAX_SOURCE_DIR}/tests/dds ${CMAKE_CURRENT_SOURCE_DIR})
parallax_target_defaults(make_seeds)
