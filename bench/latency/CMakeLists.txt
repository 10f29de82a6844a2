# Robot keyframe → landmark update latency through a real parallax-initializer process.
if(TARGET parallax_sim AND TARGET parallax_config AND TARGET parallax_launcher)
  parallax_benchmark(bench_latency SOURCES bench_latency.cpp
    LINKS parallax::coop parallax::sim parallax::config parallax::dds parallax_launcher opencv_imgproc)
  target_include_directories(bench_latency PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop ${PARALLAX_SOURCE_DIR}/agents/parallax)
  add_dependencies(bench_latency parallax-initializer)
endif()
if(TARGET parallax_sim AND TARGET parallax_config AND TARGET parallax_launcher)
  add_executable(bench_initializer_load bench_initializer_load.cpp)
  target_link_libraries(bench_initializer_load PRIVATE parallax::coop parallax::sim parallax::config parallax::dds
                        parallax_launcher CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_initializer_load PRIVATE PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}")
  target_include_directories(bench_initializer_load PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop ${PARALLAX_SOURCE_DIR}/agents/parallax)
  set_target_properties(bench_initializer_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  parallax_target_defaults(bench_initializer_load)
  add_dependencies(bench_initializer_load parallax-initializer)
endif()
