# parallax::coop — the cooperative initializer core (docs/method.md): fields of view as
# pyramids, the common region, the per-feature search band, the matcher's stages (scorers:
# steered BRIEF, warped-patch ZNCC, SIFT; uniqueness; Lucas–Kanade alignment; back-match),
# view alignment, triangulation. No DDS, no protobuf (the initializer agent and
# common/config wrap it).
file(GLOB _coop_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/scorers/*.cpp)
parallax_library(coop
  SOURCES ${_coop_sources}
  PUBLIC_LINKS parallax::vision parallax::geometry parallax::types parallax::base opencv_features2d Threads::Threads
  PRIVATE_LINKS opencv_imgproc)
