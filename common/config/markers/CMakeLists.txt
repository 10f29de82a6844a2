# parallax::marker_config — the marker map file (idl/markers.proto, MarkerMap) →
# parallax::vision::MarkerMap, and a scenario world's markers as one. Apart from
# parallax::config so that config does not depend on vision.
parallax_library(marker_config
  SOURCES src/marker_map.cpp
  PUBLIC_LINKS parallax::vision parallax::config parallax::sim)
