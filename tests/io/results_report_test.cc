#include "io/results_report.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

namespace tessera {
namespace fs = std::filesystem;
namespace {

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Trial files as WriteTrialExport writes them (io/simulation_export.cc):
// the CSV at the data's sample times and the JSON beside it.
void WriteTrial(const fs::path& dir, const std::string& trial, double rmse_mm) {
  fs::create_directories(dir);
  std::ofstream(dir / (trial + ".csv"))
      << "# synthetic: true\n# tessera simulate: specimen s, trial " << trial
      << ", parameters /somewhere/optimized_set.yaml\n"
      << "time_s,force_N,displacement_mm,measured_displacement_mm,residual_mm\n"
      << "0.0000,4,0.8,0.801,-0.001\n0.0100,5,0.9,0.898,0.002\n0.0200,6,1.0,1.0,0\n";
  std::ofstream(dir / (trial + ".json"))
      << "{\"specimen\": \"s\", \"trial\": \"" << trial
      << "\", \"synthetic\": true, \"parameter_set\": \"/somewhere/optimized_set.yaml\", "
         "\"status\": \"completed\", \"max_displacement_mm\": 1.0, \"errors\": {\"rmse_mm\": "
      << rmse_mm << ", \"nrms\": 0.0015, \"max_measured_displacement_mm\": 1.0, \"noise_floor_mm\": 0.0014}}\n";
}

class ResultsReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("tessera_report_test." + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  // A calibration's folder for specimen `name` as `tessera calibrate`
  // writes it (the keys the report reads), with or without its curves.
  void WriteFit(const std::string& name, bool with_trials) {
    const fs::path dir = root_ / "cal" / name;
    fs::create_directories(dir);
    std::ofstream(dir / "fit.json") << R"({"specimen": ")" << name << R"(", "termination": "converged",
 "message": "Function tolerance reached", "iterations": 12, "simulations": 321, "wall_time_s": 40.5,
 "seed": 18446744073709551557, "time_step_s": 0.02, "idisps": "fitted",
 "initial_cost_mm2": 664.8, "final_cost_mm2": 0.004087,
 "parameters": [{"name": "k_theta", "unit": "N/mm", "initial": 408, "optimized": 313.72,
   "lower": 4.08, "upper": 12240, "frozen": false, "at_bound": false,
   "relative_standard_error": 0.01, "ci95_low": 307.6, "ci95_high": 320.0},
  {"name": "t_z", "unit": "N*mm/deg", "initial": 5, "optimized": 5, "lower": 0.05, "upper": 150,
   "frozen": true, "at_bound": false, "relative_standard_error": null, "ci95_low": null, "ci95_high": null}],
 "trials": [{"trial": "sine", "role": "fit", "ok": true, "rmse_mm": 0.00203, "nrms": 0.0013,
   "max_measured_displacement_mm": 1.58, "max_simulated_displacement_mm": 1.58, "noise_floor_mm": 0.002},
  {"trial": "ramp", "role": "validate", "ok": false, "rmse_mm": null}],
 "identifiability": {"undetermined": ["k_rz", "t_theta"], "correlated_pairs": ["k_theta_z ~ k_z: +0.966"],
   "flat_directions": [], "caveat": ""},
 "k_theta_t_z_profile": {"k_theta_factor": [0.5, 1, 2], "t_z_factor": [2, 1, 0.5], "cost_mm2": [72.2, 0.0075, 145]}}
)";
    std::ofstream(dir / "history.tsv")
        << "start\titeration\taccepted\tcost_mm2\trmse_mm\tsimulations\n"
        << "1\t0\t1\t664.8\t0.82\t14\n1\t1\t0\tfailed\tfailed\t28\n1\t2\t1\t0.004\t0.002\t42\n"
        << "2\t0\t1\t100\t0.5\t56\n";
    if (with_trials) {
      WriteTrial(dir / "trials", "sine", 0.00203);
      WriteTrial(dir / "trials", "ramp", 0.0157);
    }
  }
  fs::path root_;
};

