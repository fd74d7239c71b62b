#include "io/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace tessera {
namespace {

// A tick within this fraction of a step from zero is zero (the rounding of
// first + i * step).
constexpr double kZeroTickFraction = 1e-9;
// A decimal count is enough when step * 10^d is an integer to this relative
// tolerance.
constexpr double kIntegerTolerance = 1e-9;
constexpr int kMaxDecimals = 9;

std::string Px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

struct Axis {
  double lo = 0.0, hi = 1.0;
  bool log = false;
  std::vector<double> ticks;
  double step = 0.1;  // linear axes: the ticks' step (labels' decimals)
  // The fraction of the way from lo to hi; log axes by log10.
  double Fraction(double v) const {
    if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
};

Axis MakeAxis(double lo, double hi, bool log, int max_ticks) {
  Axis a;
  a.log = log;
  if (!(lo <= hi)) {  // no data: a unit range
    lo = log ? 1.0 : 0.0;
    hi = log ? 10.0 : 1.0;
  }
  a.ticks = log ? LogTicks(lo, hi) : NiceTicks(lo, hi, max_ticks);
  a.lo = a.ticks.front();
  a.hi = a.ticks.back();
  if (!log && a.ticks.size() > 1) a.step = a.ticks[1] - a.ticks[0];
  return a;
}

bool Drawable(double x, double y, bool log_y) {
  return std::isfinite(x) && std::isfinite(y) && (!log_y || y > 0.0);
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int max_ticks) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi < lo)
    throw std::invalid_argument("NiceTicks: the range must be finite with lo <= hi");
  if (max_ticks < 2) throw std::invalid_argument("NiceTicks: max_ticks must be >= 2");
  if (hi == lo) {
    const double widen = std::max(std::abs(lo) / 10.0, 1.0);
    lo -= widen;
    hi += widen;
  }
  const double range = hi - lo;
  // The smallest 1-2-5 step that needs at most max_ticks ticks: start a
  // decade below range / (max_ticks - 1), which always needs too many.
  int k = static_cast<int>(std::floor(std::log10(range / (max_ticks - 1)))) - 1;
  for (;; ++k) {
    for (const double m : {1.0, 2.0, 5.0}) {
      const double step = m * std::pow(10.0, k);
      const double first = std::floor(lo / step);
      const double last = std::ceil(hi / step);
      const int n = static_cast<int>(std::llround(last - first)) + 1;
      if (n > max_ticks) continue;
      std::vector<double> ticks(n);
      for (int i = 0; i < n; ++i) {
        double t = (first + i) * step;
        if (std::abs(t) < kZeroTickFraction * step) t = 0.0;
        ticks[i] = t;
      }
      return ticks;
    }
  }
}

std::vector<double> LogTicks(double lo, double hi) {
  if (!(lo > 0.0) || !std::isfinite(hi) || hi < lo)
    throw std::invalid_argument("LogTicks: the range must be finite with 0 < lo <= hi");
  const int first = static_cast<int>(std::floor(std::log10(lo)));
  int last = static_cast<int>(std::ceil(std::log10(hi)));
  if (last == first) ++last;
  std::vector<double> ticks;
  for (int e = first; e <= last; ++e) ticks.push_back(std::pow(10.0, e));
  return ticks;
}

