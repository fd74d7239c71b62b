#pragma once
// Where a trial's misfit lies: the residual r(t) = simulated - measured of
// one trial over its compared samples, split into the shapes that the
// unmodelled effects of the catalogue (docs/effects.md) leave, and into the
// parts of the cycle where it is largest. The first step of a sim-to-real gap
// diagnosis: it says what kind of effect the model misses, before any effect
// is added to the model.
//
// Law: r is fitted by linear least squares on four regressors over the
// compared samples i (times t_i, simulated curve s_i at those times):
//
//     r_i ~ c_offset + c_drift (t_i - t_mean) + c_gain (s_i - s_mean) + c_lag ds/dt_i
//
// with ds/dt by central differences of the simulated samples (one-sided at
// the two ends). Each coefficient reads as a mismatch:
//   offset (m)    a static shift between model and data: iDisp, mounting
//                 prestrain, incomplete recovery from an earlier trial;
//   drift (m/s)   a shift growing over the trial; negative: the data climb
//                 away from the model cycle after cycle (grip slip, creep of
//                 a viscoelastic branch);
//   gain (1)      the in-phase part of the data's excursion about the mean
//                 is (1 - gain) times the model's; positive: the model too
//                 compliant (a stiffness too low), negative: too stiff. A
//                 pure delay tau of a sine leaves a gain of 1 - cos(w tau)
//                 ~ (w tau)^2 / 2 > 0 beside its lag (below);
//   lag (s)       the data follow the model `lag` seconds later (to first
//                 order in the lag: s(t) - s(t - lag) ~ lag ds/dt); positive
//                 for a tester whose force lags the command the model is
//                 driven by, for a viscoelastic branch's hysteresis, and for
//                 too little damping in the model, negative for too much.
// For a sine s = A sin(w t) sampled every h and data s(t - tau) exactly:
// lag = sin(w tau) / w times (w h) / sin(w h) (the central difference's
// gain, 1 + 2.6e-5 at 0.2 Hz and 100 Hz) and gain = 1 - cos(w tau)
// (tests/calibrate/residual_signature_test.cc).
//
// Each term's size is the RMS of its fitted part over the samples
// (|c_k| RMS(x_k)); the remainder is r less the four fitted parts, which for
// a model that misses nothing of these shapes is the measurement noise
// (compare it with the trial's noise floor, calibrate/noise_floor.h).
//
// Where in the cycle: the RMS of r over the samples where the simulated
// curve rises (loading) and falls (unloading), over its top and bottom
// quarters of range (peaks, troughs), and over the window's first, middle
// and last thirds in time.
//
// Units: SI throughout (m, s); the JSON (ResidualSignatureToJson) in mm and s.
#include <string>
#include <vector>

#include "io/json_writer.h"
#include "io/trial_data.h"

namespace tessera {

struct ResidualSignatureTerm {
  std::string name;             // "offset", "drift", "gain", "lag"
  double coefficient = 0.0;     // m, m/s, 1, s (NaN: the regressor is constant, left out)
  double rms = 0.0;             // m, RMS of its fitted part (0 when left out)
};

struct ResidualSignature {
  bool ok = false;
  std::string message;          // why not, when !ok
  int samples = 0;
  double rms = 0.0;             // m, RMS of r
  // RMS of r over parts of the trial (m; NaN where a part has no sample).
  double loading_rms = 0.0;     // ds/dt > 0
  double unloading_rms = 0.0;   // ds/dt < 0
  double peak_rms = 0.0;        // s in the top quarter of its range
  double trough_rms = 0.0;      // s in the bottom quarter
  double thirds_rms[3] = {0.0, 0.0, 0.0};  // first, middle, last third of the window in time

  // The terms, when the curve tells them apart: no kept regressor's
  // variance inflation N_kk (N^-1)_kk (N = A^T A of the unit-RMS
  // regressors, the offset's column of ones among them: 1 / (1 - R^2) with
  // R^2 uncentered) above kMaxVarianceInflation. A ramp does not: its ds/dt
  // is nearly constant, so a lag and an offset are the same shape there
  // (terms_separable false, terms_message names the regressor,
  // coefficients NaN). A simulated curve that is still (its range within
  // 1e-12 of its size) has no gain or lag: those two are left out.
  bool terms_separable = false;
  std::string terms_message;
  double max_variance_inflation = 0.0;
  std::vector<ResidualSignatureTerm> terms;  // offset, drift, gain, lag, in that order
  double remainder_rms = 0.0;   // m, RMS of r less the fitted terms (r's RMS when not separable)
  double explained_fraction = 0.0;  // 1 - remainder SS / r SS (0 when r is 0 or not separable)
  std::string largest_term;     // the term of largest rms ("" when not separable or r is 0)

  // The named term (nullptr if none).
  const ResidualSignatureTerm* Term(const std::string& name) const;
};

// A regressor that is 90 % (R^2, uncentered) a combination of the others has a
// variance inflation of 10, the usual limit of regression practice: beyond
// it the split between them is decided by the noise, not the curve (the
// shipped ramps: 80-800, their lag and offset terms of opposite sign and
// each as large as the noise). A sine over whole cycles has about 1.
constexpr double kMaxVarianceInflation = 10.0;

// Fewer compared samples than this, times that do not increase, or a
// sample that is not finite give a signature that is not ok (with its
// message); never throws for data.
constexpr int kMinResidualSignatureSamples = 8;

// `time` (s), `simulated` and `measured` (m) at the same samples, as
// ErrorMeasures holds them (io/trial_data.h). @throws std::invalid_argument
// when the sizes differ (a caller's error, not the data's).
ResidualSignature ComputeResidualSignature(const std::vector<double>& time,
                                           const std::vector<double>& simulated,
                                           const std::vector<double>& measured);

// The same for a comparison's compared samples (r = errors.simulated -
// errors.measured): what the fit and the simulate command report.
ResidualSignature ComputeResidualSignature(const ErrorMeasures& errors);

// {"ok", "samples", "rms_mm", "loading_rms_mm", "unloading_rms_mm",
//  "peak_rms_mm", "trough_rms_mm", "thirds_rms_mm": [3], "terms_separable",
//  "max_variance_inflation", then either "terms_message" or "offset_mm",
//  "drift_mm_per_s", "gain", "lag_s", "<term>_rms_mm" for each term,
//  "remainder_rms_mm", "explained_fraction", "largest_term"}; a signature
// that is not ok: {"ok": false, "message"}.
JsonValue ResidualSignatureToJson(const ResidualSignature& s);

}  // namespace tessera
