// Tests for io/simulation_export.cc: what <trial>.csv and <trial>.json hold
// for a completed trial, and that a trial which did not complete has no
// maximum or error measures (null, not the 0 of an empty comparison).
#include "io/simulation_export.h"

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "io/atomic_file.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// A trial of three output samples, displacement 0, 1 and 2 mm against
// measured 0, 1 and 1 mm: residuals 0, 0, 1 mm, so RMSE = sqrt(1 / 3) mm =
// 0.5773502692 mm and NRMS = RMSE / max measured (1 mm) = 0.5773502692.
TrialExport ThreeSampleTrial(TrialTermination termination) {
  TrialExport e;
  e.specimen = "s";
  e.trial = "t";
  e.parameter_set = "initial";
  e.preprocessing = JsonValue::Object();
  TrialSeries& s = e.result.series;
  for (int k = 0; k < 3; ++k) {
    s.time.push_back(0.01 * k);
    s.force.push_back(10.0 * k);
    s.displacement.push_back(1e-3 * k);
    s.horn_reaction_first.push_back(Eigen::Vector3d::Zero());
    s.horn_reaction_last.push_back(Eigen::Vector3d::Zero());
    s.equilibrium_error.push_back(0.0);
  }
  e.result.summary.termination = termination;
  e.result.summary.max_displacement = 2e-3;
  ErrorMeasures m;
  m.samples = 3;
  m.time = s.time;
  m.simulated = s.displacement;
  m.measured = {0.0, 1e-3, 1e-3};
  m.rmse = std::sqrt(1e-6 / 3.0);
  m.max_measured = 1e-3;
  m.max_simulated = 2e-3;
  m.nrms = m.rmse / m.max_measured;
  e.errors = m;
  return e;
}

class SimulationExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera_export_test." + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(SimulationExportTest, ACompletedTrialHasItsMaximumAndErrorMeasures) {
  const std::vector<std::string> paths =
      WriteTrialExport(dir_.string(), ThreeSampleTrial(TrialTermination::kCompleted), false);
  ASSERT_EQ(paths.size(), 2u);
  const std::string json = ReadFileText(paths[1]);
  EXPECT_NE(json.find("\"status\": \"completed\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"max_displacement_mm\": 2"), std::string::npos) << json;
  EXPECT_NE(json.find("\"rmse_mm\": 0.57735"), std::string::npos) << json;
  EXPECT_NE(json.find("\"nrms\": 0.57735"), std::string::npos) << json;
  EXPECT_EQ(json.find("null"), std::string::npos) << json;
  const std::string csv = ReadFileText(paths[0]);
  EXPECT_NE(csv.find("measured_displacement_mm"), std::string::npos) << csv;
}

// The diagnosis a caller adds (the simulate command: calibrate's noise
// floor and residual signature) goes beside the error measures; without
// it nothing is written for it.
TEST_F(SimulationExportTest, TheCallersNoiseFloorAndResidualSignatureAreWrittenWithTheErrors) {
  TrialExport e = ThreeSampleTrial(TrialTermination::kCompleted);
  EXPECT_EQ(ReadFileText(WriteTrialExport(dir_.string(), e, false)[1]).find("noise_floor"), std::string::npos);
  e.noise_floor = 0.5e-3;  // m; the RMSE is 0.57735 mm
  JsonValue signature = JsonValue::Object();
  signature.Set("lag_s", 0.25);
  e.residual_signature = signature;
  const std::string json = ReadFileText(WriteTrialExport(dir_.string(), e, false)[1]);
  EXPECT_NE(json.find("\"noise_floor_mm\": 0.5"), std::string::npos) << json;
  EXPECT_NE(json.find("\"rmse_over_noise_floor\": 1.1547"), std::string::npos) << json;
  EXPECT_NE(json.find("\"residual_signature\": {\n    \"lag_s\": 0.25"), std::string::npos) << json;
}

TEST_F(SimulationExportTest, ATrialThatDidNotCompleteHasNoMaximumOrErrorMeasures) {
  for (TrialTermination t : {TrialTermination::kUnstable, TrialTermination::kFailed}) {
    const std::vector<std::string> paths = WriteTrialExport(dir_.string(), ThreeSampleTrial(t), false);
    const std::string json = ReadFileText(paths[1]);
    EXPECT_EQ(json.find("\"status\": \"completed\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"max_displacement_mm\": null"), std::string::npos) << json;
    EXPECT_NE(json.find("\"rmse_mm\": null"), std::string::npos) << json;
    EXPECT_NE(json.find("\"nrms\": null"), std::string::npos) << json;
    EXPECT_NE(json.find("\"max_simulated_displacement_mm\": null"), std::string::npos) << json;
    // What was measured stays: the data are not the run's.
    EXPECT_NE(json.find("\"max_measured_displacement_mm\": 1"), std::string::npos) << json;
  }
}

TEST_F(SimulationExportTest, PosesCarryTheirOwnTimes) {
  // Poses at steps of 0.02 s while the curves are sampled every 0.01 s
  // (the simulate command's defaults): each frame's time_s is its pose's
  // time, 0.02 k, not k times the curves' period.
  TrialExport e = ThreeSampleTrial(TrialTermination::kCompleted);
  TrialSeries& s = e.result.series;
  for (int k = 0; k < 2; ++k) {
    SegmentPose pose;
    pose.p_WoSo_W = Eigen::Vector3d(1e-3 * k, 0.0, 0.0);
    s.poses.push_back({pose});
    s.pose_time.push_back(0.02 * k);
  }
  WriteTrialExport(dir_.string(), e, true);
  const std::string json = ReadFileText((dir_ / "t.poses.json").string());
  EXPECT_NE(json.find("\"time_s\": 0.02"), std::string::npos) << json;
  EXPECT_EQ(json.find("\"time_s\": 0.01"), std::string::npos) << json;
  // Poses without their times are an internal error, not a file.
  s.pose_time.pop_back();
  EXPECT_THROW(WriteTrialExport(dir_.string(), e, true), std::logic_error);
}

}  // namespace
}  // namespace tessera
