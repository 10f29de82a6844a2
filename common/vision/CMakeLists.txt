# parallax::vision — image-side building blocks: steered BRIEF (brief.cpp), and the EKF's
# corner detection / patch prediction (corners.cpp, patch.cpp), a camera's pose from ArUco
# markers (marker_pose.cpp). Every src/*.cpp is compiled.
file(GLOB _vision_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
parallax_library(vision
  SOURCES ${_vision_sources}
  PUBLIC_LINKS parallax::geometry parallax::types opencv_core opencv_imgproc
  PRIVATE_LINKS opencv_aruco opencv_calib3d)
