parallax_gtest(dds
  SOURCES test_convert.cpp test_entities.cpp test_checked_read.cpp test_serialized.cpp
  LINKS parallax::dds parallax::test_support opencv_imgcodecs)
target_include_directories(test_dds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
