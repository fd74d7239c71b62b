// `tessera indent`: the cartilage indentation test (fixtures/indentation_rig.h)
// from the command line, on the shipped Table 11 sites (specimens/cartilage/).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "tests/testing/tessera_cli.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::ReadAll;
using testing::Tessera;

// The number after "key": in the first place `key` occurs after `from`.
double NumberAfter(const std::string& json, const std::string& from, const std::string& key) {
  const size_t a = json.find("\"" + key + "\":", json.find(from));
  if (a == std::string::npos) return NAN;
  return std::strtod(json.c_str() + a + key.size() + 3, nullptr);
}

class IndentCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("tessera_indent_test." + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  static std::string Site(const std::string& name) {
    return std::string(TESSERA_SOURCE_DIR) + "/specimens/cartilage/" + name + ".yaml";
  }
  // root_/<name>.yaml: a lateral site (a 2.34 mm layer of 0.5 mm pieces
  // over a patch of radius patch_radius_mm, a 1 mm sphere) with one
  // uncapped 0.472 N/s ramp, "ramp", of duration_s; trial_extra is appended
  // to the trial's lines.
  fs::path RampSite(const std::string& name, double patch_radius_mm, double duration_s,
                    const std::string& trial_extra = "") const {
    const fs::path site = root_ / (name + ".yaml");
    std::ostringstream yaml;
    yaml << "schema_version: 1\nsite: " << name << "\nside: lateral\n"
         << "layer: {thickness_mm: 2.34, piece_size_mm: 0.5, patch_radius_mm: " << patch_radius_mm << "}\n"
         << "indenter: {radius_mm: 1}\n"
         << "trials:\n  - name: ramp\n    load: {shape: ramp, preload_N: 0, rate_N_per_s: 0.472, "
         << "force_max_N: 0, duration_s: " << duration_s << "}\n"
         << trial_extra;
    std::ofstream(site) << yaml.str();
    return site;
  }
  fs::path root_;
};

