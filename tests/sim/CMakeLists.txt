parallax_gtest(sim
  SOURCES test_renderer.cpp test_trajectory.cpp test_scenario.cpp
  LINKS parallax::sim parallax::base parallax::test_support opencv_imgproc opencv_imgcodecs opencv_aruco)
