# ---- DDS wire types (idl/parallax.idl) -------------------------------------------------
# idlc_generate gives an INTERFACE target listing the generated C; it is wrapped once in a
# static library so the generated code is compiled exactly once.
include(${CMAKE_CURRENT_SOURCE_DIR}/idl.cmake)

# ---- On-disk formats (protobuf text: scenario, camera files, agent config, run report) ----
file(GLOB PARALLAX_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
add_library(parallax_proto STATIC ${PARALLAX_PROTO_FILES})
add_library(parallax::proto ALIAS parallax_proto)
target_link_libraries(parallax_proto PUBLIC protobuf::libprotobuf)
set(_proto_out ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${_proto_out}/parallax/proto)
# Generated files include each other by bare name ("camera.pb.h"), hence both paths.
target_include_directories(parallax_proto PUBLIC ${_proto_out} ${_proto_out}/parallax/proto)
protobuf_generate(TARGET parallax_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${_proto_out}/parallax/proto)
set_target_properties(parallax_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(parallax_proto PUBLIC cxx_std_20)

