#pragma once
// Line plots as standalone SVG text, for headless reports (`tessera
// report`): no plotting library, no fonts to install, files a browser or a
// paper's figure pipeline opens as they are.
//
// A figure is panels stacked top to bottom, each with its own axes. Data
// map to pixels linearly (or by log10 on a log axis):
//   px = left + (x - x_lo) / (x_hi - x_lo) * plot_width,
//   py = top + (y_hi - y) / (y_hi - y_lo) * plot_height,
// where [lo, hi] is the panel's range (the data's, widened to the outer
// ticks of NiceTicks). A point that is not finite, beyond +-kMaxPlotMagnitude,
// or on a log axis below kMinLogValue, is a gap in its line, never a number
// in the file. A series with more points than the panel has pixel columns
// is thinned by DecimateMinMax, which keeps each column's extremes, so
// peaks survive.
// Units: whatever the caller's data carry (the labels say which); the
// figure's size in CSS pixels.
#include <string>
#include <vector>

namespace tessera {

// Plotted values are within +-kMaxPlotMagnitude (so ranges and ticks stay
// finite) and, on a log axis, at least kMinLogValue.
constexpr double kMaxPlotMagnitude = 1e300;
constexpr double kMinLogValue = 1e-300;

struct PlotSeries {
  std::string label;             // in the legend ("" : not listed)
  std::vector<double> x, y;      // the same length
  std::string color = "#1f77b4";  // any SVG colour
  bool dashed = false;
  bool markers = false;          // a dot at each point as well as the line
};

struct PlotPanel {
  std::string title;
  std::string x_label, y_label;
  std::vector<PlotSeries> series;
  bool log_y = false;            // y by log10 (points <= 0 are gaps)
  bool zero_line = false;        // a thin line at y = 0 (linear y only)
};

struct PlotLayout {
  double width = 760.0;          // px, the whole figure
  double panel_height = 280.0;   // px, each panel with its margins
  double margin_left = 74.0, margin_right = 16.0;   // px
  double margin_top = 30.0, margin_bottom = 44.0;   // px, per panel
  int max_ticks = 8;             // per axis, NiceTicks's target
};

// Tick values covering [lo, hi] at a step of 1, 2 or 5 x 10^k, chosen as
// the smallest such step that needs at most max_ticks ticks; the first tick
// <= lo and the last >= hi. lo == hi widens to lo +- max(|lo| / 10, 1).
// @throws std::invalid_argument for non-finite bounds, hi < lo or max_ticks < 2.
std::vector<double> NiceTicks(double lo, double hi, int max_ticks);

// Decades covering [lo, hi] (0 < lo <= hi, both finite): 10^k for every
// s-th k from a multiple of s at or below log10 lo to one at or above
// log10 hi, with the smallest stride s that needs at most max_ticks ticks
// (at least two). @throws std::invalid_argument otherwise.
std::vector<double> LogTicks(double lo, double hi, int max_ticks);

// The labels of one axis's ticks, in one format for the whole axis:
// linear ticks in fixed notation with as few decimals as their step needs
// (step 0.25 -> "0.25", step 5 -> "15"), in exponent notation with the
// step's precision when the largest is 1e7 or more or the step below 1e-6;
// log ticks (decades) as %g ("0.001", "1e+06").
std::vector<std::string> FormatTicks(const std::vector<double>& ticks, bool log);

// A thinned copy of (x, y) for x ascending (a time series): per equal-width
// bucket of x, its lowest and highest finite point in the order they occur.
// A run of non-finite points is a gap (one NaN point); a bucket with gaps
// keeps its extremes before its first gap and after it, so at most 6
// points per bucket (2 without gaps). Fewer points than 2 * buckets, or x
// not ascending, come back unchanged.
void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out);

// Escapes &, <, >, " and ' for SVG (XML) text and attributes; control
// characters other than tab and newline, and bytes that are not valid
// UTF-8, become '?', so any input gives well-formed XML.
std::string EscapeXml(const std::string& text);

// The figure. @throws std::invalid_argument for a series whose x and y
// differ in length or an empty panel list.
std::string PlotToSvg(const std::vector<PlotPanel>& panels, const PlotLayout& layout = {});

}  // namespace tessera
