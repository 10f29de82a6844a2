#include "svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "parallax/base/printf.hpp"

namespace parallax::report {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string px(double v) {
  return printf_string("%.1f", v);
}

std::string tick_label(double v, double step) {
  if (std::abs(v) < step * 1e-6) v = 0.0;
  const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step) + 1e-9)), 0, 6);
  return printf_string("%.*f", decimals, v);
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
};

}  // namespace

std::string escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

Ellipse2 ellipse_from_covariance(const Vec2& centre, const Mat2& cov, double k) {
  Ellipse2 e;
  e.centre = centre;
  if (!cov.allFinite()) return e;
  const Eigen::SelfAdjointEigenSolver<Mat2> es(0.5 * (cov + cov.transpose()));
  const Vec2 ev = es.eigenvalues().cwiseMax(0.0);
  e.a = k * std::sqrt(ev(1));
  e.b = k * std::sqrt(ev(0));
  const Vec2 major = es.eigenvectors().col(1);
  e.angle = std::atan2(major.y(), major.x());
  return e;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) ticks.push_back(v);
  return ticks;
}

std::string render_svg(const PlotOptions& o, const std::vector<PlotSeries>& series) {
  const double legend_w = 230.0;
  const double ml = 64.0, mr = 16.0 + legend_w, mt = o.note.empty() ? 36.0 : 52.0, mb = 48.0;
  const double legend_h = 22.0 + 18.0 * static_cast<double>(series.size());
  const double W = o.width;
  const double H = std::max<double>(o.height, mt + legend_h + 8.0);
  const double pw = W - ml - mr, ph = H - mt - mb;
  auto ty = [&](double y) { return o.log_y ? (y > 0.0 ? std::log10(y) : kNaN) : y; };

  Range xr, yr;
  for (const auto& s : series) {
    for (const auto& p : s.points) {
      if (!std::isfinite(p.x()) || !std::isfinite(ty(p.y()))) continue;
      xr.add(p.x());
      yr.add(ty(p.y()));
    }
    for (const auto& e : s.ellipses) {
      const double r = std::max(e.a, e.b);
      xr.add(e.centre.x() - r);
      xr.add(e.centre.x() + r);
      yr.add(ty(e.centre.y() - r));
      yr.add(ty(e.centre.y() + r));
    }
  }
  const bool has_data = xr.valid() && yr.valid();
  if (!has_data) {
    xr = {0.0, 1.0};
    yr = {0.0, 1.0};
  }
  auto pad = [](Range& r, double frac) {
    double span = r.hi - r.lo;
    if (!(span > 0.0)) span = std::max(1e-3, std::abs(r.hi) * 0.1);
    r.lo -= frac * span;
    r.hi += frac * span;
    if (r.hi - r.lo < 1e-12) r.hi = r.lo + 1.0;
  };
  pad(xr, 0.03);
  pad(yr, 0.05);
  if (o.equal_aspect) {
    const double sx = pw / (xr.hi - xr.lo), sy = ph / (yr.hi - yr.lo);
    if (sx > sy) {
      const double half = 0.5 * pw / sy, c = 0.5 * (xr.lo + xr.hi);
      xr = {c - half, c + half};
    } else {
      const double half = 0.5 * ph / sx, c = 0.5 * (yr.lo + yr.hi);
      yr = {c - half, c + half};
    }
  }
  auto X = [&](double x) { return ml + (x - xr.lo) / (xr.hi - xr.lo) * pw; };
  auto Y = [&](double y) { return mt + ph - (ty(y) - yr.lo) / (yr.hi - yr.lo) * ph; };
  auto Yt = [&](double t) { return mt + ph - (t - yr.lo) / (yr.hi - yr.lo) * ph; };  // already transformed

  std::string s;
  s.reserve(1 << 16);
  s += "<svg class=\"plot\" id=\"" + escape(o.id) + "\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(W) +
       "\" height=\"" + px(H) + "\" viewBox=\"0 0 " + px(W) + " " + px(H) + "\" data-series-count=\"" +
       std::to_string(series.size()) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<text x=\"" + px(ml) + "\" y=\"20\" font-size=\"15\" font-weight=\"bold\">" + escape(o.title) + "</text>\n";
  if (!o.note.empty()) s += "<text x=\"" + px(ml) + "\" y=\"38\" fill=\"#666\">" + escape(o.note) + "</text>\n";
  s += "<defs><clipPath id=\"" + escape(o.id) + "-clip\"><rect x=\"" + px(ml) + "\" y=\"" + px(mt) + "\" width=\"" +
       px(pw) + "\" height=\"" + px(ph) + "\"/></clipPath></defs>\n";
  s += "<rect x=\"" + px(ml) + "\" y=\"" + px(mt) + "\" width=\"" + px(pw) + "\" height=\"" + px(ph) +
       "\" fill=\"#fff\" stroke=\"#999\"/>\n";

  // Axes and grid.
  s += "<g class=\"axes\" stroke=\"#e3e3e3\">\n";
  std::string labels;
  const auto xt = nice_ticks(xr.lo, xr.hi, 8);
  const double step = xt.size() > 1 ? xt[1] - xt[0] : 1.0;
  for (double t : xt) {
    const double x = X(t);
    s += "<line x1=\"" + px(x) + "\" y1=\"" + px(mt) + "\" x2=\"" + px(x) + "\" y2=\"" + px(mt + ph) + "\"/>\n";
    labels += "<text x=\"" + px(x) + "\" y=\"" + px(mt + ph + 16) + "\" text-anchor=\"middle\">" + tick_label(t, step) +
              "</text>\n";
  }
  std::vector<double> yt;
  if (o.log_y) {
    for (double e = std::floor(yr.lo); e <= std::ceil(yr.hi); e += 1.0) {
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = e + std::log10(m);
        if (v >= yr.lo && v <= yr.hi) yt.push_back(v);
      }
    }
  } else {
    yt = nice_ticks(yr.lo, yr.hi, 6);
  }
  const double ystep = !o.log_y && yt.size() > 1 ? yt[1] - yt[0] : 1.0;
  for (double t : yt) {
    const double y = Yt(t);
    s += "<line x1=\"" + px(ml) + "\" y1=\"" + px(y) + "\" x2=\"" + px(ml + pw) + "\" y2=\"" + px(y) + "\"/>\n";
    std::string label;
    if (o.log_y) {
      const double v = std::pow(10.0, t);
      label = printf_string(v >= 1.0 ? "%.0f" : (v >= 0.01 ? "%.2g" : "%.0e"), v);
    } else {
      label = tick_label(t, ystep);
    }
    labels += "<text x=\"" + px(ml - 6) + "\" y=\"" + px(y + 4) + "\" text-anchor=\"end\">" + label + "</text>\n";
  }
  s += "</g>\n<g class=\"tick-labels\" fill=\"#333\">\n" + labels + "</g>\n";
  s += "<text x=\"" + px(ml + pw / 2) + "\" y=\"" + px(H - 10) + "\" text-anchor=\"middle\">" + escape(o.x_label) +
       "</text>\n";
  s += "<text transform=\"translate(16 " + px(mt + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
       escape(o.y_label) + "</text>\n";
  if (!has_data) {
    s += "<text x=\"" + px(ml + pw / 2) + "\" y=\"" + px(mt + ph / 2) +
         "\" text-anchor=\"middle\" fill=\"#999\">no data</text>\n";
  }

  // Series.
  s += "<g clip-path=\"url(#" + escape(o.id) + "-clip)\">\n";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& se = series[i];
    const std::string sid = o.id + "-s" + std::to_string(i);
    s += "<g class=\"series\" id=\"" + escape(sid) + "\" data-name=\"" + escape(se.name) + "\">";
    s += "<title>" + escape(se.tooltip.empty() ? se.name : se.tooltip) + "</title>\n";
    using K = PlotSeries::Kind;
    if (se.kind == K::kMarkers || se.kind == K::kEllipses) {
      if (se.kind == K::kEllipses) {
        std::string d;
        for (const auto& e : se.ellipses) {
          if (!(e.a > 0.0) || !e.centre.allFinite()) continue;
          constexpr int kVertices = 20;
          for (int k = 0; k < kVertices; ++k) {
            const double th = 2.0 * std::numbers::pi * k / kVertices;
            const Vec2 q = e.centre + Eigen::Rotation2Dd(e.angle) * Vec2(e.a * std::cos(th), e.b * std::sin(th));
            d += k == 0 ? 'M' : 'L';
            d += px(X(q.x()));
            d += ' ';
            d += px(Y(q.y()));
          }
          d += "Z";
        }
        if (!d.empty()) {
          s += "<path d=\"" + d + "\" fill=\"" + se.color + "\" fill-opacity=\"0.12\" stroke=\"" + se.color +
               "\" stroke-opacity=\"0.55\" stroke-width=\"0.7\"/>\n";
        }
      }
      std::string d;
      for (const auto& p : se.points) {
        if (!std::isfinite(p.x()) || !std::isfinite(ty(p.y()))) continue;
        const double r = se.kind == K::kEllipses ? 1.3 : 2.2;
        const std::string rr = px(r);
        d += 'M';
        d += px(X(p.x()) - r);
        d += ' ';
        d += px(Y(p.y()));
        d += 'a';
        d += rr;
        d += ' ';
        d += rr;
        d += " 0 1 0 ";
        d += px(2 * r);
        d += " 0a";
        d += rr;
        d += ' ';
        d += rr;
        d += " 0 1 0 ";
        d += px(-2 * r);
        d += " 0";
      }
      if (!d.empty()) s += "<path d=\"" + d + "\" fill=\"" + se.color + "\"/>\n";
    } else {
      std::string d;
      bool pen = false;
      for (const auto& p : se.points) {
        if (!std::isfinite(p.x()) || !std::isfinite(ty(p.y()))) {
          pen = false;
          continue;
        }
        d += pen ? 'L' : 'M';
        d += px(X(p.x()));
        d += ' ';
        d += px(Y(p.y()));
        pen = true;
      }
      const char* dash = se.kind == K::kDashed ? " stroke-dasharray=\"7 4\""
                                               : (se.kind == K::kDotted ? " stroke-dasharray=\"2 3\"" : "");
      if (!d.empty()) {
        s += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + se.color + "\" stroke-width=\"" +
             printf_string("%.2f", se.width) + "\" stroke-linejoin=\"round\"" + dash + "/>\n";
      }
    }
    s += "</g>\n";
  }
  s += "</g>\n";

  // Legend (click toggles a series; see the page script).
  const double lx = ml + pw + 14.0;
  s += "<g class=\"legend\">\n";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& se = series[i];
    const double y = mt + 10.0 + 18.0 * static_cast<double>(i);
    s += "<g class=\"legend-item\" data-target=\"" + escape(o.id + "-s" + std::to_string(i)) +
         "\" style=\"cursor:pointer\">";
    using K = PlotSeries::Kind;
    if (se.kind == K::kMarkers) {
      s += "<circle cx=\"" + px(lx + 11) + "\" cy=\"" + px(y) + "\" r=\"3\" fill=\"" + se.color + "\"/>";
    } else if (se.kind == K::kEllipses) {
      s += "<ellipse cx=\"" + px(lx + 11) + "\" cy=\"" + px(y) + "\" rx=\"9\" ry=\"5\" fill=\"" + se.color +
           "\" fill-opacity=\"0.2\" stroke=\"" + se.color + "\"/>";
    } else {
      const char* dash = se.kind == K::kDashed ? " stroke-dasharray=\"7 4\""
                                               : (se.kind == K::kDotted ? " stroke-dasharray=\"2 3\"" : "");
      s += "<line x1=\"" + px(lx) + "\" y1=\"" + px(y) + "\" x2=\"" + px(lx + 22) + "\" y2=\"" + px(y) +
           "\" stroke=\"" + se.color + "\" stroke-width=\"2.2\"" + dash + "/>";
    }
    s += "<text x=\"" + px(lx + 28) + "\" y=\"" + px(y + 4) + "\">" + escape(se.name) + "</text></g>\n";
  }
  s += "</g>\n</svg>\n";
  return s;
}

}  // namespace parallax::report
