# parallax::report — the run report (report.json through protobuf's JSON mapping, report.html
# with inline SVG plots). Reads camera files through parallax::config.
parallax_library(report
  SOURCES src/report.cpp src/run_loader.cpp src/html.cpp src/svg_plot.cpp
  PUBLIC_LINKS parallax::eval
  PRIVATE_LINKS parallax::proto parallax::config nlohmann_json::nlohmann_json protobuf::libprotobuf)
