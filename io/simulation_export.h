#pragma once
// Headless export of one simulated trial: <dir>/<trial>.csv (the curves at the
// output samples) and <dir>/<trial>.json (parameters in the thesis's units,
// error measures where measured data exist, run statistics, horn reactions,
// equilibrium error, warnings). Both are written atomically; numbers use a
// fixed format, so identical runs give identical files (but for wall time).
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "fixtures/specimen.h"
#include "fixtures/vblock_rig.h"
#include "io/json_writer.h"
#include "io/trial_data.h"

namespace tessera {

// An effect set as JSON: [{"name": ..., "parameters": {key: value}}], keys
// with their units (EffectSet::ParameterKey), values SI.
JsonValue EffectSetToJson(const EffectSet& effects);

struct TrialExport {
  std::string specimen;
  std::string trial;
  std::string parameter_set;        // its name or file
  ParameterSet parameters;          // as used (iDisp: the trial's)
  AlignmentSummary alignment;
  TrialResult result;
  bool synthetic = false;
  // With measured data: the comparison (CSV rows at the data's sample times,
  // with measured_displacement_mm and residual_mm) and what preprocessing did.
  std::optional<ErrorMeasures> errors;
  JsonValue preprocessing;
  // With measured data, what the caller's diagnosis found (NaN, empty: not
  // written): the residuals' noise floor (m; calibrate/noise_floor.h),
  // written as errors.noise_floor_mm and errors.rmse_over_noise_floor, and
  // the residual signature (calibrate/residual_signature.h), written as
  // residual_signature.
  double noise_floor = NAN;
  std::optional<JsonValue> residual_signature;
  JsonValue effects = JsonValue::Array();  // effects switched on in the model (EffectSetToJson)
};

// The field element's 11 parameters in the thesis's units (the keys of
// specimens/SCHEMA.md's parameter sets).
JsonValue FieldElementParametersToJson(const FieldElementParameters& p);
// The same and the set's initial_displacement_mm.
JsonValue ParameterSetToJson(const ParameterSet& p);

// Writes both files; returns their paths. @throws std::runtime_error.
std::vector<std::string> WriteTrialExport(const std::string& dir, const TrialExport& e,
                                          bool with_poses);

}  // namespace tessera
