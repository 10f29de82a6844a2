# Two-process loopback test: a separate publisher process (dds_test_publisher) and the
# receiving gtest process, on a domain id private to the test process.
parallax_executable(dds_test_publisher
  SOURCES publisher.cpp
  LINKS parallax::dds CLI11::CLI11)
target_include_directories(dds_test_publisher PRIVATE ${PARALLAX_SOURCE_DIR}/tests/dds)
set_target_properties(dds_test_publisher PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

parallax_gtest(integration_dds
  SOURCES test_two_process.cpp
  LINKS parallax::dds)
target_include_directories(test_integration_dds PRIVATE ${PARALLAX_SOURCE_DIR}/tests/dds)
target_compile_definitions(test_integration_dds PRIVATE
  PARALLAX_DDS_TEST_PUBLISHER="$<TARGET_FILE:dds_test_publisher>")
add_dependencies(test_integration_dds dds_test_publisher)
