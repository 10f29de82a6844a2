# The `parallax` CLI. Each subcommand lives in cmd_<name>.cpp and registers itself.
# The launcher's machinery (process group, progress display, launch plan) is a library so
# that tests/launcher can test it directly.
add_library(parallax_launcher STATIC process_group.cpp progress.cpp launch.cpp evaluate.cpp)
target_include_directories(parallax_launcher PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(parallax_launcher PUBLIC parallax::config parallax::base parallax::dds nlohmann_json::nlohmann_json
                      PRIVATE parallax::report)
parallax_target_defaults(parallax_launcher)

file(GLOB _cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
set(_links CLI11::CLI11 parallax::base parallax_launcher parallax::geometry parallax::types parallax::sim
    parallax::config parallax::ekf_config parallax::coop_config parallax::marker_config parallax::dataset parallax::vision parallax::ekf parallax::slam
    parallax::coop parallax::eval parallax::dds
    parallax::report parallax::bag parallax::proto)
parallax_executable(parallax SOURCES main.cpp recording.cpp ${_cmd_sources} LINKS ${_links})
# header-only start-up ISA check (parallax/agent/isa_check.hpp); the CLI does not link parallax::agent
target_include_directories(parallax PRIVATE ${PARALLAX_SOURCE_DIR}/agents/common/include)
target_compile_definitions(parallax PRIVATE
  PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}"
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
