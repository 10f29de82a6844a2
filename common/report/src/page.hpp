#pragma once
/// What report.html shows, assembled by report.cpp and rendered by html.cpp (internal).
#include <string>
#include <vector>

#include "svg_plot.hpp"

#include "parallax/proto/report.pb.h"

namespace parallax::report {

struct PagePlot {
  PlotOptions options;
  std::vector<PlotSeries> series;
  std::string caption;
};

struct Page {
  proto::Report report;
  std::vector<PagePlot> plots;  ///< in page order: map, error over time, σ convergence, depth error
  std::string match_png;        ///< raw PNG bytes (embedded as base64), empty if none
};

/// The whole self-contained HTML document.
std::string render_html(const Page& page);

/// RFC 4648 base64.
std::string base64(const std::string& bytes);

}  // namespace parallax::report
