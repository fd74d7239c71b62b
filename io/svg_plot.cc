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
// A decade's exponent from log10 of a tick or step a few ulps below a power
// of ten (a difference of two ticks): floor(log10 v + kLogSlack).
constexpr double kLogSlack = 1e-9;

std::string Px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

struct Axis {
  double lo = 0.0, hi = 1.0;
  bool log = false;
  std::vector<double> ticks;
  std::vector<std::string> labels;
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
  a.ticks = log ? LogTicks(lo, hi, max_ticks) : NiceTicks(lo, hi, max_ticks);
  a.labels = FormatTicks(a.ticks, log);
  a.lo = a.ticks.front();
  a.hi = a.ticks.back();
  return a;
}

bool Drawable(double x, double y, bool log_y) {
  return std::isfinite(x) && std::isfinite(y) && std::abs(x) <= kMaxPlotMagnitude &&
         std::abs(y) <= kMaxPlotMagnitude && (!log_y || y >= kMinLogValue);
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
  if (!std::isfinite(range)) throw std::invalid_argument("NiceTicks: the range overflows");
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

std::vector<double> LogTicks(double lo, double hi, int max_ticks) {
  if (!(lo > 0.0) || !std::isfinite(hi) || hi < lo)
    throw std::invalid_argument("LogTicks: the range must be finite with 0 < lo <= hi");
  if (max_ticks < 2) throw std::invalid_argument("LogTicks: max_ticks must be >= 2");
  const int first = static_cast<int>(std::floor(std::log10(lo)));
  int last = static_cast<int>(std::ceil(std::log10(hi)));
  if (last == first) ++last;
  // The smallest stride whose multiples from at or below first to at or
  // above last number at most max_ticks.
  auto floor_div = [](int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
  for (int stride = 1;; ++stride) {
    const int a = floor_div(first, stride), b = -floor_div(-last, stride);
    if (b - a + 1 > max_ticks) continue;
    std::vector<double> ticks;
    for (int k = a; k <= b; ++k) ticks.push_back(std::pow(10.0, k * stride));
    return ticks;
  }
}

std::vector<std::string> FormatTicks(const std::vector<double>& ticks, bool log) {
  std::vector<std::string> labels;
  char buf[48];
  if (log) {
    for (const double t : ticks) {
      std::snprintf(buf, sizeof(buf), "%g", t);
      labels.push_back(buf);
    }
    return labels;
  }
  double largest = 0.0;
  for (const double t : ticks) largest = std::max(largest, std::abs(t));
  const double step =
      ticks.size() > 1 ? std::abs(ticks[1] - ticks[0]) : (largest > 0.0 ? largest : 1.0);
  if (largest >= 1e7 || step < 1e-6) {
    // Exponent notation with the digits that tell the ticks apart.
    const int digits =
        std::clamp(static_cast<int>(std::floor(std::log10(std::max(largest, step)) + kLogSlack)) -
                       static_cast<int>(std::floor(std::log10(step) + kLogSlack)),
                   0, 15);
    for (const double t : ticks) {
      if (t == 0.0) {
        labels.push_back("0");
        continue;
      }
      std::snprintf(buf, sizeof(buf), "%.*e", digits, t);
      labels.push_back(buf);
    }
    return labels;
  }
  int decimals = 0;
  while (decimals < kMaxDecimals) {
    const double scaled = step * std::pow(10.0, decimals);
    if (std::abs(scaled - std::round(scaled)) <= kIntegerTolerance * scaled) break;
    ++decimals;
  }
  for (const double t : ticks) {
    std::snprintf(buf, sizeof(buf), "%.*f", decimals, t == 0.0 ? 0.0 : t);
    labels.push_back(buf);
  }
  return labels;
}

void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out) {
  if (x.size() != y.size()) throw std::invalid_argument("DecimateMinMax: x and y differ in length");
  x_out->clear();
  y_out->clear();
  auto unchanged = [&] {
    *x_out = x;
    *y_out = y;
  };
  if (buckets < 1 || x.size() <= 2 * static_cast<size_t>(buckets)) return unchanged();
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, previous = -x0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
    if (x[i] < previous) return unchanged();  // not a time series
    previous = x[i];
    x0 = std::min(x0, x[i]);
    x1 = std::max(x1, x[i]);
  }
  if (!(x1 > x0)) return unchanged();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // A run of finite points within a bucket: its extremes' indices.
  struct Run {
    bool open = false;
    size_t lo = 0, hi = 0;
    void Add(size_t i, const std::vector<double>& v) {
      if (!open) {
        open = true;
        lo = hi = i;
        return;
      }
      if (v[i] < v[lo]) lo = i;
      if (v[i] > v[hi]) hi = i;
    }
  };
  auto emit_run = [&](const Run& r) {
    if (!r.open) return;
    const size_t a = std::min(r.lo, r.hi), b = std::max(r.lo, r.hi);
    x_out->push_back(x[a]);
    y_out->push_back(y[a]);
    if (b != a) {
      x_out->push_back(x[b]);
      y_out->push_back(y[b]);
    }
  };
  auto emit_gap = [&] {
    if (x_out->empty() || std::isnan(x_out->back())) return;
    x_out->push_back(nan);
    y_out->push_back(nan);
  };
  // Per bucket: the run before its first gap, the run after it (later gaps
  // in the bucket merge into that run), and whether the bucket ended in a
  // gap (which separates it from the next).
  long bucket = -1;
  Run before, after;
  bool gap = false, ends_in_gap = false;
  auto flush = [&] {
    emit_run(before);
    if (gap && after.open) emit_gap();
    emit_run(after);
    if (ends_in_gap) emit_gap();
    before = Run();
    after = Run();
    gap = ends_in_gap = false;
  };
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      if (bucket >= 0) {
        gap = true;
        ends_in_gap = true;
      }
      continue;
    }
    const long b = std::min<long>(buckets - 1, static_cast<long>((x[i] - x0) / (x1 - x0) * buckets));
    if (b != bucket) {
      flush();
      bucket = b;
    }
    ends_in_gap = false;
    (gap ? after : before).Add(i, y);
  }
  flush();
}

