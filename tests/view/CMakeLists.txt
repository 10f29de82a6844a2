# The live viewer's core: team state, JSON, decimated paths, the web server with real sockets.
find_package(Boost 1.74 REQUIRED)
parallax_gtest(view SOURCES test_team_state.cpp test_web_server.cpp ws_client.cpp
  LINKS parallax::view Boost::boost nlohmann_json::nlohmann_json)
