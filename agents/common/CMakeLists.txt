# Shared by the agent processes: common CLI options, status reporting, metrics helpers.
add_library(parallax_agent STATIC src/cli.cpp src/status.cpp src/metrics.cpp src/agent_config.cpp src/initializer_service.cpp src/sources.cpp)
add_library(parallax::agent ALIAS parallax_agent)
target_include_directories(parallax_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(parallax_agent PUBLIC parallax::dds parallax::types parallax::base parallax::config
                      parallax::ekf parallax::slam parallax::coop parallax::ekf_config parallax::coop_config parallax::marker_config parallax::dataset
                      CLI11::CLI11 nlohmann_json::nlohmann_json
                      PRIVATE parallax::proto)
parallax_target_defaults(parallax_agent)
