# One gtest executable for parallax::coop: every test_*.cpp here. The accuracy tests on the
# synthetic world (test_accuracy_*.cpp: marker_wall, office) need parallax::sim and
# parallax::config and are left out when those libraries are not part of the build.
file(GLOB _coop_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(_coop_test_links parallax::coop parallax::test_support opencv_imgproc opencv_features2d opencv_calib3d)
set(_accuracy_tests ${_coop_tests})
list(FILTER _accuracy_tests INCLUDE REGEX "test_accuracy_.*\\.cpp$")
if(_accuracy_tests)
  if(TARGET parallax_sim AND TARGET parallax_config)
    list(APPEND _coop_test_links parallax::sim parallax::config)
  else()
    list(FILTER _coop_tests EXCLUDE REGEX "test_accuracy_.*\\.cpp$")
  endif()
endif()
parallax_gtest(coop SOURCES ${_coop_tests} LINKS ${_coop_test_links})
# GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialisers of Vec3s (in sim_pair.hpp and
# test_triangulation.cpp).
parallax_gcc_pr106247_workaround(test_accuracy_office.cpp test_accuracy_marker_wall.cpp test_triangulation.cpp)
