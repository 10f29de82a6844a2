# tests/<lib>/: one gtest executable per library; tests/integration/: multi-process tests.
add_library(parallax_test_support INTERFACE)
add_library(parallax::test_support ALIAS parallax_test_support)
target_include_directories(parallax_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(parallax_test_support INTERFACE Eigen3::Eigen GTest::gtest)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test_output)

file(GLOB _test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_d ${_test_dirs})
  if(IS_DIRECTORY ${_d} AND EXISTS ${_d}/CMakeLists.txt)
    add_subdirectory(${_d})
  endif()
endforeach()

# The .clang-format written down is the one in force: every C++ file is formatted by it.
add_test(NAME Style.ClangFormat COMMAND ${CMAKE_SOURCE_DIR}/deploy/check_format.sh)
