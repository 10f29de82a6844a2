# The `parallax` CLI. Each subcommand lives in cmd_<name>.cpp and registers itself.
file(GLOB _cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
set(_links CLI11::CLI11 parallax::base)
foreach(lib geometry types sim config dataset vision ekf coop eval dds report proto)
  if(TARGET parallax_${lib})
    list(APPEND _links parallax::${lib})
  endif()
endforeach()
parallax_executable(parallax SOURCES main.cpp ${_cmd_sources} LINKS ${_links})
target_compile_definitions(parallax PRIVATE
  PARALLAX_SOURCE_DIR="${PARALLAX_SOURCE_DIR}"
  PARALLAX_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
