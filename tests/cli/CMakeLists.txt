# `parallax` subcommands run as processes on real files (the CLI's contract: output files,
# exit codes, error messages naming the file and row).
if(TARGET parallax_sim AND TARGET parallax_config)
  parallax_gtest(cli SOURCES test_cli_match.cpp test_cli_slam.cpp
    LINKS parallax::dataset parallax::coop parallax::sim parallax::config nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
  target_include_directories(test_cli PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop)
  target_compile_definitions(test_cli PRIVATE PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(test_cli parallax parallax-human)
endif()
