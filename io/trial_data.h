#pragma once
// A trial's measured data as the simulation uses them: read (trial_csv.h),
// preprocessed as the thesis did (trial_preprocessing.h), turned into the
// force that drives the model, and compared with a simulated curve.
#include <string>
#include <vector>

#include "fixtures/specimen.h"
#include "fixtures/vblock_rig.h"
#include "io/json_writer.h"
#include "io/trial_preprocessing.h"

namespace tessera {

struct MeasuredTrial {
  std::string file;
  std::vector<std::string> metadata_lines;  // the CSV's comment header
  PreprocessedTrial trial;                  // times re-zeroed at the window start
  double compare_from = 0.0;                // s; error measures use t >= this
};

// Reads and preprocesses. @throws TrialFileError (bad file) or
// std::invalid_argument (bad options). A trigger that never fires is
// returned as a status in trial.summary.
MeasuredTrial LoadMeasuredTrial(const TrialDataDescription& data);

// The YAML names of TrialDataDescription::Drive (a trial data's `drive:`),
// in the enum's order, and one of them.
const std::vector<std::string>& DriveNames();
const std::string& DriveName(TrialDataDescription::Drive drive);

// The preprocessed measured load as a recorded load profile (t from 0).
LoadProfile MeasuredLoadProfile(const MeasuredTrial& measured);

// The preprocessed recorded command (the data's command column, trimmed at
// the trigger as the load is; N) as a recorded load profile (t from 0).
// @throws std::invalid_argument when the data have no command column.
LoadProfile MeasuredCommandProfile(const MeasuredTrial& measured);

// What drives `trial`'s model (TrialDataDescription::drive): the measured
// load, the recorded command, or the trial's nominal `load` profile (also
// for a trial without data or without `measured`).
LoadProfile DriveProfile(const TrialDescription& trial, const MeasuredTrial* measured);

// Error measures of thesis Table 8 over the compared samples: RMSE, maximum
// measured displacement, NRMS = RMSE / max measured displacement.
struct ErrorMeasures {
  int samples = 0;
  double rmse = 0.0;               // m
  double max_measured = 0.0;       // m
  double max_simulated = 0.0;      // m
  double nrms = 0.0;               // dimensionless
  std::vector<double> time;        // s, of the measured samples
  std::vector<double> simulated;   // m, interpolated at those times
  std::vector<double> measured;    // m
};

// Simulated displacement interpolated linearly at the measured times (the
// simulation's t = 0 is the window start). Without a curve (fewer than 2
// samples: a run that failed at once) RMSE, NRMS and the simulated maximum
// are NaN and the measured one is MaxMeasuredDisplacement.
ErrorMeasures CompareWithMeasured(const TrialSeries& simulated, const MeasuredTrial& measured);

// The largest measured displacement over the compared samples (t >=
// compare_from), m; 0 when none rises above 0.
double MaxMeasuredDisplacement(const MeasuredTrial& measured);

// The interpolation CompareWithMeasured uses, per compared sample: the
// measured sample i, the simulated sample j and weight u, value =
// (1 - u) v[j] + u v[j + 1].
struct SampleInterpolation {
  size_t i = 0;
  size_t j = 0;
  double u = 0.0;
};
std::vector<SampleInterpolation> InterpolationAtMeasuredTimes(const std::vector<double>& sim_time,
                                                              const MeasuredTrial& measured);

// The displacement tangents (TrialSeries::displacement_tangent) at the
// compared samples, interpolated as the displacement is: samples x columns
// (m per unit of each column's parameter).
Eigen::MatrixXd CompareTangentsWithMeasured(const TrialSeries& simulated,
                                            const MeasuredTrial& measured);

// What preprocessing did, for result files.
JsonValue PreprocessingToJson(const PreprocessingSummary& s, const TrialDataDescription& d);

}  // namespace tessera
