#include "io/results_report.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "io/atomic_file.h"
#include "io/specimen_yaml.h"
#include "io/svg_plot.h"
#include "io/yaml_file.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
// Colours: measured data black, the model blue, residuals red; the starts
// of a fit cycle through the rest.
constexpr const char* kMeasuredColor = "#000000";
constexpr const char* kModelColor = "#1f77b4";
constexpr const char* kResidualColor = "#d62728";
constexpr const char* kForceColor = "#555555";
constexpr const char* kStartColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd",
                                        "#8c564b", "#e377c2", "#7f7f7f", "#17becf"};


std::vector<std::string> SplitCells(const std::string& line, char sep) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, sep)) cells.push_back(cell);
  if (!line.empty() && line.back() == sep) cells.push_back("");
  return cells;
}

// Spaces and tabs around a CSV cell or line; the '\r' of CRLF files.
std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  size_t i = 0;
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  return s.substr(i);
}

// A TSV line without its line end (its empty last cell is a cell).
std::string WithoutLineEnd(std::string s) {
  if (!s.empty() && s.back() == '\r') s.pop_back();
  return s;
}

// A number cell; false when it is not one (an empty cell is not). A value
// below the smallest normal double reads as what strtod gives (subnormal or
// zero), not as an error.
bool ParseNumber(const std::string& cell, double* v) {
  const std::string c = Trim(cell);
  if (c.empty()) return false;
  if (c == "nan" || c == "NaN" || c == "failed") {
    *v = kNan;
    return true;
  }
  errno = 0;
  char* end = nullptr;
  *v = std::strtod(c.c_str(), &end);
  if (end != c.c_str() + c.size()) return false;
  return errno != ERANGE || std::abs(*v) < 1.0;  // underflow is a number, overflow is not
}

double Num(const YAML::Node& n) {
  if (!n || !n.IsScalar()) return kNan;
  double v = kNan;
  return ParseNumber(n.Scalar(), &v) ? v : kNan;
}

// n[key], or a null node when n is not a map or has no such key (yaml-cpp
// throws on a lookup in a node that does not exist, so chains go through here).
YAML::Node Child(const YAML::Node& n, const char* key) {
  if (!n || !n.IsMap()) return YAML::Node();
  const YAML::Node c = n[key];
  return c ? c : YAML::Node();
}

// The items of a sequence (none when n is not one).
std::vector<YAML::Node> Items(const YAML::Node& n) {
  std::vector<YAML::Node> items;
  if (n && n.IsSequence())
    for (const YAML::Node& i : n) items.push_back(i);
  return items;
}

std::string Str(const YAML::Node& n) { return n && n.IsScalar() ? n.Scalar() : std::string(); }

bool Bool(const YAML::Node& n) { return n && n.IsScalar() && n.Scalar() == "true"; }

