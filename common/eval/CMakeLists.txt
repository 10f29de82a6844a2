# parallax::eval — trajectory/map/match metrics on TUM and CSV files. Pure: no DDS, no protobuf.
parallax_library(eval
  SOURCES src/csv.cpp src/stats.cpp src/trajectory.cpp src/alignment.cpp src/trajectory_metrics.cpp
          src/map_metrics.cpp src/match_metrics.cpp src/cooperation.cpp
  PUBLIC_LINKS parallax::geometry parallax::base)
# GCC 12 false -Warray-bounds (PR 106247) with AVX: inside Eigen::umeyama (src/alignment.cpp).
parallax_gcc_pr106247_workaround(src/alignment.cpp)
