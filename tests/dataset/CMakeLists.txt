file(GLOB _dataset_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
parallax_gtest(dataset SOURCES ${_dataset_test_sources} LINKS parallax::dataset parallax::config parallax::test_support opencv_imgcodecs opencv_imgproc opencv_videoio)
