# Settings applied to Parallax's own targets only (never to third-party code).
function(parallax_target_defaults tgt)
  target_compile_features(${tgt} PUBLIC cxx_std_20)
  get_target_property(_type ${tgt} TYPE)
  if(_type STREQUAL "INTERFACE_LIBRARY")
    return()
  endif()
  target_compile_options(${tgt} PRIVATE -Wall -Wextra -Werror -Wno-deprecated-declarations)
  if(PARALLAX_ISA)
    target_compile_options(${tgt} PRIVATE -march=${PARALLAX_ISA})
  endif()
  target_compile_definitions(${tgt} PRIVATE $<$<CONFIG:Debug>:EIGEN_INITIALIZE_MATRICES_BY_NAN>)
  if(PARALLAX_SANITIZE)
    # (UBSan reports end the process only with UBSAN_OPTIONS=halt_on_error=1, as deploy/test.sh
    # and deploy/fuzz.sh set it.)
    target_compile_options(${tgt} PRIVATE -fsanitize=${PARALLAX_SANITIZE} -fno-omit-frame-pointer)
    target_link_options(${tgt} PRIVATE -fsanitize=${PARALLAX_SANITIZE})
    # GCC 12's -Wmaybe-uninitialized is not reliable under the sanitizers' instrumentation (a
    # false positive inside std::regex's own headers); the release build keeps the warning.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${tgt} PRIVATE -Wno-maybe-uninitialized)
    endif()
  endif()
  if(PARALLAX_BUILD_FUZZERS)
    target_compile_options(${tgt} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# parallax_library(<name> SOURCES ... [PUBLIC_LINKS ...] [PRIVATE_LINKS ...])
# Creates parallax_<name> with ALIAS parallax::<name>, headers in common/<name>/include.
function(parallax_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LINKS;PRIVATE_LINKS" ${ARGN})
  add_library(parallax_${name} STATIC ${ARG_SOURCES})
  add_library(parallax::${name} ALIAS parallax_${name})
  target_include_directories(parallax_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(parallax_${name} PUBLIC ${ARG_PUBLIC_LINKS} PRIVATE ${ARG_PRIVATE_LINKS})
  set_target_properties(parallax_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  parallax_target_defaults(parallax_${name})
endfunction()

# parallax_gtest(<name> SOURCES ... LINKS ...): one gtest executable per library.
function(parallax_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(test_${name} ${ARG_SOURCES})
  target_link_libraries(test_${name} PRIVATE ${ARG_LINKS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(test_${name} PRIVATE
    PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}"
    PARALLAX_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test_output")
  parallax_target_defaults(test_${name})
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# parallax_executable(<name> SOURCES ... LINKS ...)
function(parallax_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  parallax_target_defaults(${name})
endfunction()

# parallax_gcc_pr106247_workaround(<source> ...): GCC ≥ 12 with AVX (-march=x86-64-v3 and up)
# reports a false -Warray-bounds inside Eigen's packet loads for small fixed-size vectors
# (e.g. comma initialisers `v << vec3, a, b`; GCC PR 106247, Eigen issue 2506), an error with
# -Werror. For the listed sources of the calling directory only, and only with such a compiler
# and ISA, -Warray-bounds is turned off; every other warning (and every other file) is unchanged.
function(parallax_gcc_pr106247_workaround)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU" OR CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12)
    return()
  endif()
  if(NOT PARALLAX_ISA OR PARALLAX_ISA MATCHES "^x86-64(-v2)?$")
    return()
  endif()
  set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
endfunction()