std::string EscapeXml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        case '\'': out += "&apos;"; break;
        default: out += ((c < 0x20 && c != '\t' && c != '\n') || c == 0x7f) ? '?' : static_cast<char>(c);
      }
      ++i;
      continue;
    }
    // A UTF-8 sequence: the lead byte gives its length, continuation bytes
    // follow; a broken sequence is one '?' per byte.
    const int length = (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 0;
    bool valid = length > 0 && c != 0xC0 && c != 0xC1 && i + length <= text.size();
    for (int k = 1; valid && k < length; ++k)
      valid = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
    if (!valid) {
      out += '?';
      ++i;
      continue;
    }
    out.append(text, i, length);
    i += length;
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
    for (size_t k = 0; k < ax.ticks.size(); ++k) {
      const std::string x = Px(px(ax.ticks[k]));
      svg += "<line x1=\"" + x + "\" y1=\"" + Px(top) + "\" x2=\"" + x + "\" y2=\"" + Px(bottom) +
             "\" stroke=\"#e0e0e0\"/>\n";
      svg += "<text x=\"" + x + "\" y=\"" + Px(bottom + 16.0) + "\" text-anchor=\"middle\">" +
             EscapeXml(ax.labels[k]) + "</text>\n";
    }
    for (size_t k = 0; k < ay.ticks.size(); ++k) {
      const double t = ay.ticks[k];
      const std::string y = Px(py(t));
      svg += "<line x1=\"" + Px(left) + "\" y1=\"" + y + "\" x2=\"" + Px(right) + "\" y2=\"" + y +
             "\" stroke=\"#e0e0e0\"/>\n";
      svg += "<text x=\"" + Px(left - 6.0) + "\" y=\"" + Px(py(t) + 4.0) + "\" text-anchor=\"end\">" +
             EscapeXml(ay.labels[k]) + "</text>\n";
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
    // Legend in the top margin, right-aligned, clear of the data; a legend
    // wider than the room beside the title wraps into further rows inside
    // the frame's top, where they may cover data (entry widths estimated at
    // 7 px per character of 12 px text).
    {
      auto width_of = [](const std::string& label) { return 42.0 + 7.0 * static_cast<double>(label.size()); };
      const double title_end = left + 8.0 * static_cast<double>(panel.title.size());
      std::vector<std::vector<const PlotSeries*>> rows(1);
      double room = right - std::max(left, title_end), used = 0.0;
      for (const PlotSeries& s : panel.series) {
        if (s.label.empty()) continue;
        if (used + width_of(s.label) > room && !rows.back().empty()) {
          rows.emplace_back();
          used = 0.0;
          room = plot_w;
        }
        rows.back().push_back(&s);
        used += width_of(s.label);
      }
      for (size_t r = 0; r < rows.size(); ++r) {
        const double ly = r == 0 ? oy + layout.margin_top - 10.0 : top + 16.0 * static_cast<double>(r);
        double lx = right;
        for (auto it = rows[r].rbegin(); it != rows[r].rend(); ++it) {
          const PlotSeries& s = **it;
          lx -= width_of(s.label);
          svg += "<line x1=\"" + Px(lx) + "\" y1=\"" + Px(ly - 4.0) + "\" x2=\"" + Px(lx + 24.0) +
                 "\" y2=\"" + Px(ly - 4.0) + "\" stroke=\"" + EscapeXml(s.color) + "\" stroke-width=\"2\"" +
                 (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>\n";
          svg += "<text x=\"" + Px(lx + 30.0) + "\" y=\"" + Px(ly) + "\">" + EscapeXml(s.label) + "</text>\n";
        }
      }
    }
    svg += "</g>\n";
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace tessera
