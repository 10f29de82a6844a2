# test_slam: MonoSlam on the shared synthetic sequence (rendered once per test process from
# deploy/scenarios/office.pbtxt through parallax::config), the keyframe selection, the
# cooperative fusion and its probation, the landmark ledger and the run-folder writers.
file(GLOB _slam_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(_links parallax::slam parallax::coop parallax::sim parallax::eval parallax::vision parallax::test_support opencv_imgproc)
if(TARGET parallax_config)
  list(APPEND _links parallax::config)
endif()
parallax_gtest(slam SOURCES ${_slam_tests} synthetic_sequence.cpp LINKS ${_links})
if(TARGET parallax_config)
  target_compile_definitions(test_slam PRIVATE PARALLAX_EKF_TEST_HAVE_CONFIG=1)
endif()
