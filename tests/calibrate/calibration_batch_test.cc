#include "calibrate/calibration_batch.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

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

// A resumed batch keeps a finished fit only while it was made from the same
// inputs (fit.json's inputs_fingerprint): a changed specimen file, data file
// or fit option refits the specimen; a fit.json without a fingerprint
// (written before them) is kept.
TEST_F(CalibrationBatchTest, AResumedBatchRefitsASpecimenWhoseInputsChanged) {
  ASSERT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);
  const fs::path fit_json = root_ / "out" / "a" / "fit.json";
  const std::string first = YAML::LoadFile(fit_json.string())["inputs_fingerprint"].as<std::string>();
  EXPECT_EQ(first, InputsFingerprint(LoadSpecimenYaml(files_[0]), options_.fit));
  EXPECT_EQ(first.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(first.size(), 8u + 16u);
  // Unchanged: skipped; also with other threads and jobs, on which no
  // result depends (a batch resumed with --jobs 1 must not refit).
  BatchSummary s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.refitted_stale, 0);
  BatchOptions other_cores = options_;
  other_cores.fit.threads = options_.fit.threads + 3;
  other_cores.jobs = 2;
  s = RunCalibrationBatch(files_, other_cores);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.refitted_stale, 0);
  // A fit option changed: fitted again, with the new fingerprint.
  options_.fit.max_iterations = 3;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.refitted_stale, 1);
  const std::string second = YAML::LoadFile(fit_json.string())["inputs_fingerprint"].as<std::string>();
  EXPECT_NE(second, first);
  // The data file changed (one more digit in its last row's load): again.
  const std::string data = LoadSpecimenYaml(files_[0]).trials[0].data->file;
  std::string text = ReadFileText(data);
  const size_t last_digit = text.find_last_of("0123456789");
  ASSERT_NE(last_digit, std::string::npos);
  text.insert(last_digit + 1, "1");
  std::ofstream(data) << text;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.refitted_stale, 1);
  // The specimen file changed (a comment): again.
  std::ofstream(files_[0], std::ios::app) << "# edited\n";
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.refitted_stale, 1);
  EXPECT_EQ(s.fitted, 1);
  // A fit.json without the key is a finished fit of unknown inputs: kept.
  std::string json = ReadFileText(fit_json.string());
  const size_t key = json.find("\"inputs_fingerprint\"");
  ASSERT_NE(key, std::string::npos);
  const size_t value_open = json.find('"', json.find(':', key));
  const size_t value_close = json.find('"', value_open + 1);
  json.replace(key, value_close + 1 - key, "\"no_fingerprint\": 0");
  ASSERT_NO_THROW(YAML::Load(json)) << json.substr(key, 80);
  std::ofstream(fit_json) << json;
  options_.fit.max_iterations = 2;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.skipped, 2);
}

// The curves at the optimum (DIR/<specimen>/trials/, what `tessera report`
// draws) are the curves the fit scored: the trial's RMSE in the export
// equals fit.json's, and the RMS of the CSV's residual column is that RMSE.
// Tolerances: both JSON files print %.10g (relative 5e-10 each); the CSV
// prints residuals to 9 significant digits, so the RMS of 1000-odd of them
// agrees to about 1e-8 relative: kCsvRelative 1e-6 leaves a wide margin
// and still fails for any other parameter set (the fit moved the RMSE by
// far more than that).
TEST_F(CalibrationBatchTest, WritesEachTrialsCurveAtTheOptimumAsTheFitScoredIt) {
  constexpr double kJsonRelative = 2e-9;
  constexpr double kCsvRelative = 1e-6;
  ASSERT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);
  const fs::path trials = root_ / "out" / "a" / "trials";
  ASSERT_TRUE(fs::exists(trials / "quick-sine.csv"));
  ASSERT_TRUE(fs::exists(trials / "quick-sine.json"));
  const YAML::Node fit = YAML::LoadFile((root_ / "out" / "a" / "fit.json").string());
  const YAML::Node exported = YAML::LoadFile((trials / "quick-sine.json").string());
  const double fit_rmse = fit["trials"][0]["rmse_mm"].as<double>();
  const double initial_rmse = fit["trials_initial"][0]["rmse_mm"].as<double>();
  // The fit moved the RMSE by far more than the tolerances below.
  constexpr double kMovedRelative = 1e-3;
  ASSERT_GT(std::abs(initial_rmse - fit_rmse), kMovedRelative * fit_rmse);
  EXPECT_NEAR(exported["errors"]["rmse_mm"].as<double>(), fit_rmse, kJsonRelative * fit_rmse);
  EXPECT_EQ(exported["status"].as<std::string>(), "completed");

  std::ifstream csv(trials / "quick-sine.csv");
  std::string line;
  double sum_sq = 0.0;
  int rows = 0;
  bool header = false;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      EXPECT_EQ(line, "time_s,force_N,displacement_mm,measured_displacement_mm,residual_mm");
      header = true;
      continue;
    }
    const double residual = std::stod(line.substr(line.rfind(',') + 1));
    sum_sq += residual * residual;
    ++rows;
  }
  ASSERT_GT(rows, 100);
  EXPECT_NEAR(std::sqrt(sum_sq / rows), fit_rmse, kCsvRelative * fit_rmse);

  // A refit replaces the folder whole: nothing of an earlier fit stays.
  std::ofstream(trials / "stale.csv") << "time_s\n";
  options_.force = true;
  ASSERT_EQ(RunCalibrationBatch(files_, options_).fitted, 1);
  EXPECT_FALSE(fs::exists(trials / "stale.csv"));
  EXPECT_TRUE(fs::exists(trials / "quick-sine.csv"));

  // A refit that fails (the vises hold with 1 mN: every simulation runs
  // away) leaves no curve of the earlier fit beside its failed fit.json.
  options_.fit.rig.effects =
      EffectSet::FromEntries({EffectEntry{"grip_slip", {{"slip_force", 1e-3}, {"slip_damping", 0.0}}}});
  EXPECT_EQ(RunCalibrationBatch(files_, options_).failed, 1);
  EXPECT_FALSE(fs::exists(trials));
  EXPECT_NE(ReadFileText((root_ / "out" / "a" / "fit.json").string()).find("\"termination\": \"failed\""),
            std::string::npos);
  // No covariance: the one free parameter is undetermined, said why (an
  // empty list read "Undetermined: none" in the report).
  const YAML::Node id = YAML::LoadFile((root_ / "out" / "a" / "fit.json").string())["identifiability"];
  ASSERT_TRUE(id["undetermined"].IsSequence());
  ASSERT_EQ(id["undetermined"].size(), 1u);
  EXPECT_EQ(id["undetermined"][0].as<std::string>(), "k_theta");
  EXPECT_EQ(id["undetermined_reasons"]["k_theta"].as<std::string>(), "no covariance");
}

