#pragma once
// A headless report of Tessera's results (`tessera report DIR`): figures as
// SVG (io/svg_plot.h) and one index.html that tabulates and links them. It
// reads only what the commands wrote, so it runs anywhere the results are
// (a laptop after a cluster batch) and simulates nothing:
//  - a calibration's results (`tessera calibrate --out DIR`): for every
//    DIR/<specimen>/fit.json, the fit's table (termination, cost, simulations,
//    wall time, seed; each parameter's initial and optimized value with its
//    unit, 95 % interval, bound and freeze; the identifiability findings),
//    a figure per trial from DIR/<specimen>/trials/<trial>.csv (the curves
//    at the optimum), the cost over the simulations spent per start
//    (history.tsv) and the cost along the K_theta-T_z trade-off; links to
//    the fit's files and the batch's tables (summary, nominal sets, the
//    DOE against Ceres) where they exist;
//  - a simulation's outputs (`tessera simulate --out DIR`): a figure per
//    DIR/<trial>.csv with its errors from <trial>.json;
//  - indentation runs (`tessera indent --out DIR`): for every
//    DIR/<site>/<trial>.csv, the indenter's load over its depth beside the
//    thesis's measured point (Table 11) and the depth over time, and a table
//    of the runs (status, depths, Hertz and Waters moduli of the model and
//    the thesis, the contact law's k and exponent, whether k was fitted).
// A trial figure stacks the applied force (N), the displacement (mm:
// measured and model) and, with measured data, the residual (mm, model -
// measured) over time (s). Synthetic experiments are labelled synthetic in
// every figure and table that shows them (a fit's from its curves' files:
// fit.json does not say).
//
// Everything is read and drawn first, then written atomically under the
// report folder, so bad input writes nothing:
//   OUT/index.html, OUT/<specimen>/trials/<trial>.svg,
//   OUT/<specimen>/history.svg, OUT/<specimen>/profile.svg (calibrations),
//   OUT/trials/<trial>.svg (a simulation's folder; trial files beside fits
//   are not reported, with a warning), OUT/<site>/<trial>.svg (indentation).
// Names reach the HTML escaped, in URLs percent-encoded.
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

namespace tessera {

// Bad or unreadable results: the file (and line) in the message.
class ReportInputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A trial CSV as `tessera simulate` and calibrate's trials/ write it.
struct TrialCurves {
  std::string file;
  bool synthetic = false;                 // "# synthetic: true" in its header
  std::vector<std::string> comments;      // '#' lines, without the '#'
  std::vector<std::string> columns;       // the header's names
  std::vector<std::vector<double>> values;  // values[column][row]
  // The column's values; empty when there is no such column.
  const std::vector<double>& Column(const std::string& name) const;
};

// @throws ReportInputError (file:line) for a missing header or a required
// column missing from it, a row whose cell count differs from the
// header's, or a cell that is not a number.
TrialCurves ReadTrialCurvesCsv(const std::string& path,
                               const std::vector<std::string>& required = {"time_s", "force_N",
                                                                           "displacement_mm"});
// The same from a stream; `path` names it in messages.
TrialCurves ParseTrialCurvesCsv(std::istream& in, const std::string& path,
                                const std::vector<std::string>& required = {"time_s", "force_N",
                                                                            "displacement_mm"});

// The trial figure (see above); title at the top.
std::string TrialFigureSvg(const TrialCurves& curves, const std::string& title);

struct ReportOptions {
  std::string results_dir;  // what calibrate or simulate wrote (--out)
  std::string out_dir;      // the report; empty: results_dir + "/report"
};

struct ReportSummary {
  int fits = 0;               // specimens with a fit.json
  int trial_figures = 0;      // trial figures drawn (indentation's included)
  int indentation_trials = 0; // of which indentation runs
  std::vector<std::string> warnings;  // e.g. a fit without its curves
  std::string index_file;     // OUT/index.html
};

// @throws ReportInputError when results_dir holds neither a fit.json in a
// subfolder, nor a trial CSV, nor an indentation site's folder, when a file
// in it is malformed (file and line), or when the report folder is a file
// or a fit's or site's folder; std::runtime_error when the report cannot
// be written. Folders of trial files that are neither a fit's nor a site's
// are left out with a warning.
ReportSummary WriteResultsReport(const ReportOptions& options);

}  // namespace tessera
