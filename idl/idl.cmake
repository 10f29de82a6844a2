# DDS wire types: idl/parallax.idl → parallax::idl (static library, generated C compiled once).
#
# idlc 0.10 has no -Werror: the step `parallax_idl_check` runs idlc on the file into a scratch
# folder and fails the build if idlc prints anything at all (warnings such as implicit
# extensibility, missing newline at EOF, non-consecutive enums...).
set(_parallax_idl ${CMAKE_CURRENT_SOURCE_DIR}/parallax.idl)
idlc_generate(TARGET parallax_idl_gen FILES ${_parallax_idl})

find_program(_parallax_idlc idlc REQUIRED)
set(_check_dir ${CMAKE_CURRENT_BINARY_DIR}/idlc_check)
set(_check_script ${CMAKE_CURRENT_BINARY_DIR}/idlc_check.cmake)
# file(CONFIGURE) rewrites the script only when its text changes (no rebuild per configure).
file(CONFIGURE OUTPUT ${_check_script} @ONLY CONTENT [=[
# Usage: cmake -DIDLC=<idlc> -DIDL=<file> -DOUT=<dir> -DSTAMP=<file> -P idlc_check.cmake
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND ${IDLC} -o ${OUT} ${IDL}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${out}${err}" msg)
if(NOT rc EQUAL 0 OR NOT msg STREQUAL "")
  file(REMOVE ${STAMP})
  message(FATAL_ERROR "idlc warnings are errors for ${IDL} (exit ${rc}):\n${msg}")
endif()
file(TOUCH ${STAMP})
]=])
add_custom_command(
  OUTPUT ${_check_dir}/ok.stamp
  COMMAND ${CMAKE_COMMAND} -DIDLC=${_parallax_idlc} -DIDL=${_parallax_idl}
          -DOUT=${_check_dir} -DSTAMP=${_check_dir}/ok.stamp -P ${_check_script}
  DEPENDS ${_parallax_idl} ${_check_script}
  COMMENT "idlc (warnings as errors): parallax.idl"
  VERBATIM)
add_custom_target(parallax_idl_check DEPENDS ${_check_dir}/ok.stamp)

add_library(parallax_idl STATIC)
add_library(parallax::idl ALIAS parallax_idl)
# PRIVATE: the INTERFACE target's generated sources are compiled here only, not in every
# consumer; consumers get the generated header folder and ddsc.
target_link_libraries(parallax_idl PRIVATE parallax_idl_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(parallax_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(parallax_idl PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)
add_dependencies(parallax_idl parallax_idl_check)
