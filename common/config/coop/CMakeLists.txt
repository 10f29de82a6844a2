# parallax::coop_config — the cooperative initializer's options from protobuf text
# (idl/coop.proto, CoopConfig) ↔ parallax::coop::CoopOptions. Apart from parallax::config so
# that config (and dataset through it) does not depend on the matcher.
parallax_library(coop_config
  SOURCES src/coop_config.cpp
  PUBLIC_LINKS parallax::coop parallax::config)
