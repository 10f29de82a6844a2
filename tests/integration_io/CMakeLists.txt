# Output files under failure: real agent and CLI processes writing to a full filesystem (a
# small tmpfs; root only, skipped otherwise) and agents SIGKILLed mid-run. Each test its own
# DDS domain (50-59) and its own folder.
add_executable(test_io_integration test_io_integration.cpp)
target_link_libraries(test_io_integration PRIVATE parallax_launcher parallax::eval parallax::test_support
                      nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(test_io_integration PRIVATE
  PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}"
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  PARALLAX_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test_output")
parallax_target_defaults(test_io_integration)
add_dependencies(test_io_integration parallax parallax-robot parallax-human parallax-initializer)
gtest_discover_tests(test_io_integration DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS integration)
