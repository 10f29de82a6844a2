# parallax::coop — the cooperative initializer core (seed 000): fields of view as pyramids,
# the common region, the per-feature search segment, steered BRIEF along it, triangulation.
# No DDS, no protobuf (the initializer agent and common/config wrap it).
file(GLOB _coop_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
parallax_library(coop
  SOURCES ${_coop_sources}
  PUBLIC_LINKS parallax::vision parallax::geometry parallax::types parallax::base Threads::Threads)
