# parallax-view: the live viewer (a read-only DDS participant + the web page it serves).
# The page's own files (web/) are compiled in; three.js comes from Debian's libjs-three.
set(PARALLAX_THREE_DIR "/usr/share/javascript/three" CACHE PATH "Where Debian's libjs-three installs three.js")
# Re-embedded whenever a page file changes (file(READ) alone is read at configure time only).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS web/index.html web/viewer.js)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html PARALLAX_VIEW_INDEX_HTML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.js PARALLAX_VIEW_VIEWER_JS)
configure_file(web_assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp @ONLY)
add_library(parallax_view_node STATIC view_node.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(parallax_view_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(parallax_view_node PUBLIC parallax::view parallax::dds parallax::base nlohmann_json::nlohmann_json)
target_compile_definitions(parallax_view_node PRIVATE PARALLAX_THREE_DIR="${PARALLAX_THREE_DIR}")
parallax_target_defaults(parallax_view_node)
parallax_executable(parallax-view SOURCES main.cpp LINKS parallax_view_node CLI11::CLI11)
target_include_directories(parallax-view PRIVATE ${PARALLAX_SOURCE_DIR}/agents/common/include)
