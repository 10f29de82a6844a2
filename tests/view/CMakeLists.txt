# The live viewer: its core (team state, JSON, decimated paths, the web server with real
# sockets) and, with real processes on loopback DDS (domains 220–229), parallax-view and
# `parallax run --view` watched by a real headless Chromium.
find_package(Boost 1.74 REQUIRED)
parallax_gtest(view SOURCES test_team_state.cpp test_web_server.cpp test_live_view.cpp ws_client.cpp
  LINKS parallax::view parallax::dds parallax_launcher Boost::boost nlohmann_json::nlohmann_json opencv_imgcodecs
        opencv_core)
target_compile_definitions(test_view PRIVATE
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  PARALLAX_CHROMIUM="/usr/bin/chromium")
add_dependencies(test_view parallax parallax-view parallax-robot parallax-human parallax-initializer)