std::string Cell(double v, const char* format = "%.4g") {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

std::string Html(const std::string& s) { return EscapeXml(s); }

// `text` with every byte that `keep` refuses written as `mark` and its two
// hex digits.
template <typename Keep>
std::string HexEscaped(const std::string& text, char mark, Keep keep) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (keep(c)) {
      out += ch;
    } else {
      out += mark;
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

// A relative path for an href or src: every byte but the unreserved ones
// and '/' percent-encoded ('#', '%', spaces and quotes in a folder's name
// would otherwise cut or change the URL).
std::string UrlPath(const std::string& path) {
  return HexEscaped(path, '%', [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/';
  });
}

// `target` relative to the folder `from` (the report's index.html), or
// its whole path where no relative one exists.
std::string Relative(const fs::path& target, const fs::path& from) {
  std::error_code ec;
  const fs::path r = fs::relative(fs::absolute(target), fs::absolute(from), ec);
  return ec || r.empty() ? target.generic_string() : r.generic_string();
}

// An HTML id for a specimen: "fit-" and its name's letters, digits and
// '-', every other byte as _XX (hex; '_' itself too), so distinct names
// keep distinct ids.
std::string HtmlId(const std::string& name) {
  return "fit-" + HexEscaped(name, '_', [](unsigned char c) { return std::isalnum(c) || c == '-'; });
}

// Filesystem calls on the results: their errors are bad input.
template <typename F>
auto Filesystem(const std::string& what, F f) {
  try {
    return f();
  } catch (const fs::filesystem_error& e) {
    throw ReportInputError(what + ": " + e.what());
  }
}

// A JSON file (JSON is YAML) through the loaders' reader (io/yaml_file.h:
// a folder is not a file, a key given twice is refused), its failures as
// this report's bad input, file and line in the message.
YAML::Node LoadJson(const std::string& path) {
  try {
    return LoadYamlFile(path);
  } catch (const SpecimenYamlError& e) {
    throw ReportInputError(e.what());
  }
}

// The trial files of a folder: <name>.csv with a <name>.json beside it
// (what WriteTrialExport writes), sorted by name.
std::vector<std::string> TrialNames(const fs::path& folder) {
  return Filesystem(folder.string(), [&] {
    std::vector<std::string> names;
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return names;
    for (const auto& e : fs::directory_iterator(folder)) {
      if (!e.is_regular_file() || e.path().extension() != ".csv") continue;
      const fs::path json = fs::path(e.path()).replace_extension(".json");
      if (fs::is_regular_file(json)) names.push_back(e.path().stem().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  });
}

// The style of start k (0-based): a colour, dashed in every second cycle.
void StartStyle(size_t k, PlotSeries* s) {
  constexpr size_t n = sizeof(kStartColors) / sizeof(kStartColors[0]);
  s->color = kStartColors[k % n];
  s->dashed = (k / n) % 2 == 1;
}

// Figure of the cost over the simulations spent, one series per start.
std::string HistorySvg(const std::string& history_file, const std::string& title) {
  std::ifstream in(history_file);
  std::string line;
  if (!in || !std::getline(in, line)) throw ReportInputError(history_file + ":1: no header");
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 byte-order mark
  const std::vector<std::string> header = SplitCells(WithoutLineEnd(line), '\t');
  auto column = [&](const char* name) -> size_t {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end())
      throw ReportInputError(history_file + ":1: no column '" + std::string(name) + "'");
    return static_cast<size_t>(it - header.begin());
  };
  const size_t c_start = column("start"), c_accepted = column("accepted"), c_cost = column("cost_mm2"),
               c_sims = column("simulations");
  std::map<long, PlotSeries> starts;
  for (int row = 2; std::getline(in, line); ++row) {
    line = WithoutLineEnd(line);
    if (Trim(line).empty()) continue;
    const std::vector<std::string> cells = SplitCells(line, '\t');
    const std::string where = history_file + ":" + std::to_string(row) + ": ";
    if (cells.size() != header.size())
      throw ReportInputError(where + std::to_string(cells.size()) + " cells, the header has " +
                             std::to_string(header.size()));
    double start = 0, accepted = 0, cost = 0, sims = 0;
    if (!ParseNumber(cells[c_start], &start) || !ParseNumber(cells[c_accepted], &accepted) ||
        !ParseNumber(cells[c_cost], &cost) || !ParseNumber(cells[c_sims], &sims))
      throw ReportInputError(where + "not a number");
    if (!(start >= 1 && start <= 1e6 && start == std::floor(start)))
      throw ReportInputError(where + "start '" + Trim(cells[c_start]) + "' is not a whole number >= 1");
    if (accepted != 1.0) continue;  // rejected steps and failed candidates
    PlotSeries& s = starts[static_cast<long>(start)];
    s.x.push_back(sims);
    s.y.push_back(cost);
  }
  PlotPanel p;
  p.title = title;
  p.x_label = "simulations";
  p.y_label = "cost (mm^2)";
  p.log_y = true;
  size_t k = 0;
  for (auto& [start, s] : starts) {
    s.label = "start " + std::to_string(start);
    StartStyle(k++, &s);
    s.markers = true;
    p.series.push_back(std::move(s));
  }
  return PlotToSvg({p});
}

std::string ProfileSvg(const YAML::Node& profile, const std::string& title) {
  PlotPanel p;
  p.title = title;
  p.x_label = "K_theta / optimum (T_z scaled by the trade-off)";
  p.y_label = "cost (mm^2)";
  p.log_y = true;
  PlotSeries s;
  s.label = "cost";
  s.markers = true;
  const std::vector<YAML::Node> k = Items(Child(profile, "k_theta_factor")),
                                c = Items(Child(profile, "cost_mm2"));
  for (size_t i = 0; i < k.size() && i < c.size(); ++i) {
    s.x.push_back(Num(k[i]));
    s.y.push_back(Num(c[i]));
  }
  p.series.push_back(std::move(s));
  return PlotToSvg({p});
}

// The rows of a trial's errors for the tables.
struct TrialRow {
  std::string trial, role;
  bool ok = true, synthetic = false;
  double rmse = kNan, nrms = kNan, max_measured = kNan, max_simulated = kNan, floor = kNan;
  std::string figure;  // relative to the report
};

std::string TrialTable(const std::vector<TrialRow>& rows) {
  std::string h =
      "<table><tr><th>trial</th><th>role</th><th>RMSE (mm)</th><th>NRMS</th><th>max measured "
      "(mm)</th><th>max model (mm)</th><th>noise floor (mm)</th><th>RMSE / floor</th></tr>\n";
  for (const TrialRow& r : rows) {
    h += "<tr><td>" + Html(r.trial) + (r.synthetic ? " <span class=\"syn\">synthetic</span>" : "") +
         "</td><td>" + Html(r.role) + "</td><td>" + (r.ok ? Cell(r.rmse) : "failed") + "</td><td>" +
         Cell(r.nrms) + "</td><td>" + Cell(r.max_measured) + "</td><td>" + Cell(r.max_simulated) +
         "</td><td>" + Cell(r.floor) + "</td><td>" +
         Cell(r.floor > 0 ? r.rmse / r.floor : kNan, "%.3f") + "</td></tr>\n";
  }
  return h + "</table>\n";
}

std::string Figure(const std::string& relative, const std::string& caption) {
  return "<figure><img src=\"" + Html(UrlPath(relative)) + "\" alt=\"" + Html(caption) +
         "\"><figcaption>" + Html(caption) + "</figcaption></figure>\n";
}

std::string List(const YAML::Node& items) {
  const std::vector<YAML::Node> list = Items(items);
  if (list.empty()) return "none";
  std::string s;
  for (size_t i = 0; i < list.size(); ++i) s += (i ? "; " : "") + Html(Str(list[i]));
  return s;
}

const char kStyle[] =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;margin:0.5em 0 1em}td,th{border:1px solid #bbb;padding:2px 6px;"
    "text-align:right;font-size:13px}th{background:#f0f0f0}td:first-child{text-align:left}"
    "figure{margin:0.5em 0}img{max-width:100%}figcaption{font-size:12px;color:#555}"
    ".syn{background:#fff3c4;border:1px solid #d9b400;padding:0 4px;font-size:11px}"
    ".bad{color:#b00000}";

const char kSyntheticBadge[] = " <span class=\"syn\">synthetic</span>";

}  // namespace

const std::vector<double>& TrialCurves::Column(const std::string& name) const {
  static const std::vector<double> kEmpty;
  const auto it = std::find(columns.begin(), columns.end(), name);
  return it == columns.end() ? kEmpty : values[it - columns.begin()];
}

TrialCurves ReadTrialCurvesCsv(const std::string& path, const std::vector<std::string>& required) {
  std::error_code ec;
  std::ifstream in(path);
  if (!fs::is_regular_file(path, ec) || !in) throw ReportInputError(path + ": cannot read");
  return ParseTrialCurvesCsv(in, path, required);
}

TrialCurves ParseTrialCurvesCsv(std::istream& in, const std::string& path,
                                const std::vector<std::string>& required) {
  TrialCurves c;
  c.file = path;
  std::string line;
  int row = 0;
  while (std::getline(in, line)) {
    ++row;
    if (row == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 byte-order mark
    line = Trim(line);
    if (line.empty()) continue;
    if (line[0] == '#') {
      const std::string text = Trim(line.substr(1));
      if (text == "synthetic: true") c.synthetic = true;
      c.comments.push_back(text);
      continue;
    }
    const std::vector<std::string> cells = SplitCells(line, ',');
    if (c.columns.empty()) {
      for (const std::string& cell : cells) {
        double unused;
        if (ParseNumber(cell, &unused))
          throw ReportInputError(path + ":" + std::to_string(row) + ": a number where the header should be");
        c.columns.push_back(Trim(cell));
      }
      c.values.assign(c.columns.size(), {});
      continue;
    }
    if (cells.size() != c.columns.size())
      throw ReportInputError(path + ":" + std::to_string(row) + ": " + std::to_string(cells.size()) +
                             " cells, the header has " + std::to_string(c.columns.size()));
    for (size_t k = 0; k < cells.size(); ++k) {
      double v;
      if (!ParseNumber(cells[k], &v))
        throw ReportInputError(path + ":" + std::to_string(row) + ": column '" + c.columns[k] +
                               "': '" + Trim(cells[k]) + "' is not a number");
      c.values[k].push_back(v);
    }
  }
  if (c.columns.empty()) throw ReportInputError(path + ": no header");
  for (const std::string& name : required)
    if (std::find(c.columns.begin(), c.columns.end(), name) == c.columns.end())
      throw ReportInputError(path + ": no column '" + name + "'");
  return c;
}

std::string TrialFigureSvg(const TrialCurves& curves, const std::string& title) {
  const std::vector<double>& t = curves.Column("time_s");
  const std::vector<double>& measured = curves.Column("measured_displacement_mm");
  const std::string suffix = curves.synthetic ? " (synthetic experiment)" : "";
  PlotPanel force;
  force.title = title + suffix;
  force.y_label = "force (N)";
  force.series.push_back({"applied", t, curves.Column("force_N"), kForceColor});
  PlotPanel displacement;
  displacement.title = "displacement";
  displacement.y_label = "displacement (mm)";
  if (!measured.empty())
    displacement.series.push_back({curves.synthetic ? "measured (synthetic)" : "measured", t, measured,
                                   kMeasuredColor});
  displacement.series.push_back({"model", t, curves.Column("displacement_mm"), kModelColor,
                                 !measured.empty()});
  std::vector<PlotPanel> panels = {force, displacement};
  if (!curves.Column("residual_mm").empty()) {
    PlotPanel residual;
    residual.title = "residual (model - measured)";
    residual.y_label = "residual (mm)";
    residual.zero_line = true;
    residual.series.push_back({"", t, curves.Column("residual_mm"), kResidualColor});
    panels.push_back(residual);
  }
  panels.back().x_label = "time (s)";
  PlotLayout layout;
  layout.panel_height = 230.0;
  return PlotToSvg(panels, layout);
}

namespace {

// The indentation trials of the sites' folders (`tessera indent --out DIR`:
// DIR/<site>/<trial>.{csv,json}, the JSON naming its "site"): a figure of
// each (the load over the depth, the thesis's measured point beside it;
// the depth over time) and a table of the runs, their moduli and fitted
// stiffness. Figures go to files as <site>/<trial>.svg.
std::string IndentationSection(const fs::path& results, const fs::path& out,
                               const std::vector<std::string>& sites,
                               std::vector<std::pair<std::string, std::string>>* files,
                               ReportSummary* summary) {
  std::string table =
      "<h2>Indentation</h2>\n<table><tr><th>site</th><th>trial</th><th>status</th><th>R (mm)</th><th>h "
      "(mm)</th><th>final depth (mm)</th><th>thesis depth (mm)</th><th>Hertz model / thesis (MPa)</th>"
      "<th>Waters model / thesis (MPa)</th><th>k of the run (N/mm^e)</th><th>e</th><th>k fit: status, "
      "k (N/mm^e)</th></tr>\n";
  std::string figures;
  for (const std::string& site : sites) {
    const fs::path folder = results / site;
    for (const std::string& trial : TrialNames(folder)) {
      const std::string json_file = (folder / (trial + ".json")).string();
      const YAML::Node j = LoadJson(json_file);
      if (Str(Child(j, "site")).empty()) {
        summary->warnings.push_back(json_file + ": not an indentation run (no 'site'), not reported");
        continue;
      }
      const std::string csv_file = (folder / (trial + ".csv")).string();
      const TrialCurves c = ReadTrialCurvesCsv(csv_file, {"time_s", "force_N", "depth_mm"});
      const YAML::Node moduli = Child(j, "moduli"), fit = Child(j, "stiffness_fit");
      const YAML::Node model = Child(moduli, "model"), thesis = Child(moduli, "thesis");
      const std::string status = Str(Child(j, "status"));
      const std::string fit_status = Str(Child(fit, "status"));
      table += "<tr><td>" + Html(site) + "</td><td>" + Html(trial) + "</td><td" +
               (status == "completed" ? "" : " class=\"bad\"") + ">" + Html(status) + "</td><td>" +
               Cell(Num(Child(j, "indenter_radius_mm"))) + "</td><td>" +
               Cell(Num(Child(Child(j, "layer"), "thickness_mm"))) + "</td><td>" +
               Cell(Num(Child(j, "final_depth_mm"))) + "</td><td>" + Cell(Num(Child(thesis, "depth_mm"))) +
               "</td><td>" + Cell(Num(Child(model, "hertz_MPa"))) + " / " + Cell(Num(Child(thesis, "hertz_MPa"))) +
               "</td><td>" + Cell(Num(Child(model, "waters_MPa"))) + " / " +
               Cell(Num(Child(thesis, "waters_MPa"))) + "</td><td>" +
               Cell(Num(Child(Child(j, "contact"), "stiffness_N_per_mm_pow"))) + "</td><td>" +
               Cell(Num(Child(Child(j, "contact"), "exponent"))) + "</td><td>" +
               (fit_status.empty() ? "not fitted"
                                   : Html(fit_status) + ", " + Cell(Num(Child(fit, "stiffness_N_per_mm_pow")))) +
               "</td></tr>\n";
      PlotPanel load;
      load.title = site + " / " + trial + ": load over depth";
      load.x_label = "depth (mm)";
      load.y_label = "force (N)";
      load.series.push_back({"model", c.Column("depth_mm"), c.Column("force_N"), kModelColor});
      const double depth = Num(Child(thesis, "depth_mm")), force = Num(Child(thesis, "load_N"));
      if (std::isfinite(depth) && std::isfinite(force)) {
        PlotSeries measured{"thesis (Table 11)", {depth}, {force}, kMeasuredColor};
        measured.markers = true;
        load.series.push_back(measured);
      }
      PlotPanel over_time;
      over_time.title = "depth";
      over_time.x_label = "time (s)";
      over_time.y_label = "depth (mm)";
      over_time.series.push_back({"", c.Column("time_s"), c.Column("depth_mm"), kModelColor});
      const std::string rel = site + "/" + trial + ".svg";
      files->emplace_back(rel, PlotToSvg({load, over_time}));
      figures += Figure(rel, site + " / " + trial + ": the indenter's load over its depth, and the depth over time");
      ++summary->trial_figures;
      ++summary->indentation_trials;
    }
  }
  table += "</table>\n";
  // Written by the last `tessera indent --fit-stiffness` in the folder; a
  // run without it removes the table (cli/main.cc), so a table here is that
  // of the trials' current JSONs.
  if (fs::is_regular_file(results / "stiffness_fit.md")) {
    // Relative to the report's index.html, wherever --out put it.
    table += "<p>The stiffness fits over the sites, with their mean and median: <a href=\"" +
             Html(UrlPath(Relative(results / "stiffness_fit.md", out))) + "\">stiffness_fit.md</a>.</p>\n";
  }
  return table + figures;
}

}  // namespace

ReportSummary WriteResultsReport(const ReportOptions& options) {
  const fs::path results = fs::path(options.results_dir).lexically_normal();
  std::error_code ec;
  if (!fs::is_directory(results, ec))
    throw ReportInputError(options.results_dir + ": not a folder of results");
  const fs::path out = options.out_dir.empty() ? results / "report" : fs::path(options.out_dir);
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw ReportInputError(out.string() + ": exists and is not a folder (give another --out)");
  // What the report is built from: fits in subfolders, trial exports at the top.
  const std::vector<std::string> fits = Filesystem(results.string(), [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(results)) {
      if (!e.is_directory() || !fs::exists(e.path() / "fit.json")) continue;
      std::error_code same_ec;
      if (fs::equivalent(e.path(), out, same_ec))
        throw ReportInputError(out.string() + ": the report would overwrite the results of " +
                               e.path().filename().string() + " (give another --out)");
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  });
  const std::vector<std::string> top_trials = TrialNames(results);
  // Indentation sites: subfolders without a fit whose trial files name a site.
  // A folder of trial files that names no site is left out with a warning
  // (a simulation's --out inside DIR, say), as is one whose JSON is not
  // readable: they are not this report's.
  std::vector<std::string> discovery_warnings;
  const std::vector<std::string> sites = Filesystem(results.string(), [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(results)) {
      if (!e.is_directory() || fs::exists(e.path() / "fit.json")) continue;
      const std::vector<std::string> trials = TrialNames(e.path());
      if (trials.empty()) continue;
      bool site = false;
      for (const std::string& t : trials) {
        try {
          site = site || !Str(Child(LoadJson((e.path() / (t + ".json")).string()), "site")).empty();
        } catch (const ReportInputError&) {
        }
      }
      if (!site) {
        discovery_warnings.push_back(e.path().string() +
                                     ": trial files of neither a fit nor an indentation site, not reported");
        continue;
      }
      std::error_code same_ec;
      if (fs::equivalent(e.path(), out, same_ec))
        throw ReportInputError(out.string() + ": the report would overwrite the runs of " +
                               e.path().filename().string() + " (give another --out)");
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  });
  if (fits.empty() && top_trials.empty() && sites.empty())
    throw ReportInputError(options.results_dir +
                           ": no results to report (neither <specimen>/fit.json from `tessera "
                           "calibrate`, <trial>.csv and .json from `tessera simulate`, nor "
                           "<site>/<trial>.csv and .json from `tessera indent`)");

  ReportSummary summary;
  summary.warnings = discovery_warnings;
  // Everything is read and drawn first, then written: bad input writes nothing.
  std::vector<std::pair<std::string, std::string>> files;  // relative path, text
  std::string body, overview;

  // Trial figures of one folder of exports as <sub>/<trial>.svg, with their rows.
  auto draw_trials = [&](const fs::path& folder, const std::string& sub) {
    std::vector<TrialRow> rows;
    for (const std::string& name : TrialNames(folder)) {
      const TrialCurves curves =
          ReadTrialCurvesCsv((folder / (name + ".csv")).string(), {"time_s", "force_N", "displacement_mm"});
      const YAML::Node j = LoadJson((folder / (name + ".json")).string());
      TrialRow r;
      r.trial = name;
      r.synthetic = curves.synthetic || Bool(Child(j, "synthetic"));
      r.ok = Str(Child(j, "status")) == "completed";
      const YAML::Node errors = Child(j, "errors");
      r.rmse = Num(Child(errors, "rmse_mm"));
      r.nrms = Num(Child(errors, "nrms"));
      r.max_measured = Num(Child(errors, "max_measured_displacement_mm"));
      r.max_simulated = Num(Child(j, "max_displacement_mm"));
      r.floor = Num(Child(errors, "noise_floor_mm"));
      const std::string specimen = Str(Child(j, "specimen"));
      // The set's name, or its file's name (a path would not fit the figure).
      const std::string set = fs::path(Str(Child(j, "parameter_set"))).filename().string();
      const std::string title = (specimen.empty() ? "" : specimen + " / ") + name + " (" + set + ")";
      r.figure = sub + "/" + name + ".svg";
      files.emplace_back(r.figure, TrialFigureSvg(curves, title));
      ++summary.trial_figures;
      rows.push_back(r);
    }
    return rows;
  };

  if (!fits.empty()) {
    overview +=
        "<h2>Calibrations</h2>\n<table><tr><th>specimen</th><th>termination</th><th>initial cost "
        "(mm^2)</th><th>final cost (mm^2)</th><th>iterations</th><th>simulations</th><th>wall "
        "(s)</th><th>seed</th><th>fit RMSE (mm)</th><th>validation RMSE (mm)</th></tr>\n";
  }
  for (const std::string& specimen : fits) {
    const fs::path dir = results / specimen;
    const std::string fit_file = (dir / "fit.json").string();
    const YAML::Node fit = LoadJson(fit_file);
    const std::string termination = Str(Child(fit, "termination"));
    if (termination.empty())
      throw ReportInputError(fit_file + ": not a fit.json of `tessera calibrate` (no 'termination')");
    ++summary.fits;
    // The curves at the optimum (trials/), drawn to <specimen>/trials/; the
    // errors in the tables are fit.json's (the curves' files agree).
    std::map<std::string, std::string> figures;
    bool synthetic = false, any_curves = false;
    const fs::path trials_dir = dir / "trials";
    if (!TrialNames(trials_dir).empty()) {
      any_curves = true;
      for (const TrialRow& r : draw_trials(trials_dir, specimen + "/trials")) {
        figures[r.trial] = r.figure;
        synthetic |= r.synthetic;
      }
    } else if (termination != "failed") {
      summary.warnings.push_back(specimen + ": no curves at the optimum (" + trials_dir.string() +
                                 "; `tessera simulate` with its optimized_set.yaml writes them)");
    }
    // Whether the experiments are synthetic is known from the curves' files
    // only (fit.json does not say).
    const std::string label = synthetic ? " (synthetic experiments)" : "";
    std::vector<TrialRow> rows;
    std::string fit_rmse, validation_rmse;
    for (const YAML::Node& t : Items(Child(fit, "trials"))) {
      TrialRow r;
      r.trial = Str(Child(t, "trial"));
      r.role = Str(Child(t, "role"));
      r.ok = Bool(Child(t, "ok"));
      r.rmse = Num(Child(t, "rmse_mm"));
      r.nrms = Num(Child(t, "nrms"));
      r.max_measured = Num(Child(t, "max_measured_displacement_mm"));
      r.max_simulated = Num(Child(t, "max_simulated_displacement_mm"));
      r.floor = Num(Child(t, "noise_floor_mm"));
      r.synthetic = synthetic;
      std::string& cell = r.role == "fit" ? fit_rmse : validation_rmse;
      cell += (cell.empty() ? "" : ", ") + (r.ok ? Cell(r.rmse) : std::string("failed"));
      rows.push_back(r);
    }
    const bool failed = termination == "failed";
    const std::string id = HtmlId(specimen);
    overview += "<tr><td><a href=\"#" + id + "\">" + Html(specimen) + "</a>" +
                (synthetic ? kSyntheticBadge : "") + "</td><td" + (failed ? " class=\"bad\"" : "") +
                ">" + Html(termination) + "</td><td>" + Cell(Num(Child(fit, "initial_cost_mm2"))) +
                "</td><td>" + Cell(Num(Child(fit, "final_cost_mm2"))) + "</td><td>" +
                Html(Str(Child(fit, "iterations"))) + "</td><td>" + Html(Str(Child(fit, "simulations"))) +
                "</td><td>" + Cell(Num(Child(fit, "wall_time_s")), "%.1f") + "</td><td>" +
                Html(Str(Child(fit, "seed"))) + "</td><td>" + (fit_rmse.empty() ? "&ndash;" : fit_rmse) +
                "</td><td>" + (validation_rmse.empty() ? "&ndash;" : validation_rmse) + "</td></tr>\n";

    body += "<h2 id=\"" + id + "\">" + Html(specimen) + (synthetic ? kSyntheticBadge : "") + "</h2>\n";
    if (!any_curves && !failed)
      body += "<p class=\"bad\">No curves at the optimum (no " + Html(specimen) +
              "/trials/). <code>tessera simulate SPECIMEN.yaml --params " + Html(specimen) +
              "/optimized_set.yaml --out " + Html(specimen) +
              "/trials</code>, with the fit's <code>--time-step</code>, <code>--rest</code>, "
              "<code>--fold-friction</code> and <code>--effect</code>, writes them.</p>\n";
    body += "<p>Termination: <b" + std::string(failed ? " class=\"bad\"" : "") + ">" + Html(termination) +
            "</b> &mdash; " + Html(Str(Child(fit, "message"))) + "<br>Seed " + Html(Str(Child(fit, "seed"))) +
            ", " + Html(Str(Child(fit, "simulations"))) + " simulations, " +
            Html(Str(Child(fit, "iterations"))) + " iterations, time step " +
            Html(Str(Child(fit, "time_step_s"))) + " s, iDisps " + Html(Str(Child(fit, "idisps"))) + ".</p>\n";
    body += "<table><tr><th>parameter</th><th>unit</th><th>initial</th><th>optimized</th><th>95 % "
            "interval</th><th>rel. std. error</th><th>bounds</th><th>note</th></tr>\n";
    for (const YAML::Node& p : Items(Child(fit, "parameters"))) {
      const std::string note =
          Bool(Child(p, "frozen")) ? "frozen" : (Bool(Child(p, "at_bound")) ? "at a bound" : "");
      body += "<tr><td>" + Html(Str(Child(p, "name"))) + "</td><td>" + Html(Str(Child(p, "unit"))) +
              "</td><td>" + Cell(Num(Child(p, "initial"))) + "</td><td>" + Cell(Num(Child(p, "optimized"))) +
              "</td><td>" + Cell(Num(Child(p, "ci95_low"))) + " &ndash; " + Cell(Num(Child(p, "ci95_high"))) +
              "</td><td>" + Cell(Num(Child(p, "relative_standard_error")), "%.3g") + "</td><td>" +
              Cell(Num(Child(p, "lower"))) + " &ndash; " + Cell(Num(Child(p, "upper"))) + "</td><td>" + note +
              "</td></tr>\n";
    }
    body += "</table>\n";
    const YAML::Node identifiability = Child(fit, "identifiability");
    const std::string caveat = Str(Child(identifiability, "caveat"));
    body += "<p>Undetermined: " + List(Child(identifiability, "undetermined")) + "<br>Correlated pairs: " +
            List(Child(identifiability, "correlated_pairs")) + "<br>Flat directions: " +
            List(Child(identifiability, "flat_directions")) +
            (caveat.empty() ? "" : "<br>Caveat: " + Html(caveat)) + "</p>\n";
    body += TrialTable(rows);
    // The specimen's other files beside its fit, linked where they exist.
    std::string links;
    for (const char* file : {"fit.json", "optimized_set.yaml", "history.tsv", "diagnosis.md", "doe.json"})
      if (fs::exists(dir / file))
        links += std::string(links.empty() ? "" : ", ") + "<a href=\"" +
                 Html(UrlPath(Relative(dir / file, out))) + "\">" + file + "</a>";
    if (!links.empty()) body += "<p>Files: " + links + ".</p>\n";
    for (const TrialRow& r : rows)
      if (figures.count(r.trial))
        body += Figure(figures[r.trial], specimen + " / " + r.trial + " (" + r.role + ") at the optimum" + label);
    if (fs::exists(dir / "history.tsv")) {
      const std::string rel = specimen + "/history.svg";
      files.emplace_back(rel, HistorySvg((dir / "history.tsv").string(),
                                         specimen + ": cost of each accepted step" + label));
      body += Figure(rel, specimen + ": the cost over the simulations spent, per start" + label);
    }
    const YAML::Node profile = Child(fit, "k_theta_t_z_profile");
    if (!Items(Child(profile, "cost_mm2")).empty()) {
      const std::string rel = specimen + "/profile.svg";
      files.emplace_back(rel, ProfileSvg(profile, specimen + ": cost along the K_theta-T_z trade-off" + label));
      body += Figure(rel, specimen + ": the cost profile along the K_theta-T_z trade-off" + label);
    }
  }
  if (!fits.empty()) {
    overview += "</table>\n";
    std::string links;
    for (const char* file : {"summary.md", "summary.csv", "nominal.md", "nominal_sets.csv", "nominal.csv", "doe_vs_ceres.md"})
      if (fs::exists(results / file))
        links += std::string(links.empty() ? "" : ", ") + "<a href=\"" +
                 Html(UrlPath(Relative(results / file, out))) + "\">" + file + "</a>";
    if (!links.empty())
      overview += "<p>Tables over the batch (thesis Tables 4-10; the DOE against Ceres): " + links + ".</p>\n";
  }
  if (!top_trials.empty() && !fits.empty()) {
    summary.warnings.push_back(options.results_dir +
                               ": its trial files are not reported beside its fits (report a "
                               "simulation's folder on its own)");
  } else if (!top_trials.empty()) {
    const std::vector<TrialRow> rows = draw_trials(results, "trials");
    body += "<h2>Simulated trials</h2>\n" + TrialTable(rows);
    for (const TrialRow& r : rows)
      body += Figure(r.figure, r.trial + (r.synthetic ? " (synthetic experiment)" : ""));
  }
  if (!sites.empty()) body += IndentationSection(results, out, sites, &files, &summary);
  const std::string name = results.filename().empty() ? results.string() : results.filename().string();
  std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Tessera report: " +
                     Html(name) + "</title><style>" + kStyle +
                     "</style></head><body>\n<h1>Tessera report</h1>\n<p>Results: " +
                     Html(options.results_dir) +
                     ". Figures: SVG beside this file. Errors in mm over each trial's compared "
                     "samples (thesis Table 8); costs 1/2 sum r^2 in mm^2.</p>\n";
  for (const std::string& w : summary.warnings) html += "<p class=\"bad\">" + Html(w) + "</p>\n";
  html += overview + body + "</body></html>\n";
  files.emplace_back("index.html", html);

  for (const auto& [relative, text] : files) {
    const fs::path path = out / relative;
    MakeDirectories(path.parent_path().string());
    RemoveOrphanedTemporaries(path.parent_path().string());
    WriteFileAtomically(path.string(), text);
  }
  summary.index_file = (out / "index.html").string();
  return summary;
}

}  // namespace tessera
