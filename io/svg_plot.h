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
// ticks of NiceTicks). A point that is not finite, or not positive on a log
// axis, is a gap in its line, never a number in the file. A series with
// more points than the panel has pixel columns is thinned by
// DecimateMinMax, which keeps each column's extremes, so peaks survive.
// Units: whatever the caller's data carry (the labels say which); the
// figure's size in CSS pixels.
#include <string>
#include <vector>

namespace tessera {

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

// Decades 10^k covering [lo, hi] (lo > 0): 10^floor(log10 lo) to
// 10^ceil(log10 hi), at least two. @throws std::invalid_argument otherwise.
std::vector<double> LogTicks(double lo, double hi);

// A tick's label: as few decimals as the step needs (step 0.25 -> "0.25",
// step 5 -> "15"), exponent form for magnitudes outside [1e-3, 1e5).
std::string FormatTick(double value, double step);

// At most 2 * buckets points of (x, y), x ascending: per equal-width bucket
// of x, its lowest and highest point in the order they occur. Non-finite
// points are kept as gaps (one per run of them). Fewer points than 2 *
// buckets come back unchanged.
void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out);

// Escapes &, <, >, " and ' for SVG text and attributes.
std::string EscapeXml(const std::string& text);

// The figure. @throws std::invalid_argument for a series whose x and y
// differ in length or an empty panel list.
std::string PlotToSvg(const std::vector<PlotPanel>& panels, const PlotLayout& layout = {});

}  // namespace tessera
