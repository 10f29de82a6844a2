# test_ekf: the filter itself (models' Jacobians, StateHelper against the sequential form,
# the second-view measurement and its removal).
file(GLOB _ekf_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
parallax_gtest(ekf SOURCES ${_ekf_tests} LINKS parallax::ekf parallax::test_support)
# GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialisers of Vec3s (test_models.cpp).
parallax_gcc_pr106247_workaround(test_models.cpp)
