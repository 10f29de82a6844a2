# parallax::dataset — frame sources (TUM RGB-D and EuRoC folders, the synthetic world, cv::VideoCapture)
# and the TUM dataset writer. No protobuf header in its public API: the camera file is read
# through parallax::config's protobuf-free camera_file.hpp.
file(GLOB _dataset_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_dataset_links parallax::base parallax::geometry parallax::types parallax::config opencv_core opencv_imgcodecs opencv_imgproc opencv_videoio)
if(TARGET parallax_sim)
  list(APPEND _dataset_links parallax::sim)
endif()
parallax_library(dataset
  SOURCES ${_dataset_sources}
  PUBLIC_LINKS ${_dataset_links}
  PRIVATE_LINKS yaml-cpp)
# GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialiser of a Vec3 (features_csv.cpp).
parallax_gcc_pr106247_workaround(src/features_csv.cpp)
