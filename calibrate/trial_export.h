#pragma once
// One trial simulated and diagnosed for headless export: what `tessera
// simulate` writes for each trial, and what `tessera calibrate` writes for
// each trial at its optimum (DIR/<specimen>/trials/, which `tessera report`
// plots). The simulation is the fit's own (RunVBlockTrial with the rig's
// options; a simulation is a function of its inputs), so an exported curve
// at a fit's optimized set is the curve the fit scored.
//
// With measured data the export carries the comparison (CompareWithMeasured:
// RMSE, NRMS, max displacement, the curves at the data's sample times), the
// residuals' noise floor (calibrate/noise_floor.h) and their signature
// (calibrate/residual_signature.h). Units: SI inside; the files are written
// in the thesis's units by WriteTrialExport (io/simulation_export.h).
#include <string>

#include "fixtures/vblock_rig.h"
#include "io/simulation_export.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/trial_data.h"

namespace tessera {

// Simulates `trial` of `prepared` from the aligned rig with `chosen`'s set
// and its iDisp for the trial (ParameterSetFile::InitialDisplacement),
// driven by the trial's profile or, where its data say so, by the measured
// load. measured: the trial's loaded data (nullptr: none, or the trial has
// no data). A failed or unstable simulation is a status in the result's
// summary (export.result.summary), never a throw.
TrialExport SimulateTrialExport(const PreparedSpecimen& prepared, const TrialDescription& trial,
                                const MeasuredTrial* measured, const AlignmentSummary& aligned,
                                const ParameterSetFile& chosen, const RigOptions& options);

}  // namespace tessera