TEST_F(ResultsReportTest, ReadsATrialCsvWithItsSyntheticLabel) {
  WriteTrial(root_, "t", 0.002);
  const TrialCurves c = ReadTrialCurvesCsv((root_ / "t.csv").string());
  EXPECT_TRUE(c.synthetic);
  ASSERT_EQ(c.columns.size(), 5u);
  EXPECT_EQ(c.Column("time_s"), (std::vector<double>{0.0, 0.01, 0.02}));
  EXPECT_EQ(c.Column("residual_mm"), (std::vector<double>{-0.001, 0.002, 0.0}));
  EXPECT_TRUE(c.Column("no such column").empty());
}

TEST_F(ResultsReportTest, BadTrialCsvsNameTheFileLineAndColumn) {
  auto error_of = [&](const std::string& text) {
    std::ofstream(root_ / "bad.csv") << text;
    try {
      ReadTrialCurvesCsv((root_ / "bad.csv").string());
    } catch (const ReportInputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string file = (root_ / "bad.csv").string();
  EXPECT_EQ(error_of("# c\ntime_s,force_N,displacement_mm\n0,1,2\n0,1\n"),
            file + ":4: 2 cells, the header has 3");
  EXPECT_EQ(error_of("time_s,force_N,displacement_mm\n0,x,2\n"),
            file + ":2: column 'force_N': 'x' is not a number");
  EXPECT_EQ(error_of("time_s,displacement_mm\n0,2\n"), file + ": no column 'force_N'");
  EXPECT_EQ(error_of("0,1,2\n"), file + ":1: a number where the header should be");
  EXPECT_EQ(error_of("# only a comment\n"), file + ": no header");
}

TEST_F(ResultsReportTest, ATrialFigureHasAResidualPanelOnlyWithMeasuredData) {
  WriteTrial(root_, "t", 0.002);
  TrialCurves c = ReadTrialCurvesCsv((root_ / "t.csv").string());
  const std::string frame = "fill=\"none\" stroke=\"black\"";
  const std::string with = TrialFigureSvg(c, "title");
  EXPECT_EQ(CountOf(with, frame), 3);  // force, displacement, residual
  EXPECT_NE(with.find("(synthetic experiment)"), std::string::npos);
  EXPECT_NE(with.find("measured (synthetic)"), std::string::npos);
  c.columns.resize(3);
  c.values.resize(3);
  c.synthetic = false;
  const std::string without = TrialFigureSvg(c, "title");
  EXPECT_EQ(CountOf(without, frame), 2);  // force, displacement
  EXPECT_EQ(without.find("synthetic"), std::string::npos);
}

TEST_F(ResultsReportTest, ReportsEachFitWithItsTablesAndFigures) {
  WriteFit("11L", true);
  WriteFit("14L", false);  // results from before the curves were written
  std::ofstream(root_ / "cal" / "summary.md") << "| Parameters |\n";
  ReportOptions o;
  o.results_dir = (root_ / "cal").string();
  const ReportSummary s = WriteResultsReport(o);
  EXPECT_EQ(s.fits, 2);
  EXPECT_EQ(s.trial_figures, 2);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("14L: no curves at the optimum"), std::string::npos) << s.warnings[0];
  const fs::path report = root_ / "cal" / "report";
  EXPECT_EQ(s.index_file, (report / "index.html").string());
  for (const char* f : {"11L/trials/sine.svg", "11L/trials/ramp.svg", "11L/history.svg", "11L/profile.svg",
                        "14L/history.svg", "14L/profile.svg"})
    EXPECT_TRUE(fs::exists(report / f)) << f;
  EXPECT_FALSE(fs::exists(report / "14L" / "trials"));
  const std::string html = ReadText(report / "index.html");
  // The overview row: termination, costs, iterations, simulations, wall
  // time, the seed in all its digits, and each role's RMSE (a failed trial
  // says so).
  EXPECT_NE(html.find("<td>converged</td><td>664.8</td><td>0.004087</td><td>12</td><td>321</td>"
                      "<td>40.5</td><td>18446744073709551557</td><td>0.00203</td><td>failed</td>"),
            std::string::npos)
      << html;
  // A parameter's row with its unit and interval; a frozen one says so and
  // has no interval.
  EXPECT_NE(html.find("<td>k_theta</td><td>N/mm</td><td>408</td><td>313.7</td><td>307.6 &ndash; 320</td>"),
            std::string::npos);
  EXPECT_NE(html.find("<td>t_z</td><td>N*mm/deg</td><td>5</td><td>5</td><td>&ndash; &ndash; &ndash;</td>"),
            std::string::npos);
  EXPECT_NE(html.find("frozen</td>"), std::string::npos);
  EXPECT_NE(html.find("Undetermined: k_rz; t_theta"), std::string::npos);
  EXPECT_NE(html.find("k_theta_z ~ k_z: +0.966"), std::string::npos);
  EXPECT_NE(html.find("<img src=\"11L/trials/sine.svg\""), std::string::npos);
  // The fit's own files and the batch's tables, linked relative to the
  // report (which is DIR/report here); absent ones are not linked.
  EXPECT_NE(html.find("Files: <a href=\"../11L/fit.json\">fit.json</a>, <a href=\"../11L/history.tsv\">"
                      "history.tsv</a>.</p>"),
            std::string::npos)
      << html;
  EXPECT_NE(html.find("<a href=\"../summary.md\">summary.md</a>.</p>"), std::string::npos);
  EXPECT_EQ(html.find("nominal.md"), std::string::npos);
  // The experiments are synthetic (the curves' files say so): the overview,
  // the section and the cost figures are labelled too.
  EXPECT_NE(html.find("<a href=\"#fit-11L\">11L</a> <span class=\"syn\">synthetic</span>"), std::string::npos);
  EXPECT_NE(ReadText(report / "11L" / "history.svg").find("(synthetic experiments)"), std::string::npos);
  EXPECT_NE(ReadText(report / "11L" / "profile.svg").find("(synthetic experiments)"), std::string::npos);
  EXPECT_NE(html.find("sine <span class=\"syn\">synthetic</span>"), std::string::npos);
  // The history: accepted steps only, one series per start: start 1 has 2
  // of its 3 rows (the rejected one is not drawn), start 2 its one row.
  const std::string history = ReadText(report / "11L" / "history.svg");
  EXPECT_NE(history.find(">start 1<"), std::string::npos);
  EXPECT_NE(history.find(">start 2<"), std::string::npos);
  std::vector<int> vertices;
  for (size_t at = history.find("<path d=\"M"); at != std::string::npos; at = history.find("<path d=\"M", at + 1)) {
    const std::string d = history.substr(at, history.find('"', at + 9) - at);
    vertices.push_back(1 + CountOf(d, " L"));
  }
  EXPECT_EQ(vertices, (std::vector<int>{2, 1}));
  // The profile: its three points, one line.
  const std::string profile = ReadText(report / "11L" / "profile.svg");
  EXPECT_EQ(CountOf(profile, "<path d=\"M"), 1);
  EXPECT_EQ(CountOf(profile, "<circle"), 3);
  // No temporaries are left.
  for (const auto& e : fs::recursive_directory_iterator(report))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
}

TEST_F(ResultsReportTest, ReportsASimulationsTrials) {
  WriteTrial(root_ / "sim", "ramp", 0.01);
  ReportOptions o;
  o.results_dir = (root_ / "sim").string();
  o.out_dir = (root_ / "elsewhere").string();
  const ReportSummary s = WriteResultsReport(o);
  EXPECT_EQ(s.fits, 0);
  EXPECT_EQ(s.trial_figures, 1);
  EXPECT_TRUE(fs::exists(root_ / "elsewhere" / "trials" / "ramp.svg"));
  EXPECT_NE(ReadText(root_ / "elsewhere" / "index.html").find("<td>0.01</td>"), std::string::npos);
}

// Names that need escaping reach the HTML percent-encoded in URLs and as
// valid ids; a trial named like a cost figure does not replace it.
TEST_F(ResultsReportTest, NamesAreEncodedAndFiguresNeverCollide) {
  WriteFit("sp #1%20x", true);
  WriteTrial(root_ / "cal" / "sp #1%20x" / "trials", "history", 0.002);
  ReportOptions o;
  o.results_dir = (root_ / "cal").string();
  WriteResultsReport(o);
  const fs::path report = root_ / "cal" / "report";
  const std::string html = ReadText(report / "index.html");
  EXPECT_NE(html.find("<img src=\"sp%20%231%2520x/trials/sine.svg\""), std::string::npos) << html;
  EXPECT_NE(html.find("<a href=\"#fit-sp_20_231_2520x\">"), std::string::npos);
  EXPECT_NE(html.find("<h2 id=\"fit-sp_20_231_2520x\">"), std::string::npos);
  EXPECT_TRUE(fs::exists(report / "sp #1%20x" / "trials" / "history.svg"));
  EXPECT_NE(ReadText(report / "sp #1%20x" / "history.svg").find("cost of each accepted step"), std::string::npos);
}

// Bad input anywhere in the results writes nothing, not a part report.
TEST_F(ResultsReportTest, ABadFileWritesNothing) {
  WriteFit("a", true);
  fs::create_directories(root_ / "cal" / "b");
  std::ofstream(root_ / "cal" / "b" / "fit.json") << "{\"termination\": null}\n";
  ReportOptions o;
  o.results_dir = (root_ / "cal").string();
  try {
    WriteResultsReport(o);
    ADD_FAILURE() << "no error";
  } catch (const ReportInputError& e) {
    EXPECT_NE(std::string(e.what()).find("b/fit.json: not a fit.json"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(root_ / "cal" / "report"));
  // A history whose start is not a whole number names its file and line.
  fs::remove_all(root_ / "cal" / "b");
  std::ofstream(root_ / "cal" / "a" / "history.tsv")
      << "start\titeration\taccepted\tcost_mm2\tsimulations\n1\t0\t1\t5\t14\nnan\t1\t1\t4\t28\n";
  try {
    WriteResultsReport(o);
    ADD_FAILURE() << "no error";
  } catch (const ReportInputError& e) {
    EXPECT_NE(std::string(e.what()).find("history.tsv:3: start 'nan' is not a whole number"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(root_ / "cal" / "report"));
  // A report folder that is a file is refused.
  fs::remove(root_ / "cal" / "a" / "history.tsv");
  std::ofstream(root_ / "cal" / "report") << "not a folder\n";
  EXPECT_THROW(WriteResultsReport(o), ReportInputError);
}

// An indentation site's folder (tessera indent): a row per run, a failed
// run's missing moduli as dashes, a trial file pair that names no site
// left out with a warning, and a folder of a simulation's trials inside
// the results left out with a warning too.
TEST_F(ResultsReportTest, ReportsIndentationRunsAndLeavesOutOtherTrialFolders) {
  const fs::path site = root_ / "ind" / "site-a";
  fs::create_directories(site);
  const char csv[] = "time_s,force_N,depth_mm,reaction_N,contacts\n0,0,0,0,0\n0.5,1,0.1,1,3\n1,2,0.15,2,5\n";
  std::ofstream(site / "ramp.csv") << csv;
  std::ofstream(site / "ramp.json")
      << R"({"site": "site-a", "trial": "ramp", "status": "completed", "indenter_radius_mm": 1,
 "layer": {"thickness_mm": 2.54}, "final_depth_mm": 0.15, "contact": {"stiffness_N_per_mm_pow": 6.5, "exponent": 2.25},
 "moduli": {"model": {"hertz_MPa": 8.0, "waters_MPa": 5.5}, "thesis": {"load_N": 2, "depth_mm": 0.15, "hertz_MPa": 8.1, "waters_MPa": 5.4}},
 "stiffness_fit": {"status": "converged", "stiffness_N_per_mm_pow": 6.5}})";
  std::ofstream(site / "hold.csv") << csv;
  std::ofstream(site / "hold.json") << R"({"site": "site-a", "trial": "hold", "status": "unstable", "moduli": null})";
  std::ofstream(site / "other.csv") << csv;
  std::ofstream(site / "other.json") << R"({"trial": "other"})";
  WriteTrial(root_ / "ind" / "a-simulation", "t", 0.002);  // neither a fit nor a site
  ReportOptions o;
  o.results_dir = (root_ / "ind").string();
  const ReportSummary s = WriteResultsReport(o);
  EXPECT_EQ(s.indentation_trials, 2);
  EXPECT_EQ(s.trial_figures, 2);
  ASSERT_EQ(s.warnings.size(), 2u);
  EXPECT_NE(s.warnings[0].find("a-simulation: trial files of neither a fit nor an indentation site"),
            std::string::npos)
      << s.warnings[0];
  EXPECT_NE(s.warnings[1].find("other.json: not an indentation run"), std::string::npos) << s.warnings[1];
  const std::string html = ReadText(root_ / "ind" / "report" / "index.html");
  EXPECT_NE(html.find("<td>site-a</td><td>ramp</td><td>completed</td><td>1</td><td>2.54</td><td>0.15</td>"
                      "<td>0.15</td><td>8 / 8.1</td><td>5.5 / 5.4</td><td>6.5</td><td>2.25</td>"
                      "<td>converged, 6.5</td></tr>"),
            std::string::npos)
      << html;
  EXPECT_NE(html.find("<td>site-a</td><td>hold</td><td class=\"bad\">unstable</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>not fitted</td>"), std::string::npos);
  const std::string svg = ReadText(root_ / "ind" / "report" / "site-a" / "ramp.svg");
  EXPECT_NE(svg.find("thesis (Table 11)"), std::string::npos);
  EXPECT_EQ(ReadText(root_ / "ind" / "report" / "site-a" / "hold.svg").find("thesis (Table 11)"),
            std::string::npos);  // no thesis point without moduli
}

// A report onto a fit's folder is refused; trial files beside fits are
// left out with a warning; a BOM, a subnormal cell and an empty last TSV
// cell are read.
TEST_F(ResultsReportTest, RefusesAFitsFolderAsOutAndReadsOddButValidFiles) {
  WriteFit("11L", true);
  ReportOptions o;
  o.results_dir = (root_ / "cal").string();
  o.out_dir = (root_ / "cal" / "11L").string();
  EXPECT_THROW(WriteResultsReport(o), ReportInputError);
  o.out_dir.clear();
  WriteTrial(root_ / "cal", "stray", 0.01);
  std::ofstream(root_ / "cal" / "11L" / "history.tsv")
      << "\xEF\xBB\xBFstart\titeration\taccepted\tcost_mm2\tsimulations\tnote\n1\t0\t1\t5\t14\t\n";
  std::ofstream(root_ / "cal" / "11L" / "trials" / "sine.csv")
      << "\xEF\xBB\xBFtime_s,force_N,displacement_mm\n0,1e-320,1\n0.01,2,1.5\n";
  const ReportSummary s = WriteResultsReport(o);
  EXPECT_EQ(s.fits, 1);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("its trial files are not reported beside its fits"), std::string::npos);
  EXPECT_FALSE(fs::exists(root_ / "cal" / "report" / "trials" / "stray.svg"));
}

// A failed fit's fit.json has little beyond its termination; the report
// says so instead of stopping on the keys it lacks.
TEST_F(ResultsReportTest, AFailedFitWithoutItsSectionsIsStillReported) {
  fs::create_directories(root_ / "cal" / "x");
  std::ofstream(root_ / "cal" / "x" / "fit.json") << "{\"termination\": \"failed\", \"seed\": 1}\n";
  ReportOptions o;
  o.results_dir = (root_ / "cal").string();
  EXPECT_EQ(WriteResultsReport(o).fits, 1);
  const std::string html = ReadText(root_ / "cal" / "report" / "index.html");
  EXPECT_NE(html.find("<td class=\"bad\">failed</td>"), std::string::npos) << html;
  EXPECT_NE(html.find("Undetermined: none"), std::string::npos);
}

TEST_F(ResultsReportTest, NothingToReportOrABadFitIsBadInput) {
  ReportOptions o;
  o.results_dir = (root_ / "missing").string();
  EXPECT_THROW(WriteResultsReport(o), ReportInputError);
  fs::create_directories(root_ / "empty");
  o.results_dir = (root_ / "empty").string();
  EXPECT_THROW(WriteResultsReport(o), ReportInputError);
  EXPECT_FALSE(fs::exists(root_ / "empty" / "report"));  // nothing written
  fs::create_directories(root_ / "bad" / "x");
  std::ofstream(root_ / "bad" / "x" / "fit.json") << "{\"specimen\": [1, 2\n";
  o.results_dir = (root_ / "bad").string();
  try {
    WriteResultsReport(o);
    ADD_FAILURE() << "no error";
  } catch (const ReportInputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind((root_ / "bad" / "x" / "fit.json").string() + ":", 0), 0u)
        << e.what();
  }
}

}  // namespace
}  // namespace tessera
