#pragma once
// The objective that calibration and designs of experiments minimise: a
// specimen's trials simulated with one parameter set and compared with their
// measured (preprocessed) data. Alignment (thesis 3.3: with the *initial*
// set) is done once at construction and shared by every evaluation.
//
// Thread safety: Evaluate is const and may run concurrently in several
// threads; each call builds its own ODE world (one world per thread, ODE's
// per-thread data allocated by the engine).
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/trial_data.h"

namespace tessera {

struct ObjectiveTrial {
  const TrialDescription* description = nullptr;
  MeasuredTrial measured;
  LoadProfile drive;              // what drives the simulation
  int residual_offset = 0;        // first residual of this trial
  int residual_count = 0;         // compared samples
};

struct TrialEvaluation {
  std::string trial;
  bool ok = false;
  std::string message;
  ErrorMeasures errors;           // rmse, nrms, max, the compared curves
  double wall_time = 0.0;         // s
};

class SpecimenObjective {
 public:
  // Trials with the given role ("fit" or "validate"; empty: all) that have
  // measured data. @throws std::invalid_argument when there is none, the
  // data cannot be read or trimmed, or the alignment (at the specimen's
  // initial set) fails.
  SpecimenObjective(const PreparedSpecimen& specimen, const std::string& role,
                    const RigOptions& options);

  int num_trials() const { return static_cast<int>(trials_.size()); }
  const std::vector<ObjectiveTrial>& trials() const { return trials_; }
  int num_residuals() const { return num_residuals_; }
  // The autocorrelation factor of residuals r (num_residuals() of them),
  // each trial's series on its own (ResidualAutocorrelationFactor,
  // calibrate/noise_floor.h).
  double AutocorrelationFactor(const double* r) const;
  const AlignmentSummary& alignment() const { return *alignment_; }
  const PreparedSpecimen& specimen() const { return specimen_; }

  // Simulates every trial with `tissue` and its own iDisp (one per trial, m).
  // With `residuals` (size num_residuals(), in mm: simulated - measured),
  // fills them. Returns false if any simulation failed or went unstable (then
  // the evaluations say which), never throws for bad parameters.
  bool Evaluate(const FieldElementParameters& tissue, const std::vector<double>& idisp,
                double* residuals, std::vector<TrialEvaluation>* evaluations) const;

  // One trial (index i) with iDisp `idisp` (m): fills its residual_count
  // residuals (mm) and, with `tangents`, their derivatives (row-major,
  // residual_count x tangents->columns(), mm per unit of each column's
  // parameter) from one simulation with forward sensitivities
  // (RunVBlockTrial). False when the simulation failed (*evaluation says
  // why). Thread-safe like Evaluate; trials can run in parallel.
  bool EvaluateTrial(int i, const FieldElementParameters& tissue, double idisp,
                     const TrialTangentRequest* tangents, double* residuals, double* jacobian,
                     TrialEvaluation* evaluation) const;

  // Simulations run so far (thread-safe counter), and how many of them
  // carried tangents (each costs about 1.7 plain ones, docs/integration.md).
  long simulations() const { return simulations_.load(); }
  long tangent_simulations() const { return tangent_simulations_.load(); }
  // Mean wall time of a simulation with tangents over that of a plain one
  // (measured over this objective's completed simulations; NaN until both
  // kinds have run).
  double tangent_cost_ratio() const;
  // Mean wall time of a plain simulation (s; NaN before the first).
  double mean_plain_seconds() const;

 private:
  const PreparedSpecimen& specimen_;
  RigOptions options_;
  std::unique_ptr<AlignmentSummary> alignment_;
  std::vector<ObjectiveTrial> trials_;
  int num_residuals_ = 0;
  mutable std::atomic<long> simulations_{0};
  mutable std::atomic<long> tangent_simulations_{0};
  // Wall time (ns) and count of completed plain and tangent simulations.
  mutable std::atomic<long long> plain_ns_{0}, tangent_ns_{0};
  mutable std::atomic<long> plain_done_{0}, tangent_done_{0};
};

}  // namespace tessera
