#pragma once
/// The viewer page's own files (agents/view/web/), compiled in by CMake (web_assets.cpp.in).
namespace parallax::viewer {

extern const char* const kIndexHtml;  ///< web/index.html
extern const char* const kViewerJs;   ///< web/viewer.js

}  // namespace parallax::viewer
