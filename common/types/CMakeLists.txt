parallax_library(types
  SOURCES src/keyframe.cpp
  PUBLIC_LINKS parallax::geometry opencv_core)
