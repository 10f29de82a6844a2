parallax_gtest(report SOURCES test_report.cpp test_browser.cpp run_fixture.cpp
  LINKS parallax::report parallax::eval parallax::config parallax::proto nlohmann_json::nlohmann_json
        opencv_imgcodecs opencv_imgproc)
target_compile_definitions(test_report PRIVATE
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  PARALLAX_CHROMIUM="/usr/bin/chromium")