// A cluster's array job: each shard fits its own specimens (position i
// with i % N == K - 1) and writes no tables; the run without shards after
// them skips every finished fit and writes the tables.
TEST_F(CalibrationBatchTest, ShardsSplitTheSpecimensAndLeaveTheTablesToTheRunWithout) {
  const fs::path out = root_ / "out";
  options_.shard_count = 2;
  options_.shard_index = 1;  // --shard 2/2: ramp-only, which has nothing to fit
  BatchSummary s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.skipped, 1);
  EXPECT_EQ(s.other_shards, 1);
  EXPECT_FALSE(fs::exists(out / "a" / "fit.json"));
  options_.shard_index = 0;  // --shard 1/2: a
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.other_shards, 1);
  EXPECT_TRUE(fs::exists(out / "a" / "fit.json"));
  for (const char* table : {"summary.md", "summary.csv", "nominal.md"})
    EXPECT_FALSE(fs::exists(out / table)) << table;
  const auto written = fs::last_write_time(out / "a" / "fit.json");
  options_.shard_count = 1;
  options_.shard_index = 0;
  s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 0);
  EXPECT_EQ(s.skipped, 2);
  EXPECT_EQ(s.other_shards, 0);
  EXPECT_EQ(fs::last_write_time(out / "a" / "fit.json"), written);
  EXPECT_TRUE(fs::exists(out / "summary.md"));
  EXPECT_NE(ReadFileText((out / "summary.md").string()).find("| a optimized |"), std::string::npos);
  // A shard outside its count is bad input.
  for (const auto& [index, count] : {std::pair{2, 2}, std::pair{-1, 2}, std::pair{0, 0}}) {
    options_.shard_index = index;
    options_.shard_count = count;
    EXPECT_THROW(RunCalibrationBatch(files_, options_), std::invalid_argument) << index << "/" << count;
  }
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

