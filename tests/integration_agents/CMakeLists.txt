# Integration tests: real agent processes over loopback DDS (each test: its own domain id).
parallax_executable(inject_keyframe SOURCES inject_keyframe.cpp LINKS parallax::dds CLI11::CLI11)
target_include_directories(inject_keyframe PRIVATE ${PARALLAX_SOURCE_DIR}/tests/support)
parallax_executable(inject_human SOURCES inject_human.cpp LINKS parallax::dds CLI11::CLI11 opencv_core)
add_executable(test_agents_integration test_agents_integration.cpp test_cooperation_targets.cpp test_sockets.cpp test_recording.cpp)
target_link_libraries(test_agents_integration PRIVATE parallax_launcher parallax::eval parallax::bag nlohmann_json::nlohmann_json opencv_imgcodecs
                      GTest::gtest GTest::gtest_main)
target_compile_definitions(test_agents_integration PRIVATE
  PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}"
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  PARALLAX_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test_output")
parallax_target_defaults(test_agents_integration)
add_dependencies(test_agents_integration parallax parallax-robot parallax-human parallax-initializer inject_keyframe inject_human)
gtest_discover_tests(test_agents_integration DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS integration)
