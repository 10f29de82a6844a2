# Libraries in dependency order. Algorithm libraries (geometry, types, sim, vision, ekf, coop,
# eval) link neither CycloneDDS nor protobuf; config (protobuf text files), its option
# adapters config/ekf and config/coop, dataset (through config), dds (transport and
# wire<->domain converters) and report (protobuf JSON) are the only ones that do.
foreach(lib base geometry types sim config dataset vision ekf slam coop config/ekf config/coop config/markers eval dds report bag view)
  add_subdirectory(${lib})
endforeach()
