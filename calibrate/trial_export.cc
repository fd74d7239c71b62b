#include "calibrate/trial_export.h"

#include "calibrate/noise_floor.h"
#include "calibrate/residual_signature.h"

namespace tessera {

TrialExport SimulateTrialExport(const PreparedSpecimen& prepared, const TrialDescription& trial,
                                const MeasuredTrial* measured, const AlignmentSummary& aligned,
                                const ParameterSetFile& chosen, const RigOptions& options) {
  const SpecimenDescription& d = prepared.description;
  TrialExport e;
  e.specimen = d.name;
  e.trial = trial.name;
  e.parameter_set = chosen.source_file;
  e.parameters = chosen.set;
  e.parameters.initial_displacement = chosen.InitialDisplacement(trial);
  e.alignment = aligned;
  e.synthetic = d.synthetic;
  e.effects = EffectSetToJson(options.effects);
  const LoadProfile drive = DriveProfile(trial, measured);
  if (measured != nullptr && trial.data) e.preprocessing = PreprocessingToJson(measured->trial.summary, *trial.data);
  e.result = RunVBlockTrial(prepared.rig, aligned, e.parameters.tissue,
                            e.parameters.initial_displacement, drive, options);
  if (measured != nullptr) {
    e.errors = CompareWithMeasured(e.result.series, *measured);
    if (e.result.summary.ok()) {
      const ErrorMeasures& c = *e.errors;
      e.noise_floor = EstimateNoiseFloor(c.simulated.data(), c.measured.data(),
                                         static_cast<int>(c.simulated.size()),
                                         measured->trial.summary.filter);
      e.residual_signature = ResidualSignatureToJson(ComputeResidualSignature(c));
    }
  }
  return e;
}

}  // namespace tessera
