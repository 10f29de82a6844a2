# Benchmarks are built, never run by CI. Each bench/<area>/CMakeLists.txt adds its executables
# with parallax_benchmark(); results are quoted in README.md with the machine they ran on.
function(parallax_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  parallax_target_defaults(${name})
endfunction()

file(GLOB _bench_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_d ${_bench_dirs})
  if(IS_DIRECTORY ${_d} AND EXISTS ${_d}/CMakeLists.txt)
    add_subdirectory(${_d})
  endif()
endforeach()
