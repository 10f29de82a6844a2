# parallax::config — protobuf text files (idl/*.proto) → typed domain structs, with
# validation: text files, camera files, scenarios. The only algorithm-side library that
# includes protobuf headers (besides dds and report). It links no algorithm library: the
# adapters of the EKF's and the matcher's options live next to it in their own small targets
# (config/ekf: parallax::ekf_config, config/coop: parallax::coop_config), so that dataset,
# which reads camera files through config, depends on neither.
file(GLOB _config_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_config_links parallax::base parallax::geometry parallax::types parallax::proto)
if(TARGET parallax_sim)
  list(APPEND _config_links parallax::sim)
endif()
parallax_library(config
  SOURCES ${_config_sources}
  PUBLIC_LINKS ${_config_links} protobuf::libprotobuf)
