#pragma once
// The sim-to-real gap diagnosis's second question: which effect of the
// catalogue (fixtures/effects.h, docs/effects.md) would remove the misfit
// that a fitted model leaves, and by how much, checked on the trials the
// fit did not see. The residual signature (calibrate/residual_signature.h)
// says what shape the misfit has; this screen puts each candidate effect
// into the model and measures, in two stages.
//
// 1. The score (every candidate, cheap). At a parameter set u0 (scaled
//    unknowns of ParameterVector: the tissue's logarithms, the scored
//    trials' iDisps in mm), with the scored trials' residuals r0 = s(u0) - measured
//    (mm), their forward-difference Jacobian J (step h in u) and the change
//    a candidate e (an effect with given parameters) makes to the simulated
//    curves, d = s_e(u0) - s(u0), the model with a multiple a of that
//    change, linearized in the tissue and iDisps, fits best at
//        (du, a) = argmin | r0 + J du + a d |^2
//    (least squares on unit-norm columns, minimum norm in flat directions:
//    Eigen's CompleteOrthogonalDecomposition with rank_threshold). Its RMSE
//    is the candidate's free-amplitude prediction, and a says how much of
//    the change the data want (1: the magnitude as given; about 0: none),
//    to within its standard error from the noise, sqrt(rho s^2) / |d_perp|
//    (s^2 that fit's residual variance, rho their autocorrelation factor,
//    d_perp the part of d that J's columns cannot make: a large error says
//    the tissue and iDisps can mimic the candidate).
//    With a = 1 fixed, the same least squares gives the candidate's score:
//    the predicted fit RMSE of the model with the effect as given, the
//    tissue and iDisps re-linearized. The score is a Gauss-Newton step: it
//    is exact near a minimum of the model with the effect and only a ranking
//    far from one (the step is not taken, only its residual is).
// 2. The refit (at most `refits` candidates, best scores first, whose
//    score is at most (1 - min_shrink) x the base's own linearized RMSE,
//    min | r0 + J du |; and the control). The model with the candidate is
//    fitted from u0 (FitSpecimen, one start, at most refit_iterations
//    iterations, no covariance) on the fit trials and validated on the
//    validation trials it never saw. The control is the same refit without
//    any candidate: at a converged fit it gains nothing, so what a
//    candidate's refit gains over it is the effect's, not more iterations'.
//    Shrink = 1 - RMSE_candidate / RMSE_control, on the fit trials and on
//    the validation trials (pooled over their samples).
//
// score_trials "all" scores on every trial with data (r0, J and d over all
// of them, each trial with its own iDisp unknown), so a misfit that only
// the validation trials show is scored too. Neither reaches a base fit that
// absorbed an effect far into its tissue parameters (measured: a Maxwell
// branch twin fitted to K_theta 12 x its truth, every candidate "no gain";
// docs/effects.md): the tissue that pairs with the effect is outside one
// Gauss-Newton step. Such a fit shows in fit.json's validation check.
//
// Verdict per candidate:
//   "explains"   refitted: the fit trials' RMSE shrinks by at least
//                min_shrink, and so does the validation trials' (when there
//                are any), or these end within validation_noise_ratio x
//                their noise floor having grown by less than min_shrink
//                (held-out data already at the noise cannot shrink);
//   "fit only"   refitted: the fit trials' shrinks by min_shrink, the
//                validation trials' does not confirm it (grows by more than
//                min_shrink, or shrinks by less and stays above the noise):
//                the effect (or the tissue change that came with it) fits
//                what the held-out data do not bear out;
//   "no gain"    refitted, the fit trials' shrinks by less than min_shrink;
//                or scored, the score is above the refit's threshold;
//   "not refitted" a score below the threshold, beyond the best `refits`;
//   "no change"  the candidate does not change these trials' curves (the
//                RMS of d below a thousandth of their noise floor: grips far
//                above the load). A tester's control error does change a
//                trial driven by its measured load (it lags that load once
//                more), a change that stands for no tester's lag there:
//                its amplitude can come out either way (+7.44 on the grip
//                twin, whose data carry no lag); it is a candidate for
//                command-driven trials (drive: recorded_command);
//   "no control" refitted, but the control's refit failed: no shrink;
//   "failed"     a simulation or the refit with the candidate failed (the
//                message says which).
// The ranking: refitted candidates by their refit's fit RMSE, then the
// others by score, then "no change"; failed ones last.
//
// The iDisps: the set's for each trial (ParameterSetFile::InitialDisplacement:
// the file's per-trial value, else the trial's own, else the set's) at the
// base point and in the score; the refits start each fit trial there and
// validate, as calibrate does, at the trial's own iDisp, else the first fit
// trial's fitted one (ValidationIdisp, calibrate/fit.h).
//
// Cost: 1 + (free unknowns) simulations of each fit trial for J (in
// parallel, calibrate/point_evaluation.h), 1 of each per candidate for d,
// then the refits (each a short fit: tens to a few hundred simulations).
// Units: SI in the summary (m), mm in the JSON.
#include <string>
#include <vector>

#include "calibrate/parameter_vector.h"
#include "fixtures/effects.h"
#include "fixtures/vblock_rig.h"
#include "io/json_writer.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"

