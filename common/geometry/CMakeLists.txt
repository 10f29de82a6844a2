parallax_library(geometry
  SOURCES src/so3.cpp src/se3.cpp src/camera.cpp
  PUBLIC_LINKS Eigen3::Eigen)