std::string FormatTick(double value, double step) {
  char buf[48];
  if (value == 0.0) return "0";
  const double mag = std::abs(value);
  if (mag >= 1e5 || mag < 1e-3) {
    std::snprintf(buf, sizeof(buf), "%.3g", value);
    return buf;
  }
  int decimals = 0;
  const double s = std::abs(step) > 0.0 && std::isfinite(step) ? std::abs(step) : mag;
  while (decimals < kMaxDecimals) {
    const double scaled = s * std::pow(10.0, decimals);
    if (std::abs(scaled - std::round(scaled)) <= kIntegerTolerance * scaled) break;
    ++decimals;
  }
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out) {
  if (x.size() != y.size()) throw std::invalid_argument("DecimateMinMax: x and y differ in length");
  x_out->clear();
  y_out->clear();
  if (buckets < 1 || x.size() <= 2 * static_cast<size_t>(buckets)) {
    *x_out = x;
    *y_out = y;
    return;
  }
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0;
  for (size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) {
      x0 = std::min(x0, x[i]);
      x1 = std::max(x1, x[i]);
    }
  if (!(x1 > x0)) {
    *x_out = x;
    *y_out = y;
    return;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  long bucket = -1;
  size_t lo = 0, hi = 0;
  bool open = false, gap = false;
  auto flush = [&] {
    if (!open) return;
    const size_t a = std::min(lo, hi), b = std::max(lo, hi);
    x_out->push_back(x[a]);
    y_out->push_back(y[a]);
    if (b != a) {
      x_out->push_back(x[b]);
      y_out->push_back(y[b]);
    }
    open = false;
  };
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      flush();
      if (!gap) {
        x_out->push_back(nan);
        y_out->push_back(nan);
      }
      gap = true;
      bucket = -1;
      continue;
    }
    gap = false;
    const long b = std::min<long>(buckets - 1, static_cast<long>((x[i] - x0) / (x1 - x0) * buckets));
    if (b != bucket) {
      flush();
      bucket = b;
      lo = hi = i;
      open = true;
      continue;
    }
    if (y[i] < y[lo]) lo = i;
    if (y[i] > y[hi]) hi = i;
  }
  flush();
}

