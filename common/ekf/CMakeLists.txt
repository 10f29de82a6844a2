# parallax::ekf — the inverse-depth monocular EKF (Civera/Davison/Montiel) with 1-point RANSAC,
# its cooperative-update and keyframe APIs, and the run-folder writers (SlamRecorder).
file(GLOB _ekf_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
parallax_library(ekf
  SOURCES ${_ekf_sources}
  PUBLIC_LINKS parallax::geometry parallax::types parallax::vision parallax::base opencv_core
  PRIVATE_LINKS opencv_imgproc nlohmann_json::nlohmann_json)
