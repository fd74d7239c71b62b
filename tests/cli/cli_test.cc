// The tessera program's exit status and messages: 0 success, 2 bad input
// (with file, line and key), 1 a failed run.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/testing/tessera_cli.h"

namespace {

using tessera::testing::CliRun;
using tessera::testing::Tessera;
using tessera::testing::ReadAll;

// This test process's scratch folder; removed when its tests end.
std::filesystem::path ScratchFolder() {
  return std::filesystem::temp_directory_path() / ("tessera_cli_test." + std::to_string(::getpid()));
}
// An --out for runs that must be refused before they write anything: in
// the scratch folder, never created (a refusal that did not happen would
// create it, ExpectNothingWritten).
std::string NoOut() { return (ScratchFolder() / "never-created").string(); }
void ExpectNothingWritten(const std::string& command) {
  EXPECT_FALSE(std::filesystem::exists(NoOut())) << command << " wrote " << NoOut();
  std::filesystem::remove_all(NoOut());
}
// The last option a command names ("--rest" in "... --rest -1"), which its
// refusal must name too.
std::string LastOption(const std::string& command) {
  const size_t at = command.rfind(" --");
  if (at == std::string::npos) return "";
  const size_t end = command.find(' ', at + 1);
  return command.substr(at + 1, end == std::string::npos ? std::string::npos : end - at - 1);
}
class ScratchFolderCleanup : public ::testing::Environment {
 public:
  void TearDown() override { std::filesystem::remove_all(ScratchFolder()); }
};
const ::testing::Environment* const kScratchCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchFolderCleanup);

std::string TempYaml(const std::string& name, const std::string& text) {
  const auto dir = ScratchFolder();
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

const char kGood[] =
    "schema_version: 1\nspecimen: cli\nknee: T\nside: lateral\n"
    "geometry:\n  parametric: {}\nsegmentation:\n  cell_angle_deg: 30\n"
    "trials:\n  - name: cli-ramp\n    role: validate\n"
    "    load: {shape: ramp, rate_N_per_s: 20, preload_N: 0.1, force_max_N: 0, duration_s: 0.5}\n";

TEST(CliTest, NoArgumentsIsBadInput) { EXPECT_EQ(Tessera("").status, 2); }

TEST(CliTest, UnknownCommandAndOptionAreBadInput) {
  EXPECT_EQ(Tessera("frobnicate").status, 2);
  const std::string good = TempYaml("good.yaml", kGood);
  const CliRun r = Tessera("simulate " + good + " --out " + NoOut() + " --bogus");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("--bogus"), std::string::npos);
}

TEST(CliTest, HelpAfterACommandPrintsTheUsage) {
  for (const char* args : {"calibrate --help", "simulate -h", "doe specimens.yaml --help"}) {
    const CliRun r = Tessera(args);
    EXPECT_EQ(r.status, 0) << args;
    EXPECT_NE(r.output.find("calibrate SPECIMEN.yaml"), std::string::npos) << args;
  }
}

TEST(CliTest, MissingOutIsBadInput) {
  const std::string good = TempYaml("good.yaml", kGood);
  EXPECT_EQ(Tessera("simulate " + good).status, 2);
}

TEST(CliTest, UnknownKeyNamesFileLineAndKey) {
  // Line 3 of this file holds the misspelt key.
  const std::string bad = TempYaml(
      "bad_key.yaml", "schema_version: 1\nspecimen: bad\nkneee: T\nside: lateral\n"
                      "geometry:\n  parametric: {}\n");
  const CliRun r = Tessera("simulate " + bad + " --out " + NoOut());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("bad_key.yaml:3:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("kneee"), std::string::npos) << r.output;
}

TEST(CliTest, OutOfRangeValueNamesTheKey) {
  const std::string bad = TempYaml(
      "bad_range.yaml", std::string(kGood) + "parameter_sets:\n  optimized:\n"
                                             "    k_theta_N_per_mm: -5\n");
  const CliRun r = Tessera("simulate " + bad + " --out " + NoOut());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("k_theta_N_per_mm"), std::string::npos) << r.output;
}

TEST(CliTest, UnknownParameterSetIsBadInput) {
  const std::string good = TempYaml("good.yaml", kGood);
  const CliRun r = Tessera("simulate " + good + " --params nosuchset --out " + NoOut());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("nosuchset"), std::string::npos);
}

TEST(CliTest, SimulateWritesCurvesAndSummary) {
  const std::string good = TempYaml("good.yaml", kGood);
  const auto out = ScratchFolder() / "out";
  std::filesystem::remove_all(out);
  const CliRun r = Tessera("simulate " + good + " --params initial --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out / "cli-ramp.csv"));
  std::ifstream json(out / "cli-ramp.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"status\": \"completed\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"max_equilibrium_error\""), std::string::npos);
  // The rest before the profile is recorded (default 8 s).
  EXPECT_NE(text.find("\"rest_s\": 8"), std::string::npos) << text;
}

