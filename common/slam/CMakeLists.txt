# parallax::slam — monocular SLAM around the EKF: active search of the features' patches,
# 1-point RANSAC, map management, the cooperative fusion with its probation (MonoSlam); the
# keyframe a robot sends; the landmark ledger and the run-folder writers (SlamRecorder).
file(GLOB _slam_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
parallax_library(slam
  SOURCES ${_slam_sources}
  PUBLIC_LINKS parallax::ekf parallax::vision parallax::geometry parallax::types parallax::base opencv_core
  PRIVATE_LINKS opencv_imgproc nlohmann_json::nlohmann_json)
