# parallax::view — the live viewer's core, without DDS: the team's state as the viewer
# holds it and its JSON for the page (docs/viewer.md), and the HTTP + WebSocket server
# (Boost.Beast) that serves the page and streams that JSON. agents/view owns the DDS side.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
parallax_library(view
  SOURCES src/team_state.cpp src/web_server.cpp
  PUBLIC_LINKS parallax::types parallax::base nlohmann_json::nlohmann_json
  PRIVATE_LINKS Boost::boost Threads::Threads)
