parallax_gtest(dds
  SOURCES test_convert.cpp test_entities.cpp
  LINKS parallax::dds opencv_imgcodecs)
target_include_directories(test_dds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
