# Libraries in dependency order. Algorithm libraries (geometry, sim, vision, ekf, coop, eval)
# link neither CycloneDDS nor protobuf; config (protobuf text files) and dds (transport and
# wire<->domain converters) and report (protobuf JSON) are the only ones that do.
foreach(lib base geometry types sim config dataset vision ekf coop eval dds report)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()
