# Transport layer: thin RAII C++ over the Cyclone DDS C API, QoS profiles, topics, and the
# wire<->domain converters (the only library besides config that sees DDS types).
parallax_library(dds
  SOURCES src/error.cpp src/config.cpp src/qos.cpp src/topics.cpp src/entity.cpp src/checked_read.cpp src/serialized.cpp src/convert.cpp
  PUBLIC_LINKS parallax::idl parallax::types parallax::base CycloneDDS::ddsc Threads::Threads
  PRIVATE_LINKS opencv_imgcodecs opencv_core)
target_compile_definitions(parallax_dds PRIVATE
  PARALLAX_DEFAULT_DDS_CONFIG="${PARALLAX_DEFAULT_DDS_CONFIG}")
