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
using testing::Tessera;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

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
  EXPECT_NE(json.find("\"parameters\": \"optimized\""), std::string::npos) << json;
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
  const CliRun no_out = Tessera("diagnose " + Twin());
  EXPECT_EQ(no_out.status, 2) << no_out.output;
  EXPECT_NE(no_out.output.find("--out"), std::string::npos) << no_out.output;
}

}  // namespace
}  // namespace tessera
