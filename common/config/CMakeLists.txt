# parallax::config — protobuf text files (idl/*.proto) → typed domain structs, with
# validation. The only algorithm-side library that includes protobuf headers (besides dds
# and report). Each engineer adds their own src/<area>_config.cpp here; the glob picks it up.
file(GLOB _config_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_config_links parallax::base parallax::geometry parallax::types parallax::proto)
if(TARGET parallax_sim)
  list(APPEND _config_links parallax::sim)
endif()
# coop_config.cpp maps CoopConfig onto parallax::coop::CoopOptions; coop is added after config
# (library order), so it is linked by name (resolved at generate time).
if(EXISTS ${PARALLAX_SOURCE_DIR}/common/coop/CMakeLists.txt)
  list(APPEND _config_links parallax::coop)
endif()
# ekf_config.cpp maps EkfConfig onto parallax::ekf::EkfOptions (ekf is added after config too).
if(EXISTS ${PARALLAX_SOURCE_DIR}/common/ekf/CMakeLists.txt)
  list(APPEND _config_links parallax::ekf)
endif()
parallax_library(config
  SOURCES ${_config_sources}
  PUBLIC_LINKS ${_config_links} protobuf::libprotobuf)
