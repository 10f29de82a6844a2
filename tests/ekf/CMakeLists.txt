# test_ekf: every test_*.cpp in this folder.
file(GLOB _ekf_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(_ekf_test_links parallax::ekf parallax::test_support opencv_imgproc)
foreach(lib sim config dataset eval)
  if(TARGET parallax_${lib})
    list(APPEND _ekf_test_links parallax::${lib})
  endif()
endforeach()
parallax_gtest(ekf SOURCES ${_ekf_tests} LINKS ${_ekf_test_links})