TEST_F(IndentCommandTest, WritesTheCurveAndTheModuli) {
  const fs::path out = root_ / "out";
  const CliRun r = Tessera("indent " + Site("table11-medial-2mm-a") + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string csv = ReadAll(out / "table11-medial-2mm-a" / "ramp.csv");
  EXPECT_NE(csv.find("time_s,force_N,depth_mm,reaction_N,contacts\n"), std::string::npos);
  // 5 s on the 0.01 s grid: 501 rows, the header and the comment line.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 503);
  const std::string json = ReadAll(out / "table11-medial-2mm-a" / "ramp.json");
  EXPECT_NE(json.find("\"status\": \"completed\""), std::string::npos) << json;
  // The thesis's point: 9.45 N at 0.528 mm under the 2 mm indenter, Hertz
  // E = 3 P (1 - nu^2) / (4 sqrt(R) delta^1.5) = 21.2625 / (4 sqrt(2)
  // 0.528^1.5) = 9.797 MPa (Table 11: 9.74, from the measured peak load).
  EXPECT_NEAR(NumberAfter(json, "\"thesis\"", "hertz_MPa"), 9.797, 0.001) << json;
  // Table 1's law is far stiffer than the cartilage: the model's depth is
  // a fraction of the thesis's, its modulus many times higher.
  const double depth = NumberAfter(json, "\"model\"", "depth_mm");
  EXPECT_GT(depth, 0.0);
  EXPECT_LT(depth, 0.528);
  EXPECT_GT(NumberAfter(json, "\"model\"", "hertz_MPa"), 10 * 9.797);
}

TEST_F(IndentCommandTest, FitsTheStiffnessToTheThesisDepth) {
  // --fit-stiffness: the run ends at the site's measured depth (0.129 mm,
  // Table 11) to the fit's 1e-6, with a stiffness far below Table 1's 5000
  // N/mm^2.25; DIR/stiffness_fit.md lists it with the mean and median.
  const fs::path out = root_ / "fit";
  const CliRun r =
      Tessera("indent " + Site("table11-lateral-1mm-b") + " --fit-stiffness --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string json = ReadAll(out / "table11-lateral-1mm-b" / "ramp.json");
  EXPECT_NE(json.find("\"stiffness_fit\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"status\": \"converged\""), std::string::npos) << json;
  EXPECT_NEAR(NumberAfter(json, "\"stiffness_fit\"", "final_depth_mm"), 0.129, 1e-6);
  EXPECT_NEAR(NumberAfter(json, "\"moduli\"", "depth_mm"), 0.129, 1e-6);  // the run at the fit
  const double k = NumberAfter(json, "\"stiffness_fit\"", "stiffness_N_per_mm_pow");
  EXPECT_GT(k, 1.0);
  EXPECT_LT(k, 500.0);
  const std::string md = ReadAll(out / "stiffness_fit.md");
  EXPECT_NE(md.find("| table11-lateral-1mm-b | ramp | 1 | 2.34 | 0.129 |"), std::string::npos) << md;
  EXPECT_NE(md.find("mean"), std::string::npos) << md;

  // `tessera report` draws the run: the load over the depth with the
  // thesis's point, and a table row with the fitted k's status.
  const CliRun report = Tessera("report " + out.string());
  ASSERT_EQ(report.status, 0) << report.output;
  EXPECT_NE(report.output.find("report: 0 fit(s), 1 trial figure(s)"), std::string::npos) << report.output;
  const std::string svg = ReadAll(out / "report" / "table11-lateral-1mm-b" / "ramp.svg");
  EXPECT_NE(svg.find("load over depth"), std::string::npos);
  EXPECT_NE(svg.find("thesis (Table 11)"), std::string::npos);
  const std::string html = ReadAll(out / "report" / "index.html");
  EXPECT_NE(html.find("<td>table11-lateral-1mm-b</td><td>ramp</td><td>completed</td><td>1</td><td>2.34</td>"),
            std::string::npos)
      << html;
  EXPECT_NE(html.find("<td>converged, 66.8"), std::string::npos) << html;  // k above: 66.84
  EXPECT_NE(html.find("<a href=\"../stiffness_fit.md\">"), std::string::npos) << html;
}

TEST_F(IndentCommandTest, AProfileEndingOffTheGridEndsItsCurveAndFitThere) {
  // The review's case: table11-lateral-1mm-b's ramp without its cap, for
  // 5.009 s (the load still rising, 0.472 N/s x 5.009 s = 2.364248 N at
  // the end). The 0.01 s grid stops at 5.000 s; the CSV's last row is the
  // profile's end, 5.009 s, and the fit puts that row at the thesis's
  // 0.129 mm (to the fit's 1e-6), with the moduli at its load.
  const fs::path site = RampSite("long", 2.5, 5.009, "    thesis_depth_mm: 0.129\n");
  const fs::path out = root_ / "out";
  const CliRun r = Tessera("indent " + site.string() + " --fit-stiffness --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string csv = ReadAll(out / "long" / "ramp.csv");
  // 501 grid rows (0 to 5.000 s), the end row, the header and the comment.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 504);
  const size_t last = csv.rfind('\n', csv.size() - 2) + 1;
  const std::string row = csv.substr(last);
  EXPECT_EQ(row.rfind("5.0090,2.36425", 0), 0u) << row;
  EXPECT_NE(csv.find("\n5.0000,2.36,"), std::string::npos);
  double t, f, depth;
  ASSERT_EQ(std::sscanf(row.c_str(), "%lf,%lf,%lf", &t, &f, &depth), 3) << row;
  EXPECT_NEAR(depth, 0.129, 1e-6 * 0.129 + 1e-9);  // the CSV's 9 digits
  const std::string json = ReadAll(out / "long" / "ramp.json");
  EXPECT_NEAR(NumberAfter(json, "\"final_depth_mm\"", "final_depth_mm"), 0.129, 1e-6 * 0.129);
  EXPECT_NEAR(NumberAfter(json, "\"model\"", "load_N"), 0.472 * 5.009, 1e-12);
  EXPECT_NEAR(NumberAfter(json, "\"model\"", "depth_mm"), 0.129, 1e-6 * 0.129);
}

// An end state closer to the last grid time than the CSV's 0.1 ms (a
// 0.01004 s ramp at 1e-5 s steps: the grid's 0.0100 s row, then the end's
// 0.01004 s) is printed to more digits, so the time column increases.
TEST_F(IndentCommandTest, AnEndStateJustAfterTheGridKeepsTheTimesIncreasing) {
  const fs::path site = RampSite("short", 1.5, 0.01004);
  const fs::path out = root_ / "out";
  const CliRun r = Tessera("indent " + site.string() + " --time-step 1e-5 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream csv(out / "short" / "ramp.csv");
  std::string line;
  double last = -INFINITY;
  int rows = 0;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    const double t = std::strtod(line.c_str(), nullptr);
    EXPECT_GT(t, last) << line;
    last = t;
    ++rows;
  }
  EXPECT_GE(rows, 2);
  EXPECT_NEAR(last, 0.01004, 1e-9);
}

TEST_F(IndentCommandTest, ARunWithoutTheFitRemovesTheFitsTable) {
  // The review's case: a fit, then the same site without --fit-stiffness
  // into the same folder. The second run's JSON has no stiffness_fit
  // section, so the first run's stiffness_fit.md (k = 66.84 N/mm^2.25,
  // contradicting the JSON's Table 1 law) must not survive, nor the
  // report's link to it. A fit again writes it again.
  const fs::path out = root_ / "out";
  const std::string site = Site("table11-lateral-1mm-b");
  ASSERT_EQ(Tessera("indent " + site + " --fit-stiffness --out " + out.string()).status, 0);
  ASSERT_TRUE(fs::exists(out / "stiffness_fit.md"));
  const CliRun plain = Tessera("indent " + site + " --out " + out.string());
  ASSERT_EQ(plain.status, 0) << plain.output;
  const std::string json = ReadAll(out / "table11-lateral-1mm-b" / "ramp.json");
  EXPECT_EQ(json.find("\"stiffness_fit\""), std::string::npos) << json;
  EXPECT_FALSE(fs::exists(out / "stiffness_fit.md"));
  ASSERT_EQ(Tessera("report " + out.string()).status, 0);
  const std::string html = ReadAll(out / "report" / "index.html");
  EXPECT_EQ(html.find("stiffness_fit.md"), std::string::npos) << html;
  EXPECT_NE(html.find("not fitted"), std::string::npos) << html;
  ASSERT_EQ(Tessera("indent " + site + " --fit-stiffness --out " + out.string()).status, 0);
  EXPECT_NE(ReadAll(out / "stiffness_fit.md").find("| table11-lateral-1mm-b | ramp |"), std::string::npos);
}

TEST_F(IndentCommandTest, TheStiffnessMeanIsPerContactExponent) {
  // k is in N/mm^e: a site with e = 2 and one with Table 1's 2.25 give
  // values in different units, so stiffness_fit.md takes the mean and
  // median per exponent. Each group here is one fit, whose mean and median
  // are its own k: table11-lateral-1mm-b's 66.84 N/mm^2.25 (the shipped
  // fit, docs/indentation.md) for e = 2.25, and the e = 2 copy's k for
  // e = 2, read back from its JSON (before, one mean of the two).
  const fs::path site2 = root_ / "e2.yaml";
  std::ofstream(site2) << "schema_version: 1\nsite: e2\nside: lateral\n"
                          "layer: {thickness_mm: 2.34, piece_size_mm: 0.5, patch_radius_mm: 2.5}\n"
                          "indenter: {radius_mm: 1}\ncontact: {exponent: 2}\n"
                          "trials:\n  - name: ramp\n    load: {shape: ramp, preload_N: 0, rate_N_per_s: 0.472, "
                          "force_max_N: 2.36, duration_s: 5}\n    thesis_depth_mm: 0.129\n";
  const fs::path out = root_ / "out";
  const CliRun r = Tessera("indent " + Site("table11-lateral-1mm-b") + " " + site2.string() +
                           " --fit-stiffness --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string md = ReadAll(out / "stiffness_fit.md");
  EXPECT_NE(md.find("| 2.25 | 1 | 66.84 | 66.84 |"), std::string::npos) << md;
  const std::string json = ReadAll(out / "e2" / "ramp.json");
  const double k2 = NumberAfter(json, "\"stiffness_fit\"", "stiffness_N_per_mm_pow");
  EXPECT_NEAR(NumberAfter(json, "\"stiffness_fit\"", "exponent"), 2.0, 0.0);
  char row[128];
  std::snprintf(row, sizeof(row), "| 2 | 1 | %.4g | %.4g |", k2, k2);
  EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
  EXPECT_NE(r.output.find("stiffness over 1 fit(s) with e = 2.25: mean 66.84"), std::string::npos) << r.output;
}

TEST_F(IndentCommandTest, BadInputExitsTwo) {
  const std::string site = Site("table11-lateral-1mm-a");
  EXPECT_EQ(Tessera("indent " + site).status, 2);  // no --out
  EXPECT_EQ(Tessera("indent --out " + root_.string()).status, 2);  // no site
  EXPECT_EQ(Tessera("indent /nonexistent.yaml --out " + root_.string()).status, 2);
  EXPECT_EQ(Tessera("indent " + site + " --trial nosuch --out " + root_.string()).status, 2);
  EXPECT_EQ(Tessera("indent " + site + " --time-step 1 --out " + root_.string()).status, 2);
  const fs::path bad = root_ / "bad.yaml";
  std::ofstream(bad) << "schema_version: 1\nsite: bad\nside: medial\nlayer: {thickness_mm: 2}\n"
                        "indenter: {radius_mm: 2, colour: red}\ntrials: []\n";
  const CliRun r = Tessera("indent " + bad.string() + " --out " + (root_ / "o").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("bad.yaml:5:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("indenter.colour"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(root_ / "o"));  // nothing written
  // --fit-stiffness needs a measured depth; checked before anything runs.
  const fs::path plain = root_ / "plain.yaml";
  std::ofstream(plain) << "schema_version: 1\nsite: plain\nside: medial\nlayer: {thickness_mm: 2}\n"
                          "indenter: {radius_mm: 2}\n"
                          "trials:\n  - {name: r, load: {shape: ramp, rate_N_per_s: 1, force_max_N: 2, "
                          "duration_s: 2}}\n";
  const CliRun nodepth =
      Tessera("indent " + site + " " + plain.string() + " --fit-stiffness --out " + (root_ / "o").string());
  EXPECT_EQ(Tessera("indent " + plain.string() + " --fit-stiffness --out " + (root_ / "o").string()).status, 2);
  EXPECT_EQ(nodepth.status, 0) << nodepth.output;  // the first site has one: the other runs as given
  // A measured depth at no load (a sine back at 0 N) fits nothing: exit 2,
  // checked with every input before the first run, so nothing is written.
  const fs::path unloaded = root_ / "unloaded.yaml";
  std::ofstream(unloaded) << "schema_version: 1\nsite: unloaded\nside: medial\nlayer: {thickness_mm: 2}\n"
                             "indenter: {radius_mm: 2}\n"
                             "trials:\n  - {name: s, load: {shape: sine, frequency_Hz: 1, force_min_N: 0, "
                             "force_max_N: 2, duration_s: 1}, thesis_depth_mm: 0.1}\n";
  EXPECT_EQ(Tessera("indent " + site + " " + unloaded.string() + " --fit-stiffness --out " +
                    (root_ / "u").string())
                .status,
            2);
  EXPECT_FALSE(fs::exists(root_ / "u"));
  // A site named as the table would collide with it.
  const fs::path clash = root_ / "clash.yaml";
  std::ofstream(clash) << "schema_version: 1\nsite: stiffness_fit.md\nside: medial\nlayer: {thickness_mm: 2}\n"
                          "indenter: {radius_mm: 2}\n"
                          "trials:\n  - {name: r, load: {shape: ramp, rate_N_per_s: 1, force_max_N: 2, "
                          "duration_s: 2}, thesis_depth_mm: 0.1}\n";
  const CliRun c = Tessera("indent " + clash.string() + " --fit-stiffness --out " + (root_ / "c").string());
  EXPECT_EQ(c.status, 2) << c.output;
  EXPECT_FALSE(fs::exists(root_ / "c" / "stiffness_fit.md"));
}

TEST_F(IndentCommandTest, AFailedRunExitsOneAndIsWritten) {
  // A law so soft that 9.45 N pushes the sphere through the 0.5 mm layer
  // to the bone: the run stops there ("out of range"), exit 1.
  const fs::path site = root_ / "soft.yaml";
  std::ofstream(site) << "schema_version: 1\nsite: soft\nside: medial\n"
                         "layer: {thickness_mm: 0.5}\nindenter: {radius_mm: 2}\n"
                         "contact: {stiffness_N_per_mm_pow: 0.001}\n"
                         "trials:\n  - {name: r, load: {shape: ramp, rate_N_per_s: 1.89, "
                         "force_max_N: 9.45, duration_s: 5}}\n";
  const fs::path out = root_ / "out";
  const CliRun r = Tessera("indent " + site.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 1) << r.output;
  const std::string json = ReadAll(out / "soft" / "r.json");
  EXPECT_NE(json.find("\"status\": \"out of range\""), std::string::npos) << json;
  EXPECT_NE(r.output.find("reached the bone"), std::string::npos) << r.output;
  EXPECT_NE(json.find("\"max_depth_mm\": null"), std::string::npos) << json;
}

}  // namespace
}  // namespace tessera
