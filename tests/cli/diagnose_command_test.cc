// `tessera diagnose`: the effect screen (calibrate/effect_screen.h) from the
// command line, on the CI twin (tests/testing/ci_twin.h).
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "tests/testing/ci_twin.h"
#include "tests/testing/tessera_cli.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::ReadAll;
using testing::Tessera;

class DiagnoseCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("tessera_diagnose_test." + std::to_string(::getpid()));
    fs::remove_all(root_);
    ASSERT_TRUE(testing::SynthesizeCiTwin(root_, 7).ok);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static std::string Twin() { return (root_ / "out" / "twin.yaml").string(); }
  static fs::path root_;
};
fs::path DiagnoseCommandTest::root_;

// Noise-only data at their truth: grips far above the load change nothing,
// a Maxwell branch the data do not carry scores no gain, nothing is
// refitted; the screen is written as JSON and Markdown, exit 0.
TEST_F(DiagnoseCommandTest, WritesTheScreenOfEachSpecimen) {
  const fs::path out = root_ / "d";
  const CliRun r = Tessera("diagnose " + Twin() + " --params optimized --out " + out.string() +
                        " --candidate grip_slip:slip_force_N=1000"
                        " --candidate viscoelastic_relaxation:stiffness_ratio=0.3,relaxation_time_s=2");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string json = ReadAll(out / "twin" / "diagnosis.json");
  EXPECT_NE(json.find("\"verdict\": \"no change\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"verdict\": \"no gain\""), std::string::npos) << json;
  EXPECT_EQ(json.find("\"verdict\": \"explains\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"synthetic\": true"), std::string::npos) << json;
  EXPECT_NE(json.find("\"parameter_source\": \"optimized\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"slip_force_N\": 1000"), std::string::npos) << json;
  const std::string md = ReadAll(out / "twin" / "diagnosis.md");
  EXPECT_NE(md.find("| grip_slip:slip_force_N=1000 | no change |"), std::string::npos) << md;
  EXPECT_NE(r.output.find("1 specimen(s) screened, 0 failed"), std::string::npos) << r.output;
}

// Bad input: exit 2 with the option or entry named, nothing written.
TEST_F(DiagnoseCommandTest, BadInputIsExitTwoAndWritesNothing) {
  const fs::path out = root_ / "never";
  const std::string base = "diagnose " + Twin() + " --out " + out.string();
  struct Case {
    std::string args, needle;
  } cases[] = {
      {" --candidate grip_slop", "grip_slop"},
      {" --candidate grip_slip:slip_force_N=-1", "slip_force"},
      {" --refits -1", "--refits"},
      {" --score-trials ramps", "--score-trials"},
      {" --params no_such_set", "no_such_set"},
      {" --effect grip_slip:slip_force_N=6 --candidate grip_slip:slip_force_N=10", "already has grip_slip"},
  };
  for (const Case& c : cases) {
    const CliRun r = Tessera(base + c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out / "twin")) << c.args;
  }
  // A specimen without a fit trial with data: nothing to screen.
  const fs::path bare = root_ / "bare.yaml";
  std::ofstream(bare) << "schema_version: 1\nspecimen: bare\nknee: T\nside: lateral\ngeometry:\n"
                         "  parametric: {}\ntrials:\n  - name: r\n    role: validate\n"
                         "    load: {shape: ramp, rate_N_per_s: 8, preload_N: 0.1, force_max_N: 0, duration_s: 1}\n";
  const CliRun none = Tessera("diagnose " + bare.string() + " --out " + out.string());
  EXPECT_EQ(none.status, 2) << none.output;
  EXPECT_NE(none.output.find("bare.yaml: no trial with role 'fit' has measured data"), std::string::npos)
      << none.output;
  EXPECT_FALSE(fs::exists(out / "bare"));
  // A second specimen whose set is outside the bounds: refused before the
  // first is screened.
  std::string far = ReadAll(Twin());
  const size_t name = far.find("specimen: twin");
  const size_t idisp = far.find("initial_displacement_mm: 0.05");
  ASSERT_NE(name, std::string::npos);
  ASSERT_NE(idisp, std::string::npos);
  far.replace(idisp, std::string("initial_displacement_mm: 0.05").size(), "initial_displacement_mm: 5");
  far.replace(name, std::string("specimen: twin").size(), "specimen: twin2");
  std::ofstream(root_ / "out" / "twin2.yaml") << far;
  const CliRun two = Tessera("diagnose " + Twin() + " " + (root_ / "out" / "twin2.yaml").string() +
                             " --params optimized --out " + out.string());
  EXPECT_EQ(two.status, 2) << two.output;
  EXPECT_NE(two.output.find("initial_displacement:twin-sine"), std::string::npos) << two.output;
  EXPECT_FALSE(fs::exists(out / "twin")) << two.output;
  const CliRun no_out = Tessera("diagnose " + Twin());
  EXPECT_EQ(no_out.status, 2) << no_out.output;
  EXPECT_NE(no_out.output.find("--out"), std::string::npos) << no_out.output;
}

}  // namespace
}  // namespace tessera
