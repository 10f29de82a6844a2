# One folder per process: a node class (owns DDS entities, converts messages) + a thin main.
# agents/parallax is the user-facing CLI (sim, slam, match, run, eval subcommands).
file(GLOB _agent_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_d ${_agent_dirs})
  if(IS_DIRECTORY ${_d} AND EXISTS ${_d}/CMakeLists.txt)
    add_subdirectory(${_d})
  endif()
endforeach()
