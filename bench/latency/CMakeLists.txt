# Robot keyframe → landmark update latency through a real parallax-initializer process.
if(TARGET parallax_sim AND TARGET parallax_config AND TARGET parallax_launcher)
  parallax_benchmark(bench_latency SOURCES bench_latency.cpp
    LINKS parallax::coop parallax::sim parallax::config parallax::dds parallax_launcher opencv_imgproc)
  target_include_directories(bench_latency PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop ${PARALLAX_SOURCE_DIR}/agents/parallax)
  add_dependencies(bench_latency parallax-initializer)
endif()
