# Synthetic world: textured planar polygons, exact renderer, trajectories, scenarios.
# No DDS, no protobuf (common/config maps scenario files onto these structs).
if(NOT TARGET opencv_aruco)
  message(FATAL_ERROR "parallax::sim needs OpenCV's aruco module (opencv-contrib) to draw fiducial markers")
endif()
parallax_library(sim
  SOURCES src/world.cpp src/texture.cpp src/renderer.cpp src/trajectory.cpp src/scenario.cpp
  PUBLIC_LINKS parallax::geometry parallax::types opencv_core
  PRIVATE_LINKS parallax::base opencv_imgproc opencv_imgcodecs opencv_aruco)
