// Tests for io/trial_data.h: a measured trial as the model uses it (read,
// signed, preprocessed, checked) and its error measures against a curve.
#include "io/trial_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>
#include <unistd.h>

#include "io/specimen_yaml.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

class TrialDataFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tessera_trial_data_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // 2 s at 100 Hz: displacement 1 + t mm, load 10 + 5 t N (times `sign`);
  // with_command: a command column command_N of 10 + 5 t N and the load 1 N
  // behind it, 9 + 5 t N (times `sign`), in cmd.csv.
  TrialDataDescription Ramp(double sign, bool with_command = false) {
    const std::string path = (dir_ / (with_command ? "cmd.csv" : "ramp.csv")).string();
    std::ofstream out(path);
    out << "time_s,displacement_mm,load_N" << (with_command ? ",command_N" : "") << "\n";
    char line[128];
    for (int i = 0; i <= 200; ++i) {
      const double t = 0.01 * i;
      const double load = with_command ? 9.0 + 5.0 * t : 10.0 + 5.0 * t;
      std::snprintf(line, sizeof(line), "%.2f,%.6f,%.6f", t, sign * (1.0 + t), sign * load);
      out << line;
      if (with_command) {
        std::snprintf(line, sizeof(line), ",%.6f", sign * (10.0 + 5.0 * t));
        out << line;
      }
      out << "\n";
    }
    TrialDataDescription d;
    d.file = path;
    d.filter = false;
    d.trim = false;
    return d;
  }

  static std::string Error(const TrialDataDescription& d) {
    try {
      LoadMeasuredTrial(d);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(TrialDataFile, SignsTurnAnExportSignedTheOtherWayIntoTheModelsConvention) {
  TrialDataDescription d = Ramp(-1.0);
  d.load_sign = -1.0;
  d.displacement_sign = -1.0;
  const MeasuredTrial m = LoadMeasuredTrial(d);
  ASSERT_EQ(m.trial.time_s.size(), 201u);
  // The file's -(1 + t) mm and -(10 + 5 t) N, each times -1.
  EXPECT_DOUBLE_EQ(m.trial.displacement_m[100], 2e-3);
  EXPECT_DOUBLE_EQ(m.trial.load_N[200], 20.0);
}

// drive: recorded_command drives the model with the data's command column,
// trimmed as the load is; a force command is the load's set-point, signed by
// load_sign too (an export with tension negative signs both). The file's
// command is -(10 + 5 t) N: at t = 2 s, 20 N once signed.
TEST_F(TrialDataFile, ARecordedCommandDrivesTheModelSignedAsTheLoad) {
  TrialDataDescription d = Ramp(-1.0, /*with_command=*/true);
  d.command_column = "command_N";
  d.command_unit = "N";
  d.drive = TrialDataDescription::Drive::kRecordedCommand;
  // Unsigned: never positive, rejected with the sign key to set.
  const std::string e = Error(d);
  EXPECT_NE(e.find("column 'command_N'"), std::string::npos) << e;
  EXPECT_NE(e.find("columns.load_sign: -1"), std::string::npos) << e;
  d.load_sign = d.displacement_sign = -1.0;
  const MeasuredTrial m = LoadMeasuredTrial(d);
  TrialDescription trial;
  trial.data = d;
  const LoadProfile p = DriveProfile(trial, &m);
  ASSERT_EQ(p.forces.size(), 201u);
  EXPECT_EQ(p.shape, LoadShape::kRecorded);
  EXPECT_DOUBLE_EQ(p.forces[200], 20.0);  // the command, not the load (19 N)
  EXPECT_DOUBLE_EQ(p.times[200], 2.0);
  // The other drives: the measured load, and the trial's nominal profile.
  trial.data->drive = TrialDataDescription::Drive::kMeasuredLoad;
  EXPECT_DOUBLE_EQ(DriveProfile(trial, &m).forces[200], 19.0);
  trial.data->drive = TrialDataDescription::Drive::kCommand;
  trial.load.shape = LoadShape::kSine;
  EXPECT_EQ(DriveProfile(trial, &m).shape, LoadShape::kSine);
}

// A load that is never positive drives the model backwards (the run then
// fails on a lost contact): rejected with the column and the key to set.
TEST_F(TrialDataFile, ALoadNeverPositiveIsRejectedNamingTheColumnAndTheSignKey) {
  const std::string e = Error(Ramp(-1.0));
  EXPECT_NE(e.find("ramp.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("column 'load_N'"), std::string::npos) << e;
  EXPECT_NE(e.find("columns.load_sign: -1"), std::string::npos) << e;
  TrialDataDescription bad = Ramp(1.0);
  bad.load_sign = 0.5;
  EXPECT_NE(Error(bad).find("must be 1 or -1"), std::string::npos);
  // Driven by the trial's command, the measured load is not used: no check.
  TrialDataDescription command = Ramp(-1.0);
  command.drive = TrialDataDescription::Drive::kCommand;
  EXPECT_NO_THROW(LoadMeasuredTrial(command));
}

// Data that leave no sample to compare would score any model as a perfect
// fit (RMSE 0 over 0 samples): the keys that did it are named.
TEST_F(TrialDataFile, PreprocessingThatLeavesNothingToCompareIsRejected) {
  TrialDataDescription d = Ramp(1.0);
  d.skip_after_trigger = 100.0;  // the data span 2 s
  EXPECT_NE(Error(d).find("preprocessing.skip_after_trigger_s"), std::string::npos) << Error(d);
  d = Ramp(1.0);
  d.trim = true;
  d.trigger_velocity = 1e-4;  // the 1 mm/s ramp fires it at once
  d.window = 0.001;           // less than one 10 ms step
  EXPECT_NE(Error(d).find("preprocessing (window_s"), std::string::npos) << Error(d);
  // At the edge: a skip of 2 s leaves the last sample, at 2.00 s; 2.001 s none.
  d = Ramp(1.0);
  d.skip_after_trigger = 2.0;
  EXPECT_NO_THROW(LoadMeasuredTrial(d));
  d.skip_after_trigger = 2.001;
  EXPECT_NE(Error(d).find("preprocessing.skip_after_trigger_s"), std::string::npos) << Error(d);
}

// A problem found only once the data are read is reported as the loader's
// errors are: the specimen file, the line and column of the key that set it
// (the most specific one the file has), its dotted path, and the CSV.
TEST_F(TrialDataFile, ProblemsFoundInTheDataNameTheSpecimenFilesLineAndKey) {
  Ramp(-1.0);  // writes ramp.csv: load and displacement negative
  // Lines (1-based) of the keys below: 11 `data:`, 12 `file:`,
  // 13 `columns:`, 14 `load:`, 15 `preprocessing:`, 16 `filter:`,
  // 17 `cutoff_Hz:`, 18 `trim:`, 19 `window_s:`; each key's column is its
  // first character (7 for data's keys, 9 below them).
  auto specimen = [&](const std::string& preprocessing, const std::string& columns) {
    return "schema_version: 1\nspecimen: s\nknee: T\nside: lateral\ngeometry:\n  parametric: {}\n"
           "trials:\n  - name: t\n    role: validate\n    load: {shape: ramp, rate_N_per_s: 10, preload_N: 0.1, force_max_N: 0, duration_s: 0.5}\n"
           "    data:\n      file: ramp.csv\n      columns:\n        load: " + columns +
           "\n      preprocessing:\n" + preprocessing;
  };
  struct Case {
    std::string preprocessing, columns, key, what;
    int line, column;
  };
  const std::vector<Case> cases = {
      // A driving load never positive: at columns.load (no load_sign key).
      {"        filter: false\n        cutoff_Hz: 10\n        trim: false\n", "load_N",
       "trials[0].data.columns.load", "column 'load_N': the load is never positive", 14, 9},
      // A cutoff above half the 100 Hz rate: at cutoff_Hz.
      {"        filter: true\n        cutoff_Hz: 60\n        trim: false\n", "load_N",
       "trials[0].data.preprocessing.cutoff_Hz", "cutoff must satisfy", 17, 9},
      // A window shorter than one sample step: at window_s.
      {"        filter: false\n        cutoff_Hz: 10\n        trim: true\n        window_s: 0.001\n"
       "        trigger_velocity_mm_per_s: 0.1\n",
       "load_N", "trials[0].data.preprocessing.window_s", "keeps fewer than 2 samples", 19, 9},
  };
  for (const Case& c : cases) {
    const std::string yaml = (dir_ / "s.yaml").string();
    std::ofstream(yaml) << specimen(c.preprocessing, c.columns);
    const SpecimenDescription spec = LoadSpecimenYaml(yaml);
    ASSERT_EQ(spec.trials.size(), 1u);
    ASSERT_TRUE(spec.trials[0].data.has_value());
    TrialDataDescription d = *spec.trials[0].data;
    // The first case reads the file's negative load as it is; the others
    // read load and displacement positive, so only the key under test can
    // fail.
    if (c.key != "trials[0].data.columns.load") d.load_sign = d.displacement_sign = -1.0;
    try {
      LoadMeasuredTrial(d);
      ADD_FAILURE() << c.key << ": no error";
    } catch (const SpecimenYamlError& e) {
      EXPECT_EQ(e.file(), yaml) << e.what();
      EXPECT_EQ(e.key(), c.key) << e.what();
      EXPECT_EQ(e.line(), c.line) << e.what();
      EXPECT_EQ(e.column(), c.column) << e.what();
      EXPECT_NE(e.reason().find("ramp.csv"), std::string::npos) << e.what();
      EXPECT_NE(e.reason().find(c.what), std::string::npos) << e.what();
    }
  }
  // A description built in code has no locations: the same checks, as
  // std::invalid_argument naming the CSV.
  TrialDataDescription code = Ramp(-1.0);
  try {
    LoadMeasuredTrial(code);
    ADD_FAILURE() << "no error";
  } catch (const SpecimenYamlError& e) {
    ADD_FAILURE() << "a location where none was given: " << e.what();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ramp.csv: column 'load_N'"), std::string::npos) << e.what();
  }
}

// Closed form: a simulated curve 1 um above the measured one everywhere has
// RMSE 1 um over every compared sample; no compared sample gives NaN, not 0.
TEST_F(TrialDataFile, ErrorMeasuresAgainstAShiftedCurveAndWithoutSamples) {
  TrialDataDescription d = Ramp(1.0);
  d.skip_after_trigger = 0.5;
  const MeasuredTrial m = LoadMeasuredTrial(d);
  TrialSeries sim;
  for (int i = 0; i <= 40; ++i) {  // a coarser grid: the interpolation is exact on a line
    const double t = 0.05 * i;
    sim.time.push_back(t);
    sim.displacement.push_back(1e-3 * (1.0 + t) + 1e-6);
  }
  const ErrorMeasures e = CompareWithMeasured(sim, m);
  EXPECT_EQ(e.samples, 151);  // t = 0.50 ... 2.00 s
  EXPECT_NEAR(e.rmse, 1e-6, 1e-12);
  EXPECT_NEAR(e.max_measured, 3e-3, 1e-12);
  MeasuredTrial late = m;
  late.compare_from = 5.0;  // after the curve's end
  const ErrorMeasures none = CompareWithMeasured(sim, late);
  EXPECT_EQ(none.samples, 0);
  EXPECT_TRUE(std::isnan(none.rmse));
}

}  // namespace
}  // namespace tessera
