# test_ekf: every test_*.cpp in this folder, plus the shared synthetic sequence (rendered once
# per test process from deploy/scenarios/office.pbtxt through parallax::config).
file(GLOB _ekf_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(_links parallax::ekf parallax::sim parallax::eval parallax::vision parallax::test_support opencv_imgproc)
if(TARGET parallax_config)
  list(APPEND _links parallax::config)
endif()
parallax_gtest(ekf SOURCES ${_ekf_tests} synthetic_sequence.cpp LINKS ${_links})
if(TARGET parallax_config)
  target_compile_definitions(test_ekf PRIVATE PARALLAX_EKF_TEST_HAVE_CONFIG=1)
endif()
# GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialisers of Vec3s (test_models.cpp).
parallax_gcc_pr106247_workaround(test_models.cpp)
