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
# Both programs generate the same samples from the same seeds (tests/dds/sample_data.hpp) and
# compare them bit for bit. With FMA (x86-64-v3) GCC's default -ffp-contract=fast fuses
# multiply-adds per translation unit, so the "same" inline generator can round differently in
# the two programs (seen: 3 of 200 human keyframes' covariances). Strict IEEE evaluation here.
target_compile_options(dds_test_publisher PRIVATE -ffp-contract=off)
target_compile_options(test_integration_dds PRIVATE -ffp-contract=off)
