#include "calibrate/calibration_batch.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibrate/fit.h"
#include "io/atomic_file.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// Two small synthetic specimens (one of which cannot be fitted: its only trial
// is a ramp) and a quick fit: one free parameter, two iterations.
class CalibrationBatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("tessera_batch_test." + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    std::ofstream(root_ / "base.yaml") << R"(schema_version: 1
specimen: base
knee: T
side: lateral
geometry:
  parametric: {}
segmentation:
  cell_angle_deg: 30
trials:
  - name: quick-sine
    role: fit
    load: {shape: sine, frequency_Hz: 0.5, force_min_N: 4, force_max_N: 30, duration_s: 2}
)";
    std::ofstream(root_ / "a.truth.yaml") << "schema_version: 1\ntruth: a\nspecimen: base.yaml\nparameter_set: initial\nseed: 3\n";
    ASSERT_TRUE(Synthesize(LoadTruthYaml((root_ / "a.truth.yaml").string()), (root_ / "s").string()).ok);
    std::ofstream(root_ / "s" / "ramp-only.yaml") << R"(schema_version: 1
specimen: ramp-only
knee: T
side: lateral
geometry:
  parametric: {}
trials:
  - name: r
    role: validate
    load: {shape: ramp, rate_N_per_s: 8, preload_N: 0.1, force_max_N: 0, duration_s: 1}
)";
    options_.out_dir = (root_ / "out").string();
    options_.fit.frozen = {"k_theta_r", "k_theta_z", "k_r", "k_rz", "k_z", "t_theta", "t_r",
                           "t_z", "toe_half_length", "damping_ratio", "initial_displacement"};
    options_.fit.max_iterations = 2;
    options_.fit.profile_points = 0;
    files_ = {(root_ / "s" / "a.yaml").string(), (root_ / "s" / "ramp-only.yaml").string()};
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
  BatchOptions options_;
  std::vector<std::string> files_;
};

TEST_F(CalibrationBatchTest, WritesResultsResumesAndRefitsOnForce) {
  BatchSummary s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.skipped, 1);  // ramp-only: nothing to calibrate
  EXPECT_EQ(s.failed, 0);
  for (const char* f : {"a/fit.json", "a/table_column.tsv", "a/optimized_set.yaml", "summary.csv", "summary.md"})
    EXPECT_TRUE(fs::exists(root_ / "out" / f)) << f;
  // No temporary file is left behind by the atomic writes.
  for (const auto& e : fs::recursive_directory_iterator(root_ / "out"))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  const auto written = fs::last_write_time(root_ / "out" / "a" / "fit.json");

  // A rerun resumes: the finished specimen is skipped, its fit untouched.
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.skipped, 2);
  EXPECT_EQ(fs::last_write_time(root_ / "out" / "a" / "fit.json"), written);

  // --force refits it.
  options_.force = true;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);

  // A failed fit is not a finished one: without --force a rerun fits it
  // again (its fit.json said "termination": "failed"), as a specimen whose
  // fit threw (no fit.json) is.
  options_.force = false;
  std::string json = ReadFileText((root_ / "out" / "a" / "fit.json").string());
  const size_t at = json.find("\"termination\": ");
  ASSERT_NE(at, std::string::npos) << json;
  json.replace(at, json.find(',', at) - at, "\"termination\": \"failed\"");
  std::ofstream(root_ / "out" / "a" / "fit.json") << json;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.skipped, 1);
  EXPECT_EQ(ReadFileText((root_ / "out" / "a" / "fit.json").string()).find("\"termination\": \"failed\""),
            std::string::npos);
}

TEST_F(CalibrationBatchTest, APerTrialFreezeOfATrialTheSpecimenLacksIsBadInput) {
  // "initial_displacement:<trial>" must name a fit trial of every specimen
  // with one (a's is quick-sine); ramp-only has none and is not asked.
  options_.fit.frozen.pop_back();  // initial_displacement (all of them)
  options_.fit.frozen.push_back("initial_displacement:nosuch");
  try {
    RunCalibrationBatch(files_, options_);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no fit trial 'nosuch'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(root_ / "out" / "a" / "fit.json"));
  options_.fit.frozen.back() = "initial_displacement:quick-sine";
  EXPECT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);
}

