# Keyframe publish→receive latency/throughput through common/dds, between two processes on
# loopback (the benchmark re-executes itself as the echo process), plus converter costs.
parallax_benchmark(bench_dds
  SOURCES bench_dds.cpp
  LINKS parallax::dds)
target_include_directories(bench_dds PRIVATE ${PARALLAX_SOURCE_DIR}/tests/dds)