std::string ReadText(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// `tessera report` draws what simulate wrote (exit 0) and refuses a folder
// with nothing to report, a missing folder and unknown options (exit 2).
TEST(CliTest, ReportDrawsASimulationAndRefusesBadInput) {
  const std::string good = TempYaml("report.yaml", kGood);
  const auto out = ScratchFolder() / "report-sim";
  std::filesystem::remove_all(out);
  ASSERT_EQ(Tessera("simulate " + good + " --params initial --out " + out.string()).status, 0);
  const CliRun r = Tessera("report " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("report: 0 fit(s), 1 trial figure(s)"), std::string::npos) << r.output;
  const std::string svg = ReadAll(out / "report" / "trials" / "cli-ramp.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u) << svg.substr(0, 200);
  EXPECT_NE(ReadAll(out / "report" / "index.html").find("trials/cli-ramp.svg"), std::string::npos);

  EXPECT_EQ(Tessera("report").status, 2);
  EXPECT_EQ(Tessera("report " + NoOut()).status, 2);
  ExpectNothingWritten("report " + NoOut());
  EXPECT_EQ(Tessera("report " + out.string() + " --bogus").status, 2);
  const CliRun empty_out = Tessera("report " + out.string() + " --out ''");
  EXPECT_EQ(empty_out.status, 2);
  EXPECT_NE(empty_out.output.find("--out needs a non-empty value"), std::string::npos) << empty_out.output;
  EXPECT_EQ(Tessera("report " + out.string() + " " + out.string()).status, 2);
  const CliRun empty = Tessera("report " + ScratchFolder().string() + "/report-sim/report");
  EXPECT_EQ(empty.status, 2) << empty.output;
  EXPECT_NE(empty.output.find("no results to report"), std::string::npos) << empty.output;
}

TEST(CliTest, SimulateReadsAParameterSetFile) {
  const std::string good = TempYaml("good.yaml", kGood);
  const auto dir = ScratchFolder();
  // The thesis's initial K_theta (kGood's initial set): the same curves as
  // --params initial, byte for byte below the header line (which names the
  // set).
  const std::string same = TempYaml("same.yaml", "schema_version: 1\nparameters:\n  k_theta_N_per_mm: 408\n");
  const std::string stiff = TempYaml("stiff.yaml",
                                     "schema_version: 1\nspecimen: cli\nparameters:\n"
                                     "  k_theta_N_per_mm: 4080\n"
                                     "trials:\n  cli-ramp:\n    initial_displacement_mm: 0\n");
  for (const auto& [params, out] : {std::pair<std::string, std::string>{"initial", "p_initial"},
                                    {same, "p_same"}, {stiff, "p_stiff"}}) {
    std::filesystem::remove_all(dir / out);
    const CliRun r = Tessera("simulate " + good + " --params " + params + " --out " + (dir / out).string());
    ASSERT_EQ(r.status, 0) << r.output;
  }
  auto curves = [&](const char* out) {
    const std::string text = ReadText(dir / out / "cli-ramp.csv");
    return text.substr(std::min(text.size(), text.find('\n')));
  };
  const std::string initial_csv = curves("p_initial");
  ASSERT_GT(initial_csv.size(), 100u);
  EXPECT_EQ(curves("p_same"), initial_csv);
  EXPECT_NE(curves("p_stiff"), initial_csv);
  // The export names the file and the per-trial iDisp it gave.
  const std::string json = ReadText(dir / "p_stiff" / "cli-ramp.json");
  EXPECT_NE(json.find(stiff), std::string::npos) << json;
  EXPECT_NE(json.find("\"initial_displacement_mm\": 0"), std::string::npos) << json;

  // A bad file is bad input with its file, line and key.
  const std::string bad = TempYaml("bad_set.yaml", "schema_version: 1\nparameters:\n  k_theta: 408\n");
  const CliRun r = Tessera("simulate " + good + " --params " + bad + " --out " + (dir / "p_bad").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find(bad + ":3:3: key 'parameters.k_theta': unknown key"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "p_bad" / "cli-ramp.csv"));
}

TEST(CliTest, TheWindowsAutocorrelationIsOnOrOff) {
  // Anything else is bad input naming the flag and the values it takes,
  // before anything is written.
  const std::string good = TempYaml("good.yaml", kGood);
  const std::string bad = "calibrate " + good + " --out " + NoOut() + " --tolerance-autocorrelation maybe";
  const CliRun r = Tessera(bad);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--tolerance-autocorrelation must be on or off, got 'maybe'"), std::string::npos)
      << r.output;
  ExpectNothingWritten(bad);
}

TEST(CliTest, BadRestAndNewFitOptionsAreBadInput) {
  const std::string good = TempYaml("good.yaml", kGood);
  for (const std::string& bad :
       {"simulate " + good + " --out " + NoOut() + " --rest -1", "simulate " + good + " --out " + NoOut() + " --rest abc",
        "calibrate " + good + " --out " + NoOut() + " --rest -1",
        "calibrate " + good + " --out " + NoOut() + " --covariance-step 2",
        "calibrate " + good + " --out " + NoOut() + " --extra-starts -1",
        "calibrate " + good + " --out " + NoOut() + " --extra-start-ratio 0.5",
        "calibrate " + good + " --out " + NoOut() + " --validation-ratio 0.9",
        "calibrate " + good + " --out " + NoOut() + " --linearity-factor 0.5",
        "calibrate " + good + " --out " + NoOut() + " --linearity-factor -1",
        "calibrate " + good + " --out " + NoOut() + " --tolerance-window -1",
        "calibrate " + good + " --out " + NoOut() + " --tangent-handover -1",
        "calibrate " + good + " --out " + NoOut() + " --tangent-handover x",
        "calibrate " + good + " --out " + NoOut() + " --multistart-spread -0.1",
        "calibrate " + good + " --out " + NoOut() + " --multistart-spread 11",
        "calibrate " + good + " --out " + NoOut() + " --multistart-spread wide",
        "doe " + good + " --out " + NoOut() + " --rest -1"}) {
    const CliRun r = Tessera(bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    // Refused for that option (not, say, for the --out), before writing.
    EXPECT_NE(r.output.find(LastOption(bad)), std::string::npos) << bad << ": " << r.output;
    ExpectNothingWritten(bad);
  }
}

}  // namespace

namespace {

TEST(CliTest, CalibrateAndDoeRejectBadInput) {
  const std::string good = TempYaml("good.yaml", kGood);
  EXPECT_EQ(Tessera("calibrate " + good).status, 2);                      // no --out
  const CliRun jobs = Tessera("calibrate " + good + " --out " + NoOut() + " --jobs 0");
  EXPECT_EQ(jobs.status, 2);
  EXPECT_NE(jobs.output.find("--jobs"), std::string::npos) << jobs.output;
  const CliRun start = Tessera("calibrate " + good + " --out " + NoOut() + " --start nosuchset");
  EXPECT_EQ(start.status, 2);
  EXPECT_NE(start.output.find("nosuchset"), std::string::npos) << start.output;
  ExpectNothingWritten("calibrate --jobs 0 / --start nosuchset");
  EXPECT_EQ(Tessera("doe --out " + NoOut()).status, 2);                        // no specimen
  const CliRun r = Tessera("calibrate " + good + " --out " + NoOut() + " --freeze nosuchparameter");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("nosuchparameter"), std::string::npos);
  // --shard K/N: whole numbers with 1 <= K <= N (the messages, not the
  // usage text printed after them, name the part that is wrong).
  for (const auto& [shard, message] :
       {std::pair{"0/2", "--shard K must be a whole number in [1, 2], got '0'"},
        std::pair{"3/2", "--shard K must be a whole number in [1, 2], got '3'"},
        std::pair{"1", "--shard must be K/N, got '1'"},
        std::pair{"1/0", "--shard N must be a whole number in [1, 1000000], got '0'"},
        std::pair{"a/2", "--shard K must be a whole number in [1, 2], got 'a'"},
        std::pair{"1/b", "--shard N must be a whole number in [1, 1000000], got 'b'"},
        std::pair{"/2", "--shard K must be a whole number in [1, 2], got ''"},
        std::pair{"1/2/3", "--shard N must be a whole number in [1, 1000000], got '2/3'"}}) {
    const CliRun bad = Tessera("calibrate " + good + " --out " + NoOut() + " --shard " + shard);
    EXPECT_EQ(bad.status, 2) << shard << ": " << bad.output;
    EXPECT_NE(bad.output.find(message), std::string::npos) << shard << ": " << bad.output;
  }
  ExpectNothingWritten("calibrate --shard");
}

// --shard K/N takes the specimens at 0-based positions i with i % N ==
// K - 1: of one file (position 0), shard 1/2 has it (skipped: nothing to
// fit) and shard 2/2 leaves it to the other shard (the tables:
// CalibrationBatchTest.ShardsSplitTheSpecimensAndLeaveTheTablesToTheRunWithout).
TEST(CliTest, CalibrateShardsTakeTheirOwnSpecimens) {
  const std::string good = TempYaml("shard.yaml", kGood);
  const auto out = ScratchFolder() / "shard-out";
  const CliRun first = Tessera("calibrate " + good + " --out " + out.string() + " --shard 1/2");
  EXPECT_EQ(first.status, 0) << first.output;
  EXPECT_NE(first.output.find("shard 1/2: 0 fitted, 1 skipped, 0 failed, 0 left to the other shards"),
            std::string::npos)
      << first.output;
  const CliRun second = Tessera("calibrate " + good + " --out " + out.string() + " --shard 2/2");
  EXPECT_EQ(second.status, 0) << second.output;
  EXPECT_NE(second.output.find("shard 2/2: 0 fitted, 0 skipped, 0 failed, 1 left to the other shards"),
            std::string::npos)
      << second.output;
}

TEST(CliTest, CalibrateSkipsSpecimensWithoutFitTrials) {
  // kGood has one validation ramp and no data: nothing to calibrate, not a failure.
  const std::string good = TempYaml("good.yaml", kGood);
  const auto out = ScratchFolder() / "cal";
  const CliRun r = Tessera("calibrate " + good + " --out " + out.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("0 fitted, 1 skipped, 0 failed"), std::string::npos) << r.output;
}

}  // namespace

namespace {

TEST(CliTest, BadTrialDataIsBadInputWithRowAndColumn) {
  const auto dir = ScratchFolder();
  std::filesystem::create_directories(dir);
  // Row 3 (the header is row 1) has a non-numeric displacement.
  std::ofstream(dir / "bad.csv") << "# synthetic: true\ntime_s,displacement_mm,load_N\n"
                                 << "0,0,1\n0.01,x1,1\n0.02,0,1\n";
  const std::string yaml = TempYaml(
      "bad_data.yaml",
      "schema_version: 1\nspecimen: cli\nknee: T\nside: lateral\ngeometry:\n  parametric: {}\n"
      "trials:\n  - name: t\n    role: fit\n"
      "    load: {shape: sine, frequency_Hz: 0.2, force_min_N: 4, force_max_N: 50, duration_s: 20}\n"
      "    data: bad.csv\n");
  for (const char* command : {"simulate", "calibrate"}) {
    const CliRun r = Tessera(std::string(command) + " " + yaml + " --out " + (dir / "o").string());
    EXPECT_EQ(r.status, 2) << command << ": " << r.output;
    EXPECT_NE(r.output.find("bad.csv: row 3"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("displacement_mm"), std::string::npos) << r.output;
  }
}

}  // namespace

namespace {

TEST(CliTest, EffectsSwitchedOnInTheModelAreRecordedAndBadOnesAreBadInput) {
  const std::string good = TempYaml("good.yaml", kGood);
  const auto out = ScratchFolder() / "effect";
  std::filesystem::remove_all(out);
  const CliRun r = Tessera("simulate " + good + " --params initial --out " + out.string() +
                           " --effect viscoelastic_relaxation:stiffness_ratio=0.3,relaxation_time_s=2");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string text = ReadText(out / "cli-ramp.json");
  EXPECT_NE(text.find("\"viscoelastic_relaxation\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"relaxation_time_s\": 2"), std::string::npos) << text;
  for (const std::string& bad :
       {"simulate " + good + " --out " + NoOut() + " --effect grip_slipp",
        "simulate " + good + " --out " + NoOut() + " --effect viscoelastic_relaxation:relaxation_time=2",
        "simulate " + good + " --out " + NoOut() + " --effect viscoelastic_relaxation:relaxation_time_s=0",
        "simulate " + good + " --out " + NoOut() + " --effect viscoelastic_relaxation:stiffness_ratio=x",
        "simulate " + good + " --out " + NoOut() + " --effect viscoelastic_relaxation:stiffness_ratio=0.3 --effect viscoelastic_relaxation:stiffness_ratio=0.3",
        "calibrate " + good + " --out " + NoOut() + " --effect nosuch",
        "calibrate " + good + " --out " + NoOut() + " --jacobian tangent --effect viscoelastic_relaxation:stiffness_ratio=0.3",
        "doe " + good + " --out " + NoOut() + " --effect tester_control_error:tau_s=1"}) {
    const CliRun b = Tessera(bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.output;
    EXPECT_NE(b.output.find("effect"), std::string::npos) << bad << ": " << b.output;
  }
}

}  // namespace

namespace {

// An on|off rig flag of simulate, calibrate, doe and diagnose: off by
// default, on where asked, written into the trial's JSON as `key`; any
// other value is bad input, the flag named, for every command. Returns the
// trial JSON of each run (off, on).
std::array<std::string, 2> ExpectOnOffFlagRecorded(const std::string& flag, const std::string& key) {
  const std::string good = TempYaml("good.yaml", kGood);
  std::array<std::string, 2> texts;
  for (int on = 0; on < 2; ++on) {
    const auto out = ScratchFolder() / (key + std::to_string(on));
    std::filesystem::remove_all(out);
    const std::string arg = on ? " --" + flag + " on" : std::string();
    const CliRun r = Tessera("simulate " + good + " --params initial --out " + out.string() + arg);
    EXPECT_EQ(r.status, 0) << r.output;
    texts[on] = ReadText(out / "cli-ramp.json");
    const std::string expected = "\"" + key + "\": " + (on ? "true" : "false");
    EXPECT_NE(texts[on].find(expected), std::string::npos) << texts[on];
  }
  for (const std::string& bad :
       {"simulate " + good + " --out " + NoOut() + " --" + flag + " yes",
        "calibrate " + good + " --out " + NoOut() + " --" + flag + " 1",
        "doe " + good + " --out " + NoOut() + " --" + flag,
        "diagnose " + good + " --out " + NoOut() + " --" + flag + " true"}) {
    const CliRun b = Tessera(bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.output;
    EXPECT_NE(b.output.find(flag), std::string::npos) << bad << ": " << b.output;
  }
  return texts;
}

TEST(CliTest, FoldFrictionIsRecordedAndOnlyOnOrOff) {
  ExpectOnOffFlagRecorded("fold-friction", "fold_contact_friction");
}

TEST(CliTest, FrictionDiskIsRecordedAndOnlyOnOrOff) {
  // Off: no step solved again; on: none above the disk.
  const std::array<std::string, 2> t = ExpectOnOffFlagRecorded("friction-disk", "contact_friction_disk");
  EXPECT_NE(t[0].find("\"contact_friction_disk_resolves\": 0"), std::string::npos) << t[0];
  EXPECT_NE(t[1].find("\"contact_friction_above_disk_steps\": 0"), std::string::npos) << t[1];
}

TEST(CliTest, FreezeBoundsIsOnlyOnOrOff) {
  // --freeze-bounds (calibrate): on or off; anything else is bad input,
  // named in the message, before any fit runs.
  const std::string good = TempYaml("good.yaml", kGood);
  for (const std::string& bad : {"calibrate " + good + " --out " + NoOut() + " --freeze-bounds yes",
                                 "calibrate " + good + " --out " + NoOut() + " --freeze-bounds"}) {
    const CliRun b = Tessera(bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.output;
    EXPECT_NE(b.output.find("freeze-bounds"), std::string::npos) << bad << ": " << b.output;
  }
}

}  // namespace

namespace {

// Session 24's review of bad input: each case was a crash, an exit 1 or a
// file written where it must not be; each is now bad input (exit 2) before
// anything runs.
TEST(CliTest, TimeStepsAndRestOutsideTheRigsRangeAreBadInput) {
  // RigOptions::IsValid: steps in [1e-5, 0.1] s (1e-12 had crashed simulate).
  const std::string good = TempYaml("good.yaml", kGood);
  for (const std::string& bad :
       {"simulate " + good + " --out " + NoOut() + " --time-step 1e-12", "simulate " + good + " --out " + NoOut() + " --time-step 1e-300",
        "simulate " + good + " --out " + NoOut() + " --time-step 0.2", "calibrate " + good + " --out " + NoOut() + " --time-step 1e-6",
        "doe " + good + " --out " + NoOut() + " --time-step 1", "simulate " + good + " --out " + NoOut() + " --rest 601"}) {
    const CliRun r = Tessera(bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("must be a number in"), std::string::npos) << bad << ": " << r.output;
  }
}

TEST(CliTest, WholeNumberOptionsRejectFractionsAndNoOptionTakesAnEmptyValue) {
  const std::string good = TempYaml("good.yaml", kGood);
  for (const std::string& bad :
       {"calibrate " + good + " --out " + NoOut() + " --jobs 1.5", "calibrate " + good + " --out " + NoOut() + " --max-iterations 2.5",
        "calibrate " + good + " --out " + NoOut() + " --multistart 1.9", "calibrate " + good + " --out " + NoOut() + " --seed 2.7",
        "calibrate " + good + " --out " + NoOut() + " --seed -1", "calibrate " + good + " --out " + NoOut() + " --seed ' -5'",
        "calibrate " + good + " --out " + NoOut() + " --jobs ' 2'", "doe " + good + " --out " + NoOut() + " --max-rounds 1e3",
        // A coarse pass's step (factor x 20 ms) above the rig's 0.1 s.
        "calibrate " + good + " --out " + NoOut() + " --coarse-factor 6",
        "simulate " + good + " --out " + NoOut() + " --trial ''", "simulate " + good + " --out ''",
        "calibrate " + good + " --out " + NoOut() + " --freeze ''"}) {
    const CliRun r = Tessera(bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    // Refused for that option (not, say, for the --out), before writing.
    EXPECT_NE(r.output.find(LastOption(bad)), std::string::npos) << bad << ": " << r.output;
    ExpectNothingWritten(bad);
  }
  // A seed is any 64-bit integer (the manifests' noise seeds included): the
  // largest is taken as it is, with every digit. kGood has no fit trial, so
  // the run ends at once.
  const CliRun big = Tessera("calibrate " + good + " --out " + (ScratchFolder() / "seed").string() +
                             " --seed 18446744073709551615");
  EXPECT_EQ(big.status, 0) << big.output;
  EXPECT_EQ(Tessera("calibrate " + good + " --out " + NoOut() + " --seed 18446744073709551616").status, 2);
}

TEST(CliTest, OutMustBeAFolderAndInputsMustBeFiles) {
  const std::string good = TempYaml("good.yaml", kGood);
  const std::string file = TempYaml("not_a_folder", "x\n");
  for (const char* command : {"simulate", "calibrate", "doe"}) {
    const CliRun r = Tessera(std::string(command) + " " + good + " --out " + file);
    EXPECT_EQ(r.status, 2) << command << ": " << r.output;
    EXPECT_NE(r.output.find("exists and is not a folder"), std::string::npos) << r.output;
  }
  // A folder where a file is expected: a truth, an options file.
  const CliRun truth = Tessera("synthesize " + ScratchFolder().string() + " --out " + (ScratchFolder() / "s").string());
  EXPECT_EQ(truth.status, 2) << truth.output;
  EXPECT_NE(truth.output.find("is a directory"), std::string::npos) << truth.output;
  const CliRun options = Tessera("calibrate " + good + " --out " + NoOut() + " --options-from " + ScratchFolder().string());
  EXPECT_EQ(options.status, 2) << options.output;
  EXPECT_NE(options.output.find("is a directory"), std::string::npos) << options.output;
}

// A ramp recording (100 Hz, 0.5 s, times written in decimal) at
// dir/data/t.csv, and a specimen whose validation trial "t" reads it with
// the given preprocessing mapping.
void WriteRampRecording(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "data");
  std::ofstream csv(dir / "data" / "t.csv");
  csv << "# synthetic: true\ntime_s,displacement_mm,load_N\n";
  for (int i = 0; i <= 50; ++i) csv << 0.01 * i << ",0," << 0.1 + 10.0 * 0.01 * i << "\n";
}
std::string RampSpecimenYaml(const std::string& preprocessing) {
  return "schema_version: 1\nspecimen: cli\nknee: T\nside: lateral\ngeometry:\n  parametric: {}\n"
         "segmentation:\n  cell_angle_deg: 30\ntrials:\n  - name: t\n    role: validate\n"
         "    load: {shape: ramp, rate_N_per_s: 10, preload_N: 0.1, force_max_N: 0, duration_s: 0.5}\n"
         "    data: {file: data/t.csv, preprocessing: " + preprocessing + "}\n";
}

// A trial with data gets its noise floor and its residual signature
// (calibrate/residual_signature.h) of the same residuals as its RMSE.
TEST(CliTest, SimulateWritesTheNoiseFloorAndResidualSignatureOfATrialWithData) {
  const auto dir = ScratchFolder() / "signature";
  WriteRampRecording(dir);
  std::ofstream(dir / "s.yaml") << RampSpecimenYaml("{trim: false}");
  const CliRun r = Tessera("simulate " + (dir / "s.yaml").string() + " --out " + (dir / "o").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string json = ReadText(dir / "o" / "t.json");
  EXPECT_NE(json.find("\"noise_floor_mm\": "), std::string::npos) << json;
  const size_t sig = json.find("\"residual_signature\": {");
  ASSERT_NE(sig, std::string::npos) << json;
  EXPECT_NE(json.find("\"ok\": true", sig), std::string::npos) << json;
  auto value_after = [&](const std::string& key, size_t from) {
    const size_t k = json.find("\"" + key + "\": ", from);
    if (k == std::string::npos) return std::string("missing ") + key;
    const size_t v = k + key.size() + 4;
    return json.substr(v, json.find_first_of(",\n", v) - v);
  };
  EXPECT_EQ(value_after("rms_mm", sig), value_after("rmse_mm", 0)) << json;
}

TEST(CliTest, SimulateNeverOverwritesItsInputsOrItsOwnOutputs) {
  const auto dir = ScratchFolder() / "clobber";
  WriteRampRecording(dir);
  const std::string recording = ReadText(dir / "data" / "t.csv");
  const std::string yaml_text = RampSpecimenYaml("{trim: false}");
  std::ofstream(dir / "s.yaml") << yaml_text;
  // The trial itself runs (so the refusals below are for their outputs alone).
  const CliRun fine = Tessera("simulate " + (dir / "s.yaml").string() + " --out " + (dir / "ok").string());
  EXPECT_EQ(fine.status, 0) << fine.output;
  // --out the data folder: t.csv would replace the recording.
  const CliRun onto = Tessera("simulate " + (dir / "s.yaml").string() + " --out " + (dir / "data").string());
  EXPECT_EQ(onto.status, 2) << onto.output;
  EXPECT_NE(onto.output.find("would overwrite the input"), std::string::npos) << onto.output;
  EXPECT_EQ(ReadText(dir / "data" / "t.csv"), recording);
  // Two specimens with a trial of the same name would write the same files.
  std::ofstream(dir / "twin.yaml") << yaml_text;
  const CliRun twice = Tessera("simulate " + (dir / "s.yaml").string() + " " + (dir / "twin.yaml").string() +
                               " --out " + (dir / "o").string());
  EXPECT_EQ(twice.status, 2) << twice.output;
  EXPECT_NE(twice.output.find("would overwrite each other"), std::string::npos) << twice.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "o" / "t.csv"));
}

TEST(CliTest, ACutoffAtTheDatasNyquistFrequencyIsBadInput) {
  // 100 Hz samples with times in decimal: their median step reads a little
  // under 0.01 s, so fs/2 a little over 50 Hz, and a cutoff of 50 Hz had
  // passed the filter's check (0 < fc < fs/2).
  const auto dir = ScratchFolder() / "nyquist";
  WriteRampRecording(dir);
  auto run = [&](const std::string& cutoff) {
    std::ofstream(dir / "s.yaml") << RampSpecimenYaml("{trim: false, cutoff_Hz: " + cutoff + "}");
    return Tessera("simulate " + (dir / "s.yaml").string() + " --out " + (dir / ("o" + cutoff)).string());
  };
  const CliRun at = run("50");
  EXPECT_EQ(at.status, 2) << at.output;
  EXPECT_NE(at.output.find("t.csv: preprocessing (preprocessing.cutoff_Hz"), std::string::npos) << at.output;
  EXPECT_NE(at.output.find("cutoff must satisfy 0 < fc < fs/2"), std::string::npos) << at.output;
  EXPECT_EQ(run("40").status, 0);
}

TEST(CliTest, ATestersExportWithAPreambleSemicolonsAndDecimalCommasReadsAsTheSameData) {
  // The ramp recording of WriteRampRecording, written as a European
  // tester would (two preamble lines, ';', decimal commas): simulate reads
  // the same data, so its output (measured column included) is the same.
  const auto dir = ScratchFolder() / "format";
  WriteRampRecording(dir);
  {
    std::ifstream in(dir / "data" / "t.csv");
    std::ofstream eu(dir / "data" / "eu.csv");
    eu << "ElectroForce WinTest export\nSpecimen: cli\n";
    std::string line;
    while (std::getline(in, line)) {
      if (line[0] != '#') {
        std::replace(line.begin(), line.end(), ',', ';');
        std::replace(line.begin(), line.end(), '.', ',');
      }
      eu << line << "\n";
    }
  }
  const std::string dot = RampSpecimenYaml("{trim: false}");
  std::string comma = dot;
  const std::string file = "data: {file: data/t.csv,";
  comma.replace(comma.find(file), file.size(),
                "data: {file: data/eu.csv, format: {delimiter: \";\", decimal: \",\", preamble_lines: 2},");
  std::ofstream(dir / "dot.yaml") << dot;
  std::ofstream(dir / "comma.yaml") << comma;
  const CliRun a = Tessera("simulate " + (dir / "dot.yaml").string() + " --out " + (dir / "a").string());
  const CliRun b = Tessera("simulate " + (dir / "comma.yaml").string() + " --out " + (dir / "b").string());
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_EQ(b.status, 0) << b.output;
  EXPECT_EQ(ReadText(dir / "a" / "t.csv"), ReadText(dir / "b" / "t.csv"));
  EXPECT_NE(ReadText(dir / "a" / "t.csv").find("measured_displacement_mm"), std::string::npos);
  // A decimal comma with the ',' delimiter cannot be read: bad input at the key.
  std::string both = dot;
  both.replace(both.find(file), file.size(), "data: {file: data/t.csv, format: {decimal: \",\"},");
  std::ofstream(dir / "both.yaml") << both;
  const CliRun c = Tessera("simulate " + (dir / "both.yaml").string() + " --out " + NoOut());
  EXPECT_EQ(c.status, 2) << c.output;
  EXPECT_NE(c.output.find("key 'trials[0].data.format.decimal': out of range"), std::string::npos) << c.output;
  ExpectNothingWritten("format: {decimal: ','}");
}

// An export that signs load and displacement the other way (tension
// negative) reads as the same data with columns.load_sign and
// displacement_sign -1; without them the load is never positive, which is
// bad input naming the column and the key, not a failed run.
TEST(CliTest, AnExportSignedTheOtherWayReadsWithTheSignKeys) {
  const auto dir = ScratchFolder() / "signs";
  WriteRampRecording(dir);
  {
    // A displacement that moves (1 um per sample), so a sign left out
    // changes the measured column.
    std::ofstream pos(dir / "data" / "t.csv"), neg(dir / "data" / "neg.csv");
    pos << "time_s,displacement_mm,load_N\n";
    neg << "time_s,displacement_mm,load_N\n";
    for (int i = 0; i <= 50; ++i) {
      pos << 0.01 * i << "," << 0.001 * i << "," << 0.1 + 10.0 * 0.01 * i << "\n";
      neg << 0.01 * i << "," << -0.001 * i << "," << -(0.1 + 10.0 * 0.01 * i) << "\n";
    }
  }
  const std::string plain = RampSpecimenYaml("{trim: false}");
  auto with_data = [&](const std::string& data) {
    std::string y = plain;
    const std::string file = "data: {file: data/t.csv,";
    return y.replace(y.find(file), file.size(), "data: {file: data/neg.csv, " + data);
  };
  std::ofstream(dir / "plain.yaml") << plain;
  std::ofstream(dir / "signed.yaml") << with_data("columns: {load_sign: -1, displacement_sign: -1},");
  std::ofstream(dir / "unsigned.yaml") << with_data("");
  std::ofstream(dir / "zero.yaml") << with_data("columns: {load_sign: 0},");
  const CliRun a = Tessera("simulate " + (dir / "plain.yaml").string() + " --out " + (dir / "a").string());
  const CliRun b = Tessera("simulate " + (dir / "signed.yaml").string() + " --out " + (dir / "b").string());
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_EQ(b.status, 0) << b.output;
  EXPECT_EQ(ReadText(dir / "a" / "t.csv"), ReadText(dir / "b" / "t.csv"));
  // Only the load's sign: the measured displacement comes out negated.
  std::ofstream(dir / "half.yaml") << with_data("columns: {load_sign: -1},");
  const CliRun h = Tessera("simulate " + (dir / "half.yaml").string() + " --out " + (dir / "h").string());
  ASSERT_EQ(h.status, 0) << h.output;
  EXPECT_NE(ReadText(dir / "a" / "t.csv"), ReadText(dir / "h" / "t.csv"));
  const CliRun c = Tessera("simulate " + (dir / "unsigned.yaml").string() + " --out " + NoOut());
  EXPECT_EQ(c.status, 2) << c.output;
  EXPECT_NE(c.output.find("neg.csv: column 'load_N': the load is never positive"), std::string::npos) << c.output;
  // At the specimen file's `data:` (line 13, column 5: the file has no
  // columns key), as the loader's own errors.
  EXPECT_NE(c.output.find("unsigned.yaml:13:5: key 'trials[0].data': "), std::string::npos) << c.output;
  EXPECT_NE(c.output.find("columns.load_sign: -1"), std::string::npos) << c.output;
  ExpectNothingWritten("unsigned");
  const CliRun z = Tessera("simulate " + (dir / "zero.yaml").string() + " --out " + NoOut());
  EXPECT_EQ(z.status, 2) << z.output;
  EXPECT_NE(z.output.find("key 'trials[0].data.columns.load_sign': out of range"), std::string::npos) << z.output;
  ExpectNothingWritten("load_sign: 0");
}

// Everything simulate rejects is rejected before any output is written:
// a --trial no specimen has (also among several), a second specimen whose
// geometry cannot be built, a second trial whose preprocessing keeps no
// sample.
TEST(CliTest, SimulateRejectsBadInputOfAnySpecimenBeforeWritingAnything) {
  const auto dir = ScratchFolder() / "upfront";
  WriteRampRecording(dir);
  const std::string good = RampSpecimenYaml("{trim: false}");
  std::string other = good;
  other.replace(other.find("specimen: cli"), 13, "specimen: two");
  other.replace(other.find("- name: t\n"), 10, "- name: u\n");
  std::string coarse = other;
  coarse.replace(coarse.find("cell_angle_deg: 30"), 18, "cell_angle_deg: 90");
  std::string empty_window = good;
  empty_window.replace(empty_window.find("{trim: false}"), 13, "{trim: false, skip_after_trigger_s: 30}");
  std::ofstream(dir / "a.yaml") << good;
  std::ofstream(dir / "b.yaml") << other;
  std::ofstream(dir / "coarse.yaml") << coarse;
  std::ofstream(dir / "late.yaml") << empty_window;
  const std::string a = (dir / "a.yaml").string(), b = (dir / "b.yaml").string();
  const CliRun none = Tessera("simulate " + a + " " + b + " --trial nosuch --out " + NoOut());
  EXPECT_EQ(none.status, 2) << none.output;
  EXPECT_NE(none.output.find("no specimen has a trial 'nosuch'"), std::string::npos) << none.output;
  ExpectNothingWritten("--trial nosuch");
  const CliRun geometry = Tessera("simulate " + a + " " + (dir / "coarse.yaml").string() + " --out " + NoOut());
  EXPECT_EQ(geometry.status, 2) << geometry.output;
  ExpectNothingWritten("cell_angle_deg: 90");
  const CliRun window = Tessera("simulate " + b + " " + (dir / "late.yaml").string() + " --out " + NoOut());
  EXPECT_EQ(window.status, 2) << window.output;
  EXPECT_NE(window.output.find("preprocessing.skip_after_trigger_s"), std::string::npos) << window.output;
  ExpectNothingWritten("skip_after_trigger_s: 30");
  // The trial among several specimens: one written.
  const CliRun one = Tessera("simulate " + a + " " + b + " --trial u --out " + (dir / "o").string());
  EXPECT_EQ(one.status, 0) << one.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "o" / "u.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "o" / "t.csv"));
}

// calibrate and doe: a specimen whose geometry cannot be built, or whose
// data cannot be read, is bad input (exit 2) before any fit or design runs,
// not a failed specimen (exit 1).
TEST(CliTest, CalibrateAndDoeRejectBadGeometryAndDataAsBadInput) {
  const auto dir = ScratchFolder() / "batchinput";
  WriteRampRecording(dir);
  std::string fit = RampSpecimenYaml("{trim: false}");
  fit.replace(fit.find("role: validate"), 14, "role: fit");
  std::string coarse = fit;
  coarse.replace(coarse.find("cell_angle_deg: 30"), 18, "cell_angle_deg: 90");
  std::ofstream(dir / "coarse.yaml") << coarse;
  {
    std::ofstream back(dir / "data" / "back.csv");
    back << "time_s,displacement_mm,load_N\n0,0,1\n0.01,0,2\n0.005,0,3\n";
  }
  std::string backwards = fit;
  backwards.replace(backwards.find("data/t.csv"), 10, "data/back.csv");
  std::ofstream(dir / "back.yaml") << backwards;
  for (const char* command : {"calibrate", "doe"}) {
    const CliRun g = Tessera(std::string(command) + " " + (dir / "coarse.yaml").string() + " --out " + NoOut());
    EXPECT_EQ(g.status, 2) << command << g.output;
    ExpectNothingWritten(std::string(command) + " cell_angle_deg: 90");
    const CliRun d = Tessera(std::string(command) + " " + (dir / "back.yaml").string() + " --out " + NoOut());
    EXPECT_EQ(d.status, 2) << command << d.output;
    EXPECT_NE(d.output.find("time not increasing"), std::string::npos) << command << d.output;
    ExpectNothingWritten(std::string(command) + " backwards time");
  }
}

TEST(CliTest, SynthesizeNeverOverwritesItsInputsOrAnotherTruthsOutputs) {
  const auto dir = ScratchFolder() / "synth";
  std::filesystem::create_directories(dir / "base");
  std::ofstream(dir / "base" / "b.yaml") << kGood;
  std::ofstream(dir / "t.truth.yaml") << "schema_version: 1\ntruth: b\nspecimen: base/b.yaml\nparameter_set: initial\n";
  std::ofstream(dir / "u.truth.yaml") << "schema_version: 1\ntruth: u\nspecimen: base/b.yaml\nparameter_set: initial\n";
  const std::string base = ReadText(dir / "base" / "b.yaml");
  // --out the base's folder: b.yaml would replace the base specimen.
  const CliRun onto = Tessera("synthesize " + (dir / "t.truth.yaml").string() + " --out " + (dir / "base").string());
  EXPECT_EQ(onto.status, 2) << onto.output;
  EXPECT_NE(onto.output.find("would overwrite the input"), std::string::npos) << onto.output;
  EXPECT_EQ(ReadText(dir / "base" / "b.yaml"), base);
  // Two truths of one base: the same data/cli-ramp.csv.
  const CliRun both = Tessera("synthesize " + (dir / "t.truth.yaml").string() + " " + (dir / "u.truth.yaml").string() +
                              " --out " + (dir / "o").string());
  EXPECT_EQ(both.status, 2) << both.output;
  EXPECT_NE(both.output.find("data/cli-ramp.csv would overwrite"), std::string::npos) << both.output;
  // Each alone is fine.
  const CliRun one = Tessera("synthesize " + (dir / "t.truth.yaml").string() + " --out " + (dir / "o").string());
  EXPECT_EQ(one.status, 0) << one.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "o" / "data" / "cli-ramp.csv"));
}

TEST(CliTest, NamesThatWouldLeaveTheOutputFolderAreBadInput) {
  // A specimen's and a trial's names become file names under --out.
  for (const std::string& text :
       {std::string("schema_version: 1\nspecimen: ../escaped\nknee: T\nside: lateral\ngeometry:\n  parametric: {}\n"),
        std::string(kGood).replace(std::string(kGood).find("cli-ramp"), 8, "../../escaped")}) {
    const std::string yaml = TempYaml("escape.yaml", text);
    const CliRun r = Tessera("simulate " + yaml + " --out " + (ScratchFolder() / "a" / "b").string());
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("names output files"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(ScratchFolder() / "escaped.csv"));
  EXPECT_FALSE(std::filesystem::exists(ScratchFolder() / "a" / "escaped.csv"));
}

}  // namespace