std::string EscapeXml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string PlotToSvg(const std::vector<PlotPanel>& panels, const PlotLayout& layout) {
  if (panels.empty()) throw std::invalid_argument("PlotToSvg: no panels");
  for (const PlotPanel& p : panels)
    for (const PlotSeries& s : p.series)
      if (s.x.size() != s.y.size())
        throw std::invalid_argument("PlotToSvg: series '" + s.label + "': x and y differ in length");
  const double height = layout.panel_height * panels.size();
  std::string svg;
  svg += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Px(layout.width) + "\" height=\"" +
         Px(height) + "\" viewBox=\"0 0 " + Px(layout.width) + " " + Px(height) +
         "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  for (size_t pi = 0; pi < panels.size(); ++pi) {
    const PlotPanel& panel = panels[pi];
    const double oy = layout.panel_height * pi;
    const double left = layout.margin_left, right = layout.width - layout.margin_right;
    const double top = oy + layout.margin_top, bottom = oy + layout.panel_height - layout.margin_bottom;
    const double plot_w = right - left, plot_h = bottom - top;
    // The data's ranges over every drawable point.
    double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
    bool any = false;
    for (const PlotSeries& s : panel.series)
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!Drawable(s.x[i], s.y[i], panel.log_y)) continue;
        any = true;
        x_lo = std::min(x_lo, s.x[i]);
        x_hi = std::max(x_hi, s.x[i]);
        y_lo = std::min(y_lo, s.y[i]);
        y_hi = std::max(y_hi, s.y[i]);
      }
    if (panel.zero_line && !panel.log_y && any) {
      y_lo = std::min(y_lo, 0.0);
      y_hi = std::max(y_hi, 0.0);
    }
    const Axis ax = MakeAxis(any ? x_lo : 1.0, any ? x_hi : 0.0, false, layout.max_ticks);
    const Axis ay = MakeAxis(any ? y_lo : 1.0, any ? y_hi : 0.0, panel.log_y, layout.max_ticks);
    auto px = [&](double x) { return left + ax.Fraction(x) * plot_w; };
    auto py = [&](double y) { return bottom - ay.Fraction(y) * plot_h; };

    svg += "<g>\n";
    if (!panel.title.empty())
      svg += "<text x=\"" + Px(left) + "\" y=\"" + Px(oy + layout.margin_top - 10.0) +
             "\" font-size=\"13\" font-weight=\"bold\">" + EscapeXml(panel.title) + "</text>\n";
    // Grid and tick labels.
    for (const double t : ax.ticks) {
      const std::string x = Px(px(t));
      svg += "<line x1=\"" + x + "\" y1=\"" + Px(top) + "\" x2=\"" + x + "\" y2=\"" + Px(bottom) +
             "\" stroke=\"#e0e0e0\"/>\n";
      svg += "<text x=\"" + x + "\" y=\"" + Px(bottom + 16.0) + "\" text-anchor=\"middle\">" +
             EscapeXml(FormatTick(t, ax.step)) + "</text>\n";
    }
    for (const double t : ay.ticks) {
      const std::string y = Px(py(t));
      svg += "<line x1=\"" + Px(left) + "\" y1=\"" + y + "\" x2=\"" + Px(right) + "\" y2=\"" + y +
             "\" stroke=\"#e0e0e0\"/>\n";
      svg += "<text x=\"" + Px(left - 6.0) + "\" y=\"" + Px(py(t) + 4.0) + "\" text-anchor=\"end\">" +
             EscapeXml(FormatTick(t, ay.log ? t : ay.step)) + "</text>\n";
    }
    if (panel.zero_line && !panel.log_y && ay.lo <= 0.0 && ay.hi >= 0.0) {
      const std::string y = Px(py(0.0));
      svg += "<line x1=\"" + Px(left) + "\" y1=\"" + y + "\" x2=\"" + Px(right) + "\" y2=\"" + y +
             "\" stroke=\"#808080\"/>\n";
    }
    svg += "<rect x=\"" + Px(left) + "\" y=\"" + Px(top) + "\" width=\"" + Px(plot_w) + "\" height=\"" +
           Px(plot_h) + "\" fill=\"none\" stroke=\"black\"/>\n";
    if (!panel.x_label.empty())
      svg += "<text x=\"" + Px(left + plot_w / 2) + "\" y=\"" + Px(bottom + 34.0) +
             "\" text-anchor=\"middle\">" + EscapeXml(panel.x_label) + "</text>\n";
    if (!panel.y_label.empty())
      svg += "<text transform=\"translate(" + Px(16.0) + "," + Px(top + plot_h / 2) +
             ") rotate(-90)\" text-anchor=\"middle\">" + EscapeXml(panel.y_label) + "</text>\n";
    if (!any)
      svg += "<text x=\"" + Px(left + plot_w / 2) + "\" y=\"" + Px(top + plot_h / 2) +
             "\" text-anchor=\"middle\" fill=\"#808080\">no data</text>\n";
    // The series: one path each, a gap starts a new subpath.
    const int columns = std::max(1, static_cast<int>(plot_w));
    for (const PlotSeries& s : panel.series) {
      std::vector<double> xs, ys;
      DecimateMinMax(s.x, s.y, columns, &xs, &ys);
      std::string d, dots;
      bool pen_down = false;
      for (size_t i = 0; i < xs.size(); ++i) {
        if (!Drawable(xs[i], ys[i], panel.log_y)) {
          pen_down = false;
          continue;
        }
        const std::string x = Px(px(xs[i])), y = Px(py(ys[i]));
        d += (pen_down ? "L" : "M") + x + " " + y + " ";
        pen_down = true;
        if (s.markers)
          dots += "<circle cx=\"" + x + "\" cy=\"" + y + "\" r=\"2.5\" fill=\"" + EscapeXml(s.color) + "\"/>\n";
      }
      if (!d.empty()) {
        d.pop_back();
        svg += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + EscapeXml(s.color) +
               "\" stroke-width=\"1.5\"" + (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>\n";
      }
      svg += dots;
    }
    // Legend in the top margin, right-aligned in one row, so it never hides
    // data (entry widths estimated at 7 px per character of 12 px text).
    double lx = right;
    for (auto it = panel.series.rbegin(); it != panel.series.rend(); ++it) {
      const PlotSeries& s = *it;
      if (s.label.empty()) continue;
      lx -= 30.0 + 7.0 * static_cast<double>(s.label.size()) + 12.0;
      const double ly = oy + layout.margin_top - 10.0;
      svg += "<line x1=\"" + Px(lx) + "\" y1=\"" + Px(ly - 4.0) + "\" x2=\"" + Px(lx + 24.0) + "\" y2=\"" +
             Px(ly - 4.0) + "\" stroke=\"" + EscapeXml(s.color) + "\" stroke-width=\"2\"" +
             (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>\n";
      svg += "<text x=\"" + Px(lx + 30.0) + "\" y=\"" + Px(ly) + "\">" + EscapeXml(s.label) + "</text>\n";
    }
    svg += "</g>\n";
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace tessera