// Thesis Table 9 over the usable fits, in the thesis's units: with a second
// specimen b (a's data, K_theta started at 500 N/mm) the nominal mean of
// K_theta is the mean of the two fits' optimized values as fit.json gives
// them (N/mm). Failed fits (every simulation runs away: the grip effect of
// the test above) have no optimized set and are not averaged; and a batch
// with fewer than two fitted specimens removes the tables an earlier batch
// left, so they never describe other fits.
TEST_F(CalibrationBatchTest, NominalSetsAreOverUsableFitsInThesisUnitsAndNeverStale) {
  std::string b = ReadFileText(files_[0]);
  b.replace(b.find("specimen: a"), 11, "specimen: b");
  ASSERT_EQ(b.find("parameter_sets"), std::string::npos) << b;
  b += "\nparameter_sets:\n  initial: {k_theta_N_per_mm: 500}\n";
  std::ofstream(root_ / "s" / "b.yaml") << b;
  const std::vector<std::string> both = {files_[0], (root_ / "s" / "b.yaml").string()};
  const fs::path out = root_ / "out";
  auto k_theta = [&](const std::string& specimen) -> double {
    const YAML::Node fit = YAML::LoadFile((out / specimen / "fit.json").string());
    for (const YAML::Node& q : fit["parameters"])
      if (q["name"].as<std::string>() == "k_theta") return q["optimized"].as<double>();
    return NAN;
  };
  // Failed fits: no optimized_set.yaml, "termination: failed" in their
  // table column, no nominal tables.
  BatchOptions failing = options_;
  failing.fit.rig.effects =
      EffectSet::FromEntries({EffectEntry{"grip_slip", {{"slip_force", 1e-3}, {"slip_damping", 0.0}}}});
  BatchSummary s = RunCalibrationBatch(both, failing);
  EXPECT_EQ(s.failed, 2);
  EXPECT_FALSE(fs::exists(out / "a" / "optimized_set.yaml"));
  EXPECT_NE(ReadFileText((out / "a" / "table_column.tsv").string()).find("termination\t\tfailed\n"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(out / "nominal.md"));
  // Usable fits: Table 9 in N/mm.
  s = RunCalibrationBatch(both, options_);
  ASSERT_EQ(s.fitted, 2);
  // (Two iterations end on "no_convergence": a usable end point all the same.)
  EXPECT_NE(ReadFileText((out / "a" / "table_column.tsv").string()).find("termination\t\tno_convergence\n"),
            std::string::npos) << ReadFileText((out / "a" / "table_column.tsv").string());
  const std::string md = ReadFileText((out / "nominal.md").string());
  EXPECT_NE(md.find("| k_theta (N/mm) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| t_z (N*mm/deg) |"), std::string::npos) << md;
  EXPECT_EQ(md.find("SI"), std::string::npos) << md;
  std::ifstream csv(out / "nominal_sets.csv");
  std::string line, k_row;
  while (std::getline(csv, line))
    if (line.rfind("k_theta,", 0) == 0) k_row = line;
  ASSERT_FALSE(k_row.empty());
  // k_theta,N/mm,<mean>,<median>,<average>: with two specimens all three
  // are the mean, printed to FormatCell's 4 significant digits.
  const double mean = 0.5 * (k_theta("a") + k_theta("b"));
  const double printed = std::stod(k_row.substr(k_row.find(",N/mm,") + 6));
  EXPECT_NEAR(printed, mean, 5e-4 * mean) << k_row;
  EXPECT_TRUE(fs::exists(out / "nominal.csv"));
  // A folder an older version left: a failed fit.json beside an
  // optimized_set.yaml (its start set). Here the ramp-only specimen's,
  // which this batch skips (no fit trial) but whose folder the nominal
  // tables read: still over the two usable fits.
  fs::create_directories(out / "ramp-only");
  fs::copy_file(out / "a" / "optimized_set.yaml", out / "ramp-only" / "optimized_set.yaml");
  std::ofstream(out / "ramp-only" / "fit.json") << "{\"termination\": \"failed\"}\n";
  RunCalibrationBatch({files_[0], files_[1], (root_ / "s" / "b.yaml").string()}, options_);
  EXPECT_NE(ReadFileText((out / "nominal.md").string()).find("over 2 fitted specimens"), std::string::npos)
      << ReadFileText((out / "nominal.md").string());
  // One specimen refitted alone: the two-specimen tables are removed.
  BatchOptions force = options_;
  force.force = true;
  RunCalibrationBatch({files_[0]}, force);
  EXPECT_FALSE(fs::exists(out / "nominal.md"));
  EXPECT_FALSE(fs::exists(out / "nominal.csv"));
  EXPECT_FALSE(fs::exists(out / "nominal_sets.csv"));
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

// A specimen whose folder cannot be made (a file stands in its place) fails
// on its own, and so does writing its error.txt there: the batch reports
// both and the other specimen finishes (two jobs: an exception escaping a
// worker thread would end the process).
TEST_F(CalibrationBatchTest, ASpecimenWhoseFolderCannotBeWrittenFailsAloneEvenWithoutItsErrorFile) {
  std::ofstream(root_ / "s" / "b.yaml") << ReadFileText(files_[0]).replace(
      ReadFileText(files_[0]).find("specimen: a"), 11, "specimen: b");
  files_.push_back((root_ / "s" / "b.yaml").string());
  fs::create_directories(root_ / "out");
  std::ofstream(root_ / "out" / "b") << "not a folder\n";
  options_.jobs = 2;
  const BatchSummary s = RunCalibrationBatch(files_, options_);
  EXPECT_EQ(s.fitted, 1);
  EXPECT_EQ(s.failed, 1);
  ASSERT_EQ(s.failed_specimens.size(), 1u);
  EXPECT_EQ(s.failed_specimens[0], "b");
  bool said = false;
  for (const std::string& m : s.messages) said = said || m.find("error.txt was not written") != std::string::npos;
  EXPECT_TRUE(said);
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
