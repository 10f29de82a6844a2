# Libraries in dependency order. Algorithm libraries (geometry, sim, vision, ekf, coop, eval)
# link neither CycloneDDS nor protobuf; config (protobuf text files) and dds (transport and
# wire<->domain converters) are the only ones that do.
foreach(lib base geometry types config sim dataset vision ekf coop eval dds)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()
