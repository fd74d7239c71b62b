// `tessera diagnose`: the effect screen (calibrate/effect_screen.h) from the
// command line, on the CI twin (tests/testing/ci_twin.h).
#include <cmath>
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

// A tester's control error can be withheld from a model only when a command
// drives it. drive: recorded_command drives the model with the data's own
// command column, trimmed at the trigger as the load is, so in the data's
// time base. Twins (the CI twin's base, its optimized set as the truth):
// lag-free data are at their noise at the truth with |lag_s| near 0; data
// with a 0.1 s lag (tau dF/dt = F_cmd - F) leave the lag-free model well
// above the noise, its residual signature's lag near tau (a first-order lag
// of a 0.2 Hz sine delays it by atan(omega tau) / omega = 0.0987 s), and
// the same model with the effect is back at the noise.
TEST_F(DiagnoseCommandTest, ARecordedCommandDriveLetsTheModelWithholdTheTestersLag) {
  const fs::path dir = root_ / "lag";
  fs::create_directories(dir);
  std::ofstream(dir / "base.yaml") << testing::CiTwinBaseYaml();
  std::ofstream(dir / "lagged.truth.yaml")
      << "schema_version: 1\ntruth: lagged\nspecimen: base.yaml\nseed: 5\ndrive: recorded_command\n"
         "effects:\n  - tester_control_error: {time_constant_s: 0.1}\n";
  std::ofstream(dir / "plain.truth.yaml")
      << "schema_version: 1\ntruth: plain\nspecimen: base.yaml\nseed: 5\ndrive: recorded_command\n";
  for (const char* truth : {"lagged", "plain"}) {
    const CliRun syn = Tessera("synthesize " + (dir / (std::string(truth) + ".truth.yaml")).string() +
                               " --out " + (dir / truth).string());
    ASSERT_EQ(syn.status, 0) << syn.output;
    EXPECT_NE(ReadAll(dir / truth / (std::string(truth) + ".yaml")).find("drive: recorded_command"),
              std::string::npos);
  }
  // RMSE over the noise floor and the residual signature's lag of a run.
  auto run = [&](const std::string& specimen, const std::string& extra, double* ratio, double* lag) {
    const fs::path out = dir / ("o-" + specimen + std::to_string(extra.size()));
    const CliRun r = Tessera("simulate " + (dir / specimen / (specimen + ".yaml")).string() +
                             " --trial twin-sine --params optimized --out " + out.string() + extra);
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string json = ReadAll(out / "twin-sine.json");
    auto number = [&](const std::string& key) {
      const size_t k = json.find("\"" + key + "\": ");
      return k == std::string::npos ? NAN : std::stod(json.substr(k + key.size() + 4));
    };
    *ratio = number("rmse_over_noise_floor");
    *lag = number("lag_s");
    EXPECT_NE(json.find("\"drive\": \"recorded_command\""), std::string::npos) << json;
  };
  double ratio, lag;
  run("plain", "", &ratio, &lag);
  EXPECT_LT(ratio, 1.1);
  EXPECT_LT(std::abs(lag), 0.005);
  run("lagged", "", &ratio, &lag);
  EXPECT_GT(ratio, 3.0);
  EXPECT_NEAR(lag, 0.0987, 0.02);
  run("lagged", " --effect tester_control_error:time_constant_s=0.1", &ratio, &lag);
  EXPECT_LT(ratio, 1.1);
  EXPECT_LT(std::abs(lag), 0.005);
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
