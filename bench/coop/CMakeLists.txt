# Cooperative initializer pipeline vs ORB + brute force on the same synthetic pair.
if(TARGET parallax_sim AND TARGET parallax_config)
  parallax_benchmark(bench_coop SOURCES bench_coop.cpp
    LINKS parallax::coop parallax::sim parallax::config opencv_features2d opencv_imgproc)
  target_include_directories(bench_coop PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop)
  # GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialisers of Vec3s in
  # tests/coop/sim_pair.hpp.
  parallax_gcc_pr106247_workaround(bench_coop.cpp)
endif()
# The scorers' comparison table (docs/matching.md): every scorer and verification on the same
# synthetic and real pairs.
if(TARGET parallax_sim AND TARGET parallax_config)
  parallax_benchmark(bench_scorers SOURCES bench_scorers.cpp
    LINKS parallax::coop parallax::sim parallax::config opencv_calib3d opencv_imgcodecs opencv_imgproc)
  target_include_directories(bench_scorers PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop)
  parallax_gcc_pr106247_workaround(bench_scorers.cpp)
endif()
