# One gtest executable for parallax::vision: every test_*.cpp in this folder.
file(GLOB _vision_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
parallax_gtest(vision SOURCES ${_vision_tests} LINKS parallax::vision parallax::test_support opencv_imgproc opencv_aruco)
