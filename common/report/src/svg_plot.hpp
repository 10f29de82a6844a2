#pragma once
/// SVG plots written from C++ for report.html (internal to parallax::report).
///
/// Why SVG from C++ rather than a JavaScript charting library: the page must open with no
/// network, so a library would have to be fetched from npm at build time (a network
/// dependency for every build and CI run) and inlined (hundreds of kB per page). The report
/// needs only line/marker plots and a top-down map with an *equal aspect ratio* and
/// covariance ellipses — which SVG expresses directly and most chart libraries do not. The
/// output is static, deterministic (diffable, testable from C++), renders without
/// JavaScript, and hover tooltips come from SVG <title>. The page's only script toggles
/// series from the legend. This file is that small renderer and no more: axes with 1-2-5
/// ticks, optional log y axis, lines, dashes, markers, filled ellipse polygons, a legend.
///
/// Every series is a `<g class="series" data-name=…>` inside `<svg class="plot" id=…
/// data-series-count=N>`, which is what the browser test counts.
#include <string>
#include <vector>

#include "parallax/geometry/types.hpp"

namespace parallax::report {

struct Ellipse2 {
  Vec2 centre = Vec2::Zero();
  double a = 0.0, b = 0.0;  ///< semi-axes
  double angle = 0.0;       ///< rad, of the a axis from +x
};

/// k-σ ellipse of a 2-D Gaussian: semi-axes k·sqrt(eigenvalues). nullopt-like: a = b = 0 if invalid.
Ellipse2 ellipse_from_covariance(const Vec2& centre, const Mat2& cov, double k);

struct PlotSeries {
  enum class Kind { kLine, kDashed, kDotted, kMarkers, kEllipses };
  PlotSeries() = default;
  PlotSeries(std::string name_, std::string color_, Kind kind_)
      : name(std::move(name_)), color(std::move(color_)), kind(kind_) {}
  std::string name;
  std::string color = "#1f77b4";
  Kind kind = Kind::kLine;
  std::vector<Vec2> points;        ///< kLine/kDashed/kDotted/kMarkers (a NaN point breaks a line); kEllipses: centres
  std::vector<Ellipse2> ellipses;  ///< kEllipses
  double width = 1.6;
  std::string tooltip;  ///< <title> of the series
};

struct PlotOptions {
  std::string id;  ///< DOM id (letters, digits, '-')
  std::string title;
  std::string x_label, y_label;
  int width = 900, height = 460;
  bool equal_aspect = false;
  bool log_y = false;
  std::string note;  ///< small grey text under the title
};

/// 1-2-5 ticks covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target);

std::string render_svg(const PlotOptions& options, const std::vector<PlotSeries>& series);

/// HTML/XML text escaping (& < > " ').
std::string escape(const std::string& s);

}  // namespace parallax::report