TEST_F(CalibrationBatchTest, AFitWhoseSimulationsAllFailSaysSoNotNan) {
  // The vises hold the horns with 1 mN and no damper (grip_slip): every
  // simulation runs away, no start has a cost. The fit is failed, its
  // fit.json says so and its log line has no "nan" (nor the 1.8e308 Ceres
  // holds a failed candidate at).
  options_.fit.rig.effects =
      EffectSet::FromEntries({EffectEntry{"grip_slip", {{"slip_force", 1e-3}, {"slip_damping", 0.0}}}});
  std::string lines;
  options_.log = [&](const std::string& line, bool) { lines += line + "\n"; };
  const BatchSummary s = RunCalibrationBatch(files_, options_);
  // Counted once, as failed (it was also counted as fitted before); the
  // ramp-only specimen is the one skipped.
  EXPECT_EQ(s.failed, 1);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.skipped, 1);
  EXPECT_NE(lines.find("a: failed, no usable cost"), std::string::npos) << lines;
  EXPECT_EQ(lines.find("nan"), std::string::npos) << lines;
  EXPECT_EQ(lines.find("e+308"), std::string::npos) << lines;
  EXPECT_NE(ReadFileText((root_ / "out" / "a" / "fit.json").string()).find("\"termination\": \"failed\""),
            std::string::npos);
}

TEST_F(CalibrationBatchTest, AFailingSpecimenDoesNotStopTheOthers) {
  // A parameter set whose start lies outside its bounds makes that fit throw
  // at run time; the other specimen still finishes.
  std::ofstream(root_ / "s" / "bad-start.yaml") << R"(schema_version: 1
specimen: bad-start
knee: T
side: lateral
geometry:
  parametric: {}
segmentation:
  cell_angle_deg: 30
parameter_sets:
  initial: {damping_ratio_s: 5.0}
trials:
  - name: quick-sine
    role: fit
    load: {shape: sine, frequency_Hz: 0.5, force_min_N: 4, force_max_N: 30, duration_s: 2}
    data: {file: data/quick-sine.csv}
)";
  files_.push_back((root_ / "s" / "bad-start.yaml").string());
  options_.jobs = 2;
  const BatchSummary s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.failed, 1);
  ASSERT_EQ(s.failed_specimens.size(), 1u);
  EXPECT_EQ(s.failed_specimens[0], "bad-start");
  EXPECT_TRUE(fs::exists(root_ / "out" / "bad-start" / "error.txt"));
  EXPECT_FALSE(fs::exists(root_ / "out" / "bad-start" / "fit.json"));
  EXPECT_TRUE(fs::exists(root_ / "out" / "a" / "fit.json"));
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A batch shares its cores among the fits still running: a fit alone (the
// other specimen has nothing to fit) asks for the batch's jobs x threads,
// and gets the same results as with one thread (each simulation its own
// ODE world, the Jacobian's columns kept by index).
TEST_F(CalibrationBatchTest, AFitAloneGetsTheBatchsCoresAndTheSameResults) {
  options_.fit.frozen.erase(std::find(options_.fit.frozen.begin(), options_.fit.frozen.end(), "k_r"));
  options_.fit.threads = 1;
  options_.out_dir = (root_ / "one").string();
  ASSERT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);

  // What the batch's thread rule gives a lone fit, seen through FitSpecimen.
  FitOptions fo = options_.fit;
  int asked = 0, answered = 0;
  fo.threads_now = [&] { ++asked; return answered = 2; };
  const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml((root_ / "s" / "a.yaml").string()));
  const FitSummary two = FitSpecimen(prepared, fo);
  fo.threads_now = nullptr;
  const FitSummary one = FitSpecimen(prepared, fo);
  EXPECT_GT(asked, 0);
  EXPECT_EQ(answered, 2);
  EXPECT_EQ(two.final_cost, one.final_cost);  // bit for bit
  EXPECT_EQ(two.simulations, one.simulations);
  EXPECT_EQ(two.final_parameters.FreeUnknowns(), one.final_parameters.FreeUnknowns());

  options_.jobs = 2;
  options_.out_dir = (root_ / "two").string();
  ASSERT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);
  for (const char* f : {"a/optimized_set.yaml", "a/history.tsv"})
    EXPECT_EQ(ReadText(root_ / "two" / f), ReadText(root_ / "one" / f)) << f;
}

}  // namespace
}  // namespace tessera
