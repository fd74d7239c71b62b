#include "io/trial_data.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "io/specimen_yaml.h"
#include "io/trial_csv.h"

namespace tessera {
namespace {

// Bad input found once the data are read: at the first of `keys` (paths
// below the trial's `data`, TrialDataDescription::locations) that the
// specimen file set, as the loader's errors are (file, line, key), the CSV
// named in `what`; with no location (a description built in code), `what`
// alone.
[[noreturn]] void FailAt(const TrialDataDescription& d, std::initializer_list<const char*> keys,
                         const std::string& what) {
  for (const char* k : keys) {
    const auto it = d.locations.find(k);
    if (it == d.locations.end()) continue;
    const TrialDataDescription::KeyLocation& l = it->second;
    throw SpecimenYamlError(l.file, l.line, l.column, l.key, what);
  }
  throw std::invalid_argument(what);
}

}  // namespace

MeasuredTrial LoadMeasuredTrial(const TrialDataDescription& d) {
  TrialColumns columns;
  columns.time = d.time_column;
  columns.time_unit = d.time_unit;
  columns.displacement = d.displacement_column;
  columns.displacement_unit = d.displacement_unit;
  columns.load = d.load_column;
  columns.load_unit = d.load_unit;
  columns.command = d.command_column;
  columns.command_unit = d.command_unit;
  columns.delimiter = d.delimiter;
  columns.decimal = d.decimal;
  columns.preamble_lines = static_cast<std::size_t>(d.preamble_lines);
  TrialCsv csv = ReadTrialCsv(d.file, columns);
  if (!(d.displacement_sign == 1.0 || d.displacement_sign == -1.0) || !(d.load_sign == 1.0 || d.load_sign == -1.0))
    FailAt(d, {"columns.displacement_sign", "columns.load_sign", "columns", ""},
           d.file + ": columns.displacement_sign and load_sign must be 1 or -1");
  for (double& x : csv.trial.displacement_m) x *= d.displacement_sign;
  for (double& f : csv.trial.load_N) f *= d.load_sign;
  // A force command is the load's set-point: signed as the load is.
  if (IsForceUnit(d.command_unit))
    for (double& f : csv.trial.command) f *= d.load_sign;
  PreprocessingOptions o;
  o.filter_enabled = d.filter;
  o.cutoff_hz = d.cutoff;
  o.trim_enabled = d.trim;
  o.trigger_velocity_mps = d.trigger_velocity;
  o.window_s = d.window;
  o.ramp_stop_fraction = d.ramp_stop_fraction;
  o.rezero_time = true;
  MeasuredTrial m;
  m.file = d.file;
  m.metadata_lines = csv.metadata_lines;
  // The filter's and the trim's checks against the data (a cutoff at or
  // above half the sample rate, too few samples for the filter) come back
  // at the specimen file's line and key (FailAt), naming the data file.
  try {
    m.trial = Preprocess(csv.trial, o);
  } catch (const std::invalid_argument& e) {
    // The key: the cutoff's (a cutoff at or above half the sample rate), the
    // filter's (a record too short to filter), else the data's.
    const std::string why = e.what();
    const std::string what = d.file + ": preprocessing (preprocessing.cutoff_Hz, .filter, .window_s): " + why;
    if (why.find("DesignButterworthLowPass") != std::string::npos)
      FailAt(d, {"preprocessing.cutoff_Hz", "preprocessing", ""}, what);
    if (why.find("FiltFilt") != std::string::npos) FailAt(d, {"preprocessing.filter", "preprocessing", ""}, what);
    FailAt(d, {""}, what);
  }
  m.compare_from = d.skip_after_trigger;
  if (m.trial.summary.ok()) {
    // What the preprocessing kept must leave samples to compare: a window
    // or skip that leaves none would score any model as a perfect fit.
    const std::vector<double>& t = m.trial.time_s;
    if (t.size() < 2)
      FailAt(d, {"preprocessing.window_s", "preprocessing.ramp_stop_fraction", "preprocessing", ""},
             d.file + ": preprocessing (window_s " + std::to_string(d.window) + " s" +
                 (d.ramp_stop_fraction ? ", ramp_stop_fraction" : "") + ") keeps fewer than 2 samples");
    if (!(t.back() >= m.compare_from - 1e-12))
      FailAt(d, {"preprocessing.skip_after_trigger_s", "preprocessing", ""},
             d.file + ": preprocessing.skip_after_trigger_s (" + std::to_string(d.skip_after_trigger) +
                 " s) leaves no sample to compare (the kept data span " + std::to_string(t.back()) +
                 " s)");
    // A load that drives the model must push the way the model's does
    // (positive in the loading direction, io/trial_preprocessing.h). An
    // export whose load is signed the other way (tension negative) drives
    // the model backwards, so the run fails on a lost contact; say so here,
    // with the column. (Driven by the command, the measured load is unused.)
    double max_load = -INFINITY;
    for (double f : m.trial.load_N) max_load = std::max(max_load, f);
    if (d.drive == TrialDataDescription::Drive::kMeasuredLoad && !(max_load > 0.0))
      FailAt(d, {"columns.load_sign", "columns.load", "columns", ""},
             d.file + ": column '" + d.load_column + "': the load is never positive after preprocessing (max " +
                 std::to_string(max_load) +
                 " N); the model needs it positive in the loading direction "
                 "(an export that signs it the other way: columns.load_sign: -1)");
    // Driven by the recorded command: the column must be there after the
    // trim and push the model's way.
    if (d.drive == TrialDataDescription::Drive::kRecordedCommand) {
      double max_command = -INFINITY;
      for (double f : m.trial.command) max_command = std::max(max_command, f);
      if (m.trial.command.size() != m.trial.time_s.size() || !(max_command > 0.0))
        FailAt(d, {"drive", "columns.command", "columns", ""},
               d.file + ": column '" + d.command_column +
                   "': the recorded command that drives the model (drive: recorded_command) is never "
                   "positive after preprocessing (an export that signs the load the other way: "
                   "columns.load_sign: -1, which signs a force command too)");
    }
  }
  return m;
}

const std::vector<std::string>& DriveNames() {
  static const std::vector<std::string> names{"measured_load", "command", "recorded_command"};
  return names;
}

const std::string& DriveName(TrialDataDescription::Drive drive) {
  return DriveNames().at(static_cast<size_t>(drive));
}

namespace {

// A column of the kept samples as a recorded load profile (t from 0).
LoadProfile RecordedColumn(const MeasuredTrial& m, const std::vector<double>& forces, const char* what) {
  const PreprocessedTrial& t = m.trial;
  if (t.time_s.size() < 2 || forces.size() != t.time_s.size())
    throw std::invalid_argument(m.file + ": " + what + ": fewer than 2 samples after preprocessing, or not one per "
                                "sample (" + t.summary.message + ")");
  LoadProfile p;
  p.shape = LoadShape::kRecorded;
  p.times = t.time_s;
  p.forces = forces;
  p.duration = t.time_s.back() - t.time_s.front();
  return p;
}

}  // namespace

LoadProfile MeasuredCommandProfile(const MeasuredTrial& m) {
  return RecordedColumn(m, m.trial.command, "the recorded command");
}

LoadProfile MeasuredLoadProfile(const MeasuredTrial& m) { return RecordedColumn(m, m.trial.load_N, "the load"); }

LoadProfile DriveProfile(const TrialDescription& trial, const MeasuredTrial* measured) {
  if (!trial.data || measured == nullptr) return trial.load;
  switch (trial.data->drive) {
    case TrialDataDescription::Drive::kMeasuredLoad: return MeasuredLoadProfile(*measured);
    case TrialDataDescription::Drive::kRecordedCommand: return MeasuredCommandProfile(*measured);
    case TrialDataDescription::Drive::kCommand: break;
  }
  return trial.load;
}

std::vector<SampleInterpolation> InterpolationAtMeasuredTimes(const std::vector<double>& sim_time,
                                                              const MeasuredTrial& m) {
  std::vector<SampleInterpolation> out;
  const PreprocessedTrial& t = m.trial;
  if (sim_time.size() < 2) return out;
  size_t j = 0;
  for (size_t i = 0; i < t.time_s.size(); ++i) {
    const double ti = t.time_s[i];
    if (ti < m.compare_from - 1e-12 || ti > sim_time.back() + 1e-9) continue;
    while (j + 2 < sim_time.size() && sim_time[j + 1] < ti) ++j;
    out.push_back({i, j, std::clamp((ti - sim_time[j]) / (sim_time[j + 1] - sim_time[j]), 0.0, 1.0)});
  }
  return out;
}

double MaxMeasuredDisplacement(const MeasuredTrial& m) {
  double max = 0.0;
  const PreprocessedTrial& t = m.trial;
  for (size_t i = 0; i < t.time_s.size(); ++i)
    if (t.time_s[i] >= m.compare_from) max = std::max(max, t.displacement_m[i]);
  return max;
}

ErrorMeasures CompareWithMeasured(const TrialSeries& sim, const MeasuredTrial& m) {
  ErrorMeasures e;
  const PreprocessedTrial& t = m.trial;
  if (sim.time.size() < 2) {
    // No curve (the run failed before its first samples): no error
    // measures, but the data's maximum over the compared samples stands.
    e.max_measured = MaxMeasuredDisplacement(m);
    e.rmse = e.max_simulated = e.nrms = NAN;
    return e;
  }
  double sum = 0.0;
  for (const SampleInterpolation& w : InterpolationAtMeasuredTimes(sim.time, m)) {
    const double s = sim.displacement[w.j] + w.u * (sim.displacement[w.j + 1] - sim.displacement[w.j]);
    const double d = t.displacement_m[w.i];
    e.time.push_back(t.time_s[w.i]);
    e.simulated.push_back(s);
    e.measured.push_back(d);
    sum += (s - d) * (s - d);
    e.max_measured = std::max(e.max_measured, d);
    e.max_simulated = std::max(e.max_simulated, s);
  }
  e.samples = static_cast<int>(e.time.size());
  // No compared sample: no error measure (LoadMeasuredTrial rejects data
  // that leave none; a run that ended early may).
  e.rmse = e.samples > 0 ? std::sqrt(sum / e.samples) : NAN;
  e.nrms = e.max_measured > 0.0 ? e.rmse / e.max_measured : NAN;
  return e;
}

Eigen::MatrixXd CompareTangentsWithMeasured(const TrialSeries& sim, const MeasuredTrial& m) {
  const std::vector<SampleInterpolation> at = InterpolationAtMeasuredTimes(sim.time, m);
  if (sim.displacement_tangent.size() != sim.time.size())
    throw std::invalid_argument("CompareTangentsWithMeasured: the series has no tangents");
  const int columns = sim.time.empty() ? 0 : static_cast<int>(sim.displacement_tangent[0].size());
  Eigen::MatrixXd out(at.size(), columns);
  for (size_t k = 0; k < at.size(); ++k) {
    const Eigen::VectorXd& a = sim.displacement_tangent[at[k].j];
    const Eigen::VectorXd& b = sim.displacement_tangent[at[k].j + 1];
    out.row(k) = (a + at[k].u * (b - a)).transpose();
  }
  return out;
}

JsonValue PreprocessingToJson(const PreprocessingSummary& s, const TrialDataDescription& d) {
  JsonValue j = JsonValue::Object();
  j.Set("status", s.ok() ? "ok" : "trigger_not_found");
  j.Set("message", s.message);
  j.Set("samples_in", static_cast<int>(s.samples_in));
  j.Set("samples_out", static_cast<int>(s.samples_out));
  j.Set("sample_rate_Hz", s.sample_rate_hz);
  j.Set("filter", s.filter_applied);
  j.Set("cutoff_Hz", d.cutoff);
  j.Set("trim", s.trim_applied);
  j.Set("trigger_velocity_mm_per_s", d.trigger_velocity * 1e3);
  j.Set("trigger_time_s", s.trigger_time_s);
  j.Set("window_s", d.window);
  j.Set("window_start_time_s", s.window_start_time_s);
  j.Set("window_end_time_s", s.window_end_time_s);
  j.Set("ramp_stop", s.ramp_stop_applied);
  if (d.ramp_stop_fraction) j.Set("ramp_stop_fraction", *d.ramp_stop_fraction);
  j.Set("skip_after_trigger_s", d.skip_after_trigger);
  j.Set("drive", DriveName(d.drive));
  return j;
}

}  // namespace tessera