namespace tessera {

// The default candidates without the effects `base` already has (a screen
// adds each candidate to the base model).
std::vector<EffectEntry> DefaultEffectCandidates(const EffectSet& base);
// The default candidates, each entry an effect with SI parameters (their
// YAML keys in docs/effects.md):
//   tester_control_error, time constant 0.02 s (the ELF-3300 of the shipped
//     truths), 0.1 s and 0.45 s (the ELF-3200; 0.2 Hz sines peak near 47 N
//     of 50), no dead time;
//   viscoelastic_relaxation, stiffness ratio 0.3 with relaxation times
//     0.5 s, 2 s (w tau = 2.5 at 0.2 Hz: mostly elastic) and 10 s;
//   grip_slip at 5, 10 and 20 N per axis and horn (the sines pull 4-50 N),
//     the catalogue's damping.
std::vector<EffectEntry> DefaultEffectCandidates();

struct EffectScreenOptions {
  // Each is added to `rig.effects` (the base model's own effects, which stay
  // in every run); a candidate naming an effect already in the base model
  // is rejected (std::invalid_argument).
  std::vector<EffectEntry> candidates = DefaultEffectCandidates();
  RigOptions rig;
  ParameterBounds bounds;                // the scaling, and the refits' bounds
  std::vector<std::string> frozen;       // held: not in J, not refitted
  double finite_difference_step = 1e-2;  // h, in scaled unknowns (> 0; FitOptions's)
  // The trials scored (stage 1): "fit" (the fit trials) or "all" (every
  // trial with data, each with its own iDisp unknown). The refits always
  // fit the fit trials and validate on the others.
  std::string score_trials = "fit";
  double rank_threshold = 1e-8;          // relative, of the unit-norm columns (> 0, < 1)
  int refits = 2;                        // candidates refitted, best scores first (>= 0)
  // Per refit, Ceres iterations (rejected steps included; >= 1). 10: on
  // the CI twin a refit with the effect its data carry reaches their noise
  // within it (tests/calibrate/effect_screen_test.cc).
  int refit_iterations = 10;
  double min_shrink = 0.1;               // dimensionless, [0, 1)
  // Validation trials within this many noise floors are at the noise
  // (>= 1; FitOptions::validation_noise_ratio's 1.5).
  double validation_noise_ratio = 1.5;
  int threads = 2;                       // >= 1
  bool IsValid(std::string* error) const;
};

// RMSEs of one model at one parameter set.
struct ScreenedPoint {
  bool ok = false;
  std::string message;
  double fit_rmse = NAN;                 // m, pooled over the fit trials
  double validation_rmse = NAN;          // m, pooled over the validation trials (NAN: none)
  std::vector<std::string> trials;       // fit trials, then validation trials
  std::vector<double> trial_rmse;        // m, in that order
};

// One refit (stage 2).
struct ScreenRefit {
  bool done = false;                     // run (false: not refitted)
  std::string termination;               // "converged", "no_convergence", "failed"
  std::string message;
  ScreenedPoint end;                     // at the refit's end point
  ParameterSet set;                      // the end point's tissue and first fit trial's iDisp
  long simulations = 0;
  int iterations = 0;
};

struct EffectCandidateResult {
  EffectEntry candidate;
  std::string verdict;                   // see above
  std::string message;
  // RMS of d over the scored trials (m): how much the candidate changes them.
  double change_rms = 0.0;
  // The linearized fit with a free: its a and predicted RMSE over the
  // scored trials (m); the score, with a = 1: the predicted RMSE (m).
  double amplitude = NAN;
  // a's standard error from the residuals (their variance in the free
  // fit, times their autocorrelation factor): |a| within a few of it is
  // the noise's share, a data set that wants none of the effect. The
  // residuals hold the misfit besides the noise, so it overstates the
  // noise's share where the model misses, and the factor's window (lags
  // up to 20, calibrate/noise_floor.h) understates correlations longer
  // than that.
  double amplitude_standard_error = NAN;
  double predicted_free_rmse = NAN;
  double predicted_rmse = NAN;
  ScreenRefit refit;
  double fit_shrink = NAN;               // 1 - refit fit RMSE / the control's
  double validation_shrink = NAN;        // NAN without validation trials or refit
};

struct EffectScreenSummary {
  bool ok = false;                       // the base model's simulations and J succeeded
  std::string message;
  std::string specimen;
  std::string parameter_source;          // the set's file or name
  std::string score_trials;              // EffectScreenOptions::score_trials used
  double noise_floor = NAN;              // m, pooled over the scored trials (calibrate/noise_floor.h)
  double validation_noise_floor = NAN;   // m, pooled over the validation trials at the base point
  ScreenedPoint base;                    // the base model at u0
  double predicted_base_rmse = NAN;      // m, min | r0 + J du | / sqrt(m) on the scored trials
  ScreenRefit control;                   // the base model refitted (when a candidate is)
  std::vector<EffectCandidateResult> candidates;  // ranked
  int free_unknowns = 0;
  long simulations = 0;                  // all: J, scores, refits
  double wall_time = 0.0;                // s
};

// The checks ScreenEffects makes before it simulates anything, for a caller
// that wants every input checked before a batch runs: the options, the
// candidates against the base model and the catalogue, the fit trials with
// data, the set's values against the bounds. @throws std::invalid_argument
// naming the file.
void CheckEffectScreenInputs(const SpecimenDescription& description, const ParameterSetFile& set,
                             const EffectScreenOptions& options);

// Screens `options.candidates` at `set` (its iDisp per trial:
// ParameterSetFile::InitialDisplacement). @throws std::invalid_argument for
// the inputs CheckEffectScreenInputs rejects; a failed alignment or
// simulation is a status (ok false, or the candidate's verdict "failed").
EffectScreenSummary ScreenEffects(const PreparedSpecimen& specimen, const ParameterSetFile& set,
                                  const EffectScreenOptions& options);

// diagnosis.json's content (mm, s; effect parameters under their YAML keys).
JsonValue EffectScreenToJson(const EffectScreenSummary& s);
// A Markdown table of the ranked candidates, with the reference's row first.
std::string EffectScreenToMarkdown(const EffectScreenSummary& s);

}  // namespace tessera
