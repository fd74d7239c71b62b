#pragma once
// Calibration of one specimen with Ceres: least squares on the displacement
// residuals of its "fit" (sine) trials over the trimmed window, the tissue
// parameters shared and one iDisp per trial; validated on its "validate"
// (ramp) trials with the fitted set (iDisp: the first fitted trial's, as the
// thesis ran its ramps with the sine's optimum).
//
// Method: bounded trust-region Levenberg-Marquardt (ceres::Solve) on the
// scaled unknowns of ParameterVector, the iDisps fitted with the tissue
// parameters (or, with FitOptions::project_idisps, projected out: each
// evaluation with every trial's best iDisp in closed form, the tissue
// parameters Ceres's unknowns, calibrate/idisp_projection.h); the Jacobian
// by forward differences,
// its columns simulated in parallel (one ODE world per thread), a probe
// whose simulation fails taken again from the other side of its point,
// or (jacobian
// "tangent") from forward sensitivities in each start's first pass; the trial
// points of Ceres's projected line search get directional Jacobians (exact
// along the line: one simulation instead of n), the points it accepts full
// ones; a pass converges when its lowest accepted cost gains less than
// function_tolerance (relative) or function_tolerance_variance residual
// variances (effective ones, rho s^2, once the pass is at the noise:
// function_tolerance_autocorrelation) over the last
// function_tolerance_window accepted steps (calibrate/convergence_window.h;
// Ceres's own tolerances, which it applies to rejected candidates too, are
// off); one restart from the end point
// (fresh trust region) unless the pass ended at the noise floor. A failed or
// unstable simulation makes the evaluation fail, which Ceres treats as an
// unsuccessful step (it shrinks the trust region): a clean cost signal.
// Seeded multi-start: the first start is the given set, the others draw each
// free unknown uniformly in +-multistart_spread around it (mt19937_64), or
// around the best optimum so far (multistart_from = "best"); then, while the
// best start's fit RMSE is above extra_start_noise_ratio times the noise
// floor of the fit trials' residuals (calibrate/noise_floor.h), up to
// extra_starts more, drawn the same way.
// Uncertainty: ceres::Covariance with the rank-deficient-safe dense SVD of
// a central-difference Jacobian at the optimum (FitOptions::covariance_step),
// scaled by the residual variance s^2 = 2 cost / (m - n) and by the
// residuals' autocorrelation (the preprocessing filter correlates them; on
// synthetic twins the factor is about 6). Those intervals are local; the
// validation check (FitOptions::validation_noise_ratio) calls every
// parameter undetermined when the validation trials miss by far more than
// the fit trials (the fit is then one of several minima), and the
// linearity check (FitOptions::linearity_factor) simulates each interval
// still standing at its ends.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "calibrate/parameter_vector.h"
#include "calibrate/residual_signature.h"
#include "calibrate/specimen_objective.h"
#include "io/specimen_yaml.h"

namespace tessera {

struct FitOptions {
  std::string start_set = "initial";      // the specimen's parameter set to start from
  std::vector<std::string> frozen;        // parameter names held at their start
  // Fit the validation (ramp) trials together with the fit (sine) trials:
  // one least squares over every trial with data, the tissue shared, each
  // trial with its own iDisp. No trial is then held out, so the validation
  // check does not apply (FitSummary::held_out_trials is false). For data
  // whose sines alone have several minima at the noise (docs/benchmarks.md,
  // session 7: the ramps tell some apart). Session 8, 11L noise-only twin:
  // all three trials fitted to 1.01-1.15 x the noise, yet 5 of the 6
  // parameters the local rule determined missed the truth: several minima
  // remain.
  bool fit_validation_trials = false;
  ParameterBounds bounds;
  RigOptions rig;                         // time step etc. of every simulation
  // Per start, Ceres iterations, the rejected trust-region steps included
  // (>= 1).
  int max_iterations = 100;
  // Step-size iterations of Ceres's projected line search on the bounds
  // (Ceres's default, 20); 0: steps are only projected onto the bounds.
  int bounds_line_search_steps = 20;
  // How that line search picks its next trial step. "cubic" (Ceres's
  // default) needs the gradient, i.e. a simulated Jacobian (n simulations),
  // at every trial point; "quadratic" and "bisection" need only its cost (one
  // simulation).
  std::string line_search_interpolation = "cubic";
  // What the cubic line search's trial points get as their Jacobian: the
  // line search uses only the slope along its line, phi'(a) = g . d.
  // "directional": the accepted point's Jacobian corrected along the line by
  // one simulation (exact along d, 2 simulations per trial point with its
  // own); the point Ceres then accepts gets a full Jacobian. "full": every
  // trial point a full finite-difference Jacobian (n + 1 simulations).
  std::string line_search_gradient = "directional";
  // A start that Ceres ends on a tolerance is solved again from its end
  // point (fresh trust region) while that lowers its cost by more than
  // restart_min_gain (relative), at most `restarts` times; max_iterations
  // bounds all passes together. One by default (session 5, with
  // directional line-search slopes): on 2R lateral wide the first pass
  // ended on the function tolerance at 0.18 mm^2 after a line search had
  // shrunk its step to nothing, the restart went on to 0.0095 (748
  // simulations in all, 157 without it); on 14L, 2R narrow and 2R medial it
  // gained nothing for 35-52 simulations (7-10 %). (Session 3, full
  // line-search Jacobians: 11L -1.3 % at h = 20 ms, 2R wide nothing.)
  int restarts = 1;
  double restart_min_gain = 0.01;
  // No restart for a pass that the window (function_tolerance_window) ended
  // with its fit RMSE at most extra_start_noise_ratio times the noise floor:
  // only noise is left to fit. Passes that Ceres ended (a step shrunk to
  // nothing: 2R lateral narrow's first pass stopped so at 20 x its final
  // cost) or that end above the floor (a stall, or real data the model
  // misses) still get theirs. Session 8: on 14L the restart had cost 338
  // simulations for a 0.03 % lower cost.
  bool restart_only_above_noise = true;
  // Ceres's non-monotonic trust-region steps (Solver::Options::
  // use_nonmonotonic_steps): a step is judged against the cost of the last
  // few iterations, not only the last one, so the trust region does not
  // collapse in a curved valley on one step the model mispredicts. On by
  // default (session 5; docs/benchmarks.md): on the shipped batch every fit
  // ended at 0.18-1.00 x the cost of the monotonic fit (sine RMSE 0.92-1.12
  // x the noise against 0.92-2.38), for 0.99-1.57 x its simulations; on
  // the noise-only twins it moved the final costs both ways (0.67-3.8 x).
  bool nonmonotonic_steps = true;
  // A pass converges when its lowest accepted cost improved by less than
  // function_tolerance (relative) over the last function_tolerance_window
  // accepted steps (0: Ceres's own rule, |new_cost - old_cost| <
  // function_tolerance * old_cost on every candidate step, with Ceres's
  // parameter tolerance). 3 (session 7): Ceres's rule also fires on a
  // candidate that its projected line search on the bounds has shrunk to
  // nothing, far from the minimum; on 2R lateral wide it ended the first
  // start at 5.30 mm^2 (gradient 4.1) where the window's rule went on to
  // 0.0039 mm^2.
  int function_tolerance_window = 3;
  // 1e-4 (Ceres's default: 1e-6): with m ~ 2000-4000 residuals of variance
  // s^2, cost ~ m s^2 / 2, so a step that gains less changes the cost by
  // less than 0.1-0.2 s^2, far inside the parameters' 95 % confidence region
  // (about chi2_12(0.95) / 2 ~ 10 s^2 times the autocorrelation factor).
  // Measured on the shipped twins (docs/benchmarks.md): against 1e-6 the
  // batch takes 21 % less time, each fit 0-48 % fewer simulations, and
  // ends at 1.000-1.028 times the cost.
  double function_tolerance = 1e-4;
  // With the window: a pass also converges when its lowest accepted cost
  // gained less than this many residual variances s^2 = 2 cost / (m - n)
  // over the window (0: off). A cost change of s^2 is a chi-square change
  // of 2 (before the residuals' autocorrelation, which shrinks it further:
  // function_tolerance_autocorrelation),
  // against chi2_n(0.95) ~ 21 for the 95 % confidence region of n = 12
  // parameters: no parameter value that matters moves. Session 8, alone on
  // four shipped specimens: 0-24 % fewer simulations, each at its previous
  // cost to within 0.05 % (docs/benchmarks.md).
  double function_tolerance_variance = 1.0;
  // Once a pass is at the noise (the fit RMSE at its lowest accepted point
  // at most extra_start_noise_ratio x the noise floor: only noise left to
  // fit), count those variances as effective ones, rho s^2, rho the
  // residuals' autocorrelation factor at that point (the factor the
  // covariance is scaled by: the preprocessing filter correlates the
  // residuals, rho ~ 5-12 on the shipped fits), so the window's allowance
  // is a chi-square change of 2 kappa in the samples the reported intervals
  // count (calibrate/convergence_window.h). Above the noise s^2 stays
  // uncorrected: a slow stretch there can be a valley the pass would still
  // leave (session 30: without that gate 2R lateral wide's first pass ended
  // on such a stretch at 2.6 x its final cost). false: s^2 uncorrected
  // throughout (before session 30; a fit.json without this key is read as
  // false).
  bool function_tolerance_autocorrelation = true;
  // Ceres's gradient tolerance: it stops when max_i |x - Project(x - g(x))|
  // falls to this (scaled unknowns, cost in mm^2).
  double gradient_tolerance = 1e-10;
  // Ceres's parameter tolerance (a step relative to the unknowns' norm,
  // scaled unknowns); with function_tolerance_window > 0 Ceres gets 1e-4 x
  // this, and the window decides convergence.
  double parameter_tolerance = 1e-6;
  // In scaled unknowns: 1 % of a stiffness, 10 um of iDisp. Smaller steps
  // resolve the contact and friction switching of the simulation as noise
  // (on synthetic twins a 1e-3 step overstated the K_theta-T_z valley's
  // curvature tenfold).
  double finite_difference_step = 1e-2;
  // The covariance's Jacobian at the optimum: central differences of this
  // step (scaled unknowns: +-10 % of a stiffness, +-0.1 mm of iDisp; 2n + 1
  // simulations), or 0: the fit's last forward-difference Jacobian (step
  // finite_difference_step). The fit's 1 % steps resolve contact and
  // friction switching, which adds spurious slope to some columns and makes
  // the interval too narrow; a step of the order of the intervals
  // themselves measures the slope the data see. Measured on 16 noise seeds
  // of the CI twin (docs/benchmarks.md): the truth inside the 95 % interval
  // for K_theta / T_z / DR / iDisp in 11 / 12 / 13 / 15 of 16 with the
  // fit's Jacobian, 13 / 14 / 15 / 14 with central 0.05, 13 / 14 / 14 / 16
  // with central 0.1; two fits ending at the same point (K_theta 533 N/mm)
  // got K_theta intervals of +-0.2 % and +-9 % from the fit's Jacobian, of
  // +-9 % and +-8 % from central 0.1. In [0, 1].
  double covariance_step = 0.1;
  // "finite_differences" (the default): every Jacobian by forward differences (n
  // simulations). "secant": after a pass's first, each Jacobian is the last
  // one updated by Broyden's secant formula along the step (and along every
  // trial step whose cost was simulated), with secant_columns of its columns
  // recomputed by forward differences in turn (1 + secant_columns
  // simulations, or secant_columns where the point's residuals are known);
  // the line search of such a pass interpolates costs only (quadratic).
  // "tangent": each start's first pass takes every full
  // Jacobian from forward sensitivities, one simulation with tangents per
  // trial (RunVBlockTrial; about 1.7-2 times a plain one) instead of n: the
  // derivative of each step with its contact and friction states held (less
  // two explicit terms that made it grow without bound), so it sees none of
  // the switching that finite differences resolve as noise
  // (docs/integration.md). A Jacobian whose tangents fail is taken by finite
  // differences (tangent_fallbacks). The tangent pass hands over to
  // finite-difference passes from its end point once its fit RMSE is within
  // tangent_handover_ratio x the noise floor, or when it converges above
  // extra_start_noise_ratio x the floor (a stall); one that converges at the
  // floor ends the start. Far from the optimum the smooth slope the tangents
  // see dominates; near it the switching's slope, which 1 % differences
  // average in, decides, and pure tangent passes stalled there (session 9).
  // Secant passes repeat, each from a finite-difference Jacobian, while one
  // lowers the cost by more than restart_min_gain; then finite-difference
  // passes go on from there (restarts as configured), so the end point and
  // the covariance rest on true Jacobians.
  // Measured on the shipped specimens and their noise-only twins
  // (docs/benchmarks.md): secant reaches the DOE's RMSE 1.3-2.4x sooner on
  // three of five, but ends in other minima (two lower, two higher), so it
  // is an option. Tangent with the handover at 10 x the floor (session 16)
  // reaches the DOE's RMSE within a fifth of the DOE's simulations on four
  // of five shipped specimens, a tangent simulation counted as 2 plain ones
  // (2R lateral wide: 1/4.8; finite differences: two of five), in 5 % fewer
  // simulations in all, ending lower on three, equal on one and higher on
  // one (11L: 1.32 x); on the twins 9 % fewer simulations, three sine
  // RMSEs within 4 % of the finite-difference fits', two higher (11L 1.31
  // against 1.10 x the noise, 2R medial narrow 1.17 against 1.08). But with
  // it the nightly twins' multistart fits (tests/nightly/
  // determined_truth_test.cc) end with ramps that reject their sines'
  // minima, so nothing is called determined there: finite differences stay
  // the default.
  std::string jacobian = "finite_differences";
  // jacobian "tangent": the tangent pass ends once its fit RMSE is within
  // this many noise floors, and finite-difference passes go on from there
  // (0: it runs to its convergence). 10, chosen before it was measured: an
  // order of magnitude above the noise, where the smooth slope still
  // dominates, and below the DOE's final RMSE on every shipped specimen
  // (12.8-27 x their floors), which the tangent pass thus reaches cheaply.
  double tangent_handover_ratio = 10.0;
  int secant_columns = 2;
  // A secant pass also ends when the last simulations of one
  // finite-difference Jacobian (each free tissue parameter's probe simulates
  // every fit trial, each iDisp's its own trial) lowered its cost by less than this
  // fraction: then finite differences make more progress per simulation.
  double secant_min_gain = 0.1;
  // With a factor above 1, each start's first pass runs at
  // coarse_step_factor x rig.time_step (simulations about 1 / factor as
  // costly), with the same options and window, from the start to its
  // convergence (finite-difference Jacobians whatever `jacobian` says);
  // the passes at rig.time_step then go on from its end point, so the end
  // point, its cost, the restarts and the covariance are the fine model's.
  // The coarse optimum lies within the time step's discretisation error of
  // a fine one (docs/benchmarks.md, "Time-step convergence": 0.001-0.002 mm
  // RMS at 20 ms), but the coarse landscape can lead a start into another
  // of the objective's several minima. Measured with 2 (session 10,
  // docs/benchmarks.md, shipped specimens): 2R lateral wide 316 coarse + 191
  // fine simulations to 0.003876 mm^2 against 601 fine ones to 0.004052;
  // 14L (two sines) 690 + 448 to 0.007332 against 626 to 0.007226; 11L
  // both starts in minima at 0.0078-0.0081 where finite differences alone
  // found 0.004041 with the second start. So off by default (1: none).
  // (Those figures are at session 10's default h = 10 ms, the coarse pass
  // at 20 ms; with the default 20 ms, factor 2 is 40 ms: 0.005 mm RMS on
  // 2R narrow, session 5.)
  int coarse_step_factor = 1;
  // Each start begins with a pass over its iDisps alone, every tissue
  // parameter held at the start's value (a Jacobian costs one simulation
  // per fitted trial instead of n), of at most this many Ceres iterations;
  // the full passes go on from its end point (0: off). iDisp moves the
  // curve nearly as an offset (docs/benchmarks.md, "Against the thesis"),
  // and the start set's -0.1 mm lies 0.1-0.9 mm from the fitted values: at
  // the start that offset is most of the cost (the shipped specimens: 2R
  // lateral wide 672.8 mm^2 at the start, 1.153 with its iDisp alone
  // fitted; 11L 664.8 -> 0.5356; 2R medial narrow 15.39 -> 0.03282),
  // which the first full steps otherwise spread over the stiffnesses.
  // Off by default (docs/benchmarks.md, session 14): with 5, three of the
  // five shipped fits reach the DOE's RMSE in 6 simulations, but the fits
  // end in other minima, lower on two (11L, 14L) and higher on three; on
  // the noise-only twins three of five end within 10 % of the noise with
  // it or without it (other ones).
  int offset_pass_iterations = 0;
  // Project the iDisps out of every pass (calibrate/idisp_projection.h):
  // under force control a trial's residuals depend on its iDisp as an
  // offset, so Ceres fits the free tissue parameters alone, each evaluation
  // with every fit trial's best iDisp (clamped to its bounds), and the
  // start's iDisps only set where the trials are simulated. A Jacobian
  // then costs one probe per free tissue parameter (an iDisp's probe is
  // gone) and no step is spent on the offsets. The start's result, the
  // covariance and every later check use the full unknowns, with the
  // projected iDisps. Needs covariance_step > 0 when compute_covariance
  // (the covariance's Jacobian over every unknown); the iDisp pass does
  // not run with it. A trial whose iDisp the user froze keeps it.
  // Measured (session 20, docs/benchmarks.md): on the shipped specimens
  // Ceres reaches the DOE's RMSE with 1/5.2-1/28 of the DOE's simulations
  // on all five (off: two of five), the fits ending in other minima at
  // 0.89-1.12 x the costs of the fits with fitted iDisps; the noise-only
  // twins end within 10 % of the stated noise on four of five (off:
  // three), in 19 % fewer simulations, 2R medial narrow's at 1.58 x. But
  // the nightly twins' multistart fits (tests/nightly/
  // determined_truth_test.cc) then end in sine minima whose ramps reject
  // them (validation fails), so nothing is called determined: off by
  // default, as the tangent Jacobians (session 16) and the 40 ms step
  // (session 18) for the same reason.
  bool project_idisps = false;
  // Bounded Levenberg-Marquardt steps with an active set of bounds: a free
  // unknown at one of its bounds (exactly: Ceres projects steps onto the
  // box) whose cost gradient g_k = (J^T r)_k points out of the box (g_k > 0
  // at its lower bound, g_k < 0 at its upper) gets a zero Jacobian column
  // in what Ceres sees, so the step leaves it where it is and, for those
  // unknowns, the model predicts the decrease the projected step can reach
  // (an unknown on a bound whose gradient points inwards stays free, and
  // the coupled step may still push it out, to be clipped). Without it the LM
  // step pushes such an unknown through its bound, the projection undoes
  // that part, the step's quality ratio falls short of the model's and the
  // trust region shrinks: the fit crawls along the bound. A column is
  // frozen only while both hold, so an unknown whose gradient turns inwards
  // leaves its bound again; a pass's first Jacobian (Ceres's Jacobi
  // scaling is computed from it) and the covariance's are never frozen
  // (calibrate/bound_active_set.h). Measured (session 22, docs/
  // benchmarks.md): on the CI twin with a bound above the truth it reaches
  // the constrained minimum, where the projection alone stops 11.6 %
  // above it; on the shipped specimens the end costs are lower on three of
  // five and every bad first start ends lower, but the simulations grow by
  // 12 % (11L, estimated from its count, past 60 s) and the noise-only
  // twins within 10 % of the noise
  // stay three of five (other ones): off by default, as the other options
  // that move the fits to other minima.
  bool freeze_bound_columns = false;
  // Simulations in parallel: a Jacobian's probes and a joint fit's trials,
  // each (point, trial) pair one task (calibrate/point_evaluation.h); >= 1.
  int threads = 2;
  // When set, asked before each parallel set of simulations for the
  // threads to use instead of `threads` (at least 1): a calibration batch
  // shares its cores among the fits still running, so the last fit of a
  // batch gets the cores the finished ones freed. The simulations and
  // their results do not depend on the thread count (one ODE world per
  // simulation, results kept by column).
  std::function<int()> threads_now;
  int Threads() const { return threads_now ? std::max(1, threads_now()) : threads; }
  int multistart = 1;                     // number of starts (>= 1)
  // Extra starts, drawn as multistart's, while the best start's fit RMSE
  // is above extra_start_noise_ratio times the fit trials' noise floor
  // (estimated from the residuals, calibrate/noise_floor.h): a start that
  // ends there has stopped in a local minimum or on a stall, unless the
  // model itself misses the data (real data: every fit then gets its extra
  // starts; 0 turns them off). At most extra_starts more. 1.1, issue 4's
  // target for a fit at the noise (within 10 %); the floor estimate itself
  // is off by -17 % to +13 % on single trials (calibrate/noise_floor.h;
  // docs/benchmarks.md, session 12). At 1.2 (sessions 5-11) the 11L and 2R lateral wide noise-only
  // twins stopped at 1.18 and 1.19 x their estimated floors, 1.26 and 1.13
  // x the noise, with no extra start.
  int extra_starts = 2;
  double extra_start_noise_ratio = 1.1;
  // The validation check: the validation trials are inconsistent with the
  // fit when their largest RMSE / noise floor exceeds this times the fit
  // trials' (taken as at least 1). 1.5: simulated with the truth's own
  // parameters, the shipped synthetic trials are at 0.93-1.37 x the
  // surviving noise (docs/benchmarks.md, "Trials"). A fit at the noise
  // whose validation is not has found one of several minima of the fit
  // trials' cost; its intervals, from the local curvature, then bound
  // nothing (session 7: the noise-only twins' fits at 0.98-1.12 x the
  // noise with validation at 2.98-6.25 x held 2 to 25-fold wrong values
  // with narrow intervals).
  double validation_noise_ratio = 1.5;
  // A parameter is called determined only when at least this many starts
  // end near-optimal (near_optimal_factor) and agree within its interval
  // (else its reason is "unconfirmed"; 1: the local curvature alone, as
  // before session 8). Session 8: the noise-only twins' fits hold minima at
  // the noise in which a parameter sits 1.1-18-fold off the truth with an
  // interval from +-4 % to a factor 2.5 (11L: K_rz 110 [105, 115] N/mm,
  // truth 9.14, its ramps consistent with its sine; fitted with its ramps
  // too, 5 of 6 determined parameters missed the truth). One start cannot see the
  // other minima; a second that reaches the same cost elsewhere can
  // (--multistart).
  int confirming_starts = 2;
  // The linearity check, on each parameter the rules above leave
  // determined: the fit trials are simulated with it alone moved to each end
  // of its 95 % interval (u_i +- 1.96 sigma_i, clipped to the bounds; an end
  // clipped to under half of that is not checked; the others at the
  // optimum), two simulations per parameter (calibrate/linearity_check.h).
  // The interval comes from the linear model r(u) ~ r* + J (u - u*) of the
  // covariance's Jacobian J, which predicts the change of the curves
  // |r(end) - r*|^2 = delta^2 |J e_i|^2. Where the simulated change differs
  // from that by more than this factor (either way, at either end), the
  // linear model does not hold over the interval, which then bounds
  // nothing: "nonlinear". 0 turns the check off. 2: a factor sqrt(2) on the
  // curves' slope over the interval. Session 13, on the two noise-only
  // twins where parameters were called determined (docs/benchmarks.md):
  // the three that missed the truth are flagged (2R lateral wide K_rz,
  // ratios 0.22 and 17; 14L K_theta_z 0.25 and 5.5, T_r 0.49 at its high
  // end, just inside the factor's reach), with one of the seven that held
  // it (2R wide K_theta_r, 0.063 at its high end: its curves change by
  // less than the simulation's own jitter); the other six read 0.85-1.18.
  double linearity_factor = 2.0;
  // Half-width of the later starts' draw, in the scaled unknowns (a
  // stiffness's logarithm: 2 is a factor of e^2 = 7.4 either way). 2 since
  // session 26 (0.7 before, a factor of 2): the thesis's optimized sets lie
  // up to e^3.4 from its initial ones, and the noise-only twins' extra
  // starts reached the noise on four of four with 2 against two of four
  // with 0.7 (docs/benchmarks.md, sessions 23 and 26).
  double multistart_spread = 2.0;
  // Where the later starts are drawn around: "initial" (the start set, to
  // escape local minima) or "best" (the best optimum found so far: hops
  // along the near-optimal valley, which map its spread; each such start
  // begins near the valley floor, so it converges in fewer iterations).
  std::string multistart_from = "initial";
  // The multi-start draws' RNG seed (std::mt19937_64); written into fit.json.
  std::uint64_t seed = 1;
  // Near-optimal set: starts whose final cost is within this factor of the best.
  double near_optimal_factor = 1.1;
  // Standard errors, correlations and identifiability at the optimum
  // (covariance_step's 2n + 1 simulations); false: none.
  bool compute_covariance = true;
  int profile_points = 7;                 // K_theta-T_z trade-off profile (0: none)
  // Called after every Ceres iteration: start index, iteration, cost, and
  // the fit trials' simulations so far (all starts).
  std::function<void(int start, int iteration, double cost, long simulations)> progress;
  bool IsValid(std::string* error) const;
};

enum class FitTermination { kConverged, kNoConvergence, kFailed };

struct TrialFit {
  std::string trial;
  std::string role;
  bool ok = false;
  std::string message;
  double rmse = 0.0;              // m
  double nrms = 0.0;
  double max_measured = 0.0;      // m
  double max_simulated = 0.0;     // m
  // The measurement noise in this trial's residuals (EstimateNoiseFloor,
  // calibrate/noise_floor.h), m; NAN when the simulation failed.
  double noise_floor = NAN;
  int samples = 0;                // compared samples
  // Where the misfit lies (calibrate/residual_signature.h); not ok when
  // the simulation failed.
  ResidualSignature signature;
};

struct StartResult {
  std::vector<double> unknowns;
  double cost = 0.0;              // 1/2 sum r^2, r in mm
  int iterations = 0;              // all passes, rejected steps included
  int passes = 0;                  // Ceres solves (secant pass, 1, restarts that ran)
  int successful_steps = 0;       // Ceres's accepted / rejected trust-region steps (coarse pass's included)
  int unsuccessful_steps = 0;
  // Where this start's simulations went, the iDisp pass's apart
  // (offset_simulations): cost-only evaluations, Jacobians simulated (each
  // n columns, plus the point unless its residuals were reused) and
  // Jacobians answered from the cache (no simulation).
  long residual_evaluations = 0;
  long jacobian_evaluations = 0;
  long secant_evaluations = 0;    // secant Jacobians (secant_columns columns each)
  long directional_evaluations = 0;  // line-search trial points' directional Jacobians (1 each)
  long jacobian_cache_hits = 0;
  long residual_cache_hits = 0;   // cost evaluations answered from the cache
  // jacobian "tangent": Jacobians whose tangents failed or grew without
  // bound and were taken by finite differences instead.
  long tangent_fallbacks = 0;
  // Finite-difference probes simulated again from the other side of their
  // point after their simulation failed (SpecimenCost).
  long probe_retries = 0;
  // Full Jacobians taken from tangents (in jacobian_evaluations; the others
  // there are finite-difference ones).
  long tangent_jacobians = 0;
  // Jacobian columns handed to Ceres as zero (FitOptions::freeze_bound_columns),
  // over the start's passes (line-search trial points' Jacobians included;
  // the iDisp and coarse passes' not counted).
  long frozen_columns = 0;
  long simulations = 0;           // of this start, one per trial simulated
  // The coarse pass (FitOptions::coarse_step_factor): its simulations (at
  // the coarse step; not in `simulations`), iterations and end cost (of the
  // coarse model, mm^2); 0 and NAN without one.
  long coarse_simulations = 0;
  int coarse_iterations = 0;
  double coarse_cost = NAN;
  // The iDisp pass (FitOptions::offset_pass_iterations): its simulations
  // (in `simulations`), iterations and end cost (mm^2); 0 and NAN without.
  long offset_simulations = 0;
  int offset_iterations = 0;
  double offset_cost = NAN;
  // After every Ceres iteration (all passes): its cost (mm^2; of the
  // candidate for a rejected step, +inf-like for a failed simulation),
  // whether the step was accepted, and the fit trials' simulations since the
  // fit began (all starts so far).
  bool usable = false;             // Ceres's solution is usable
  bool converged = false;          // its last pass converged (FitOptions::function_tolerance)
  std::vector<double> history_cost;
  std::vector<char> history_accepted;
  std::vector<long> history_simulations;
  std::vector<long> history_tangent_simulations;  // of them, with tangents
  // The coarse simulations since the fit began (all starts so far), and
  // whether the iteration was the coarse pass's (its cost the coarse model's).
  std::vector<long> history_coarse_simulations;
  std::vector<char> history_coarse;
  std::string message;
};

struct FitSummary {
  FitTermination termination = FitTermination::kFailed;
  std::string message;             // Ceres's or ours
  ParameterVector initial;         // as given
  ParameterVector final_parameters;
  // Per spec: ended within 1e-6 x max(1, upper - lower) (thesis units) of
  // a bound; false for a frozen one.
  std::vector<bool> at_bound;
  double initial_cost = 0.0, final_cost = 0.0;
  int fit_residuals = 0;           // m: RMSE = sqrt(2 cost / m), mm
  int iterations = 0;              // of the best start
  long simulations = 0;            // all starts, Jacobians, covariance, profile
  long tangent_simulations = 0;    // of them, with tangents (jacobian "tangent")
  // Measured mean wall time of a fit trial's simulation with tangents over
  // a plain one's (NaN without tangents): a tangent simulation's weight
  // when simulations are compared.
  double tangent_cost_ratio = NAN;
  // The coarse passes (options.coarse_step_factor; 1: none): their
  // simulations (not in `simulations`) and the measured mean wall time of
  // one over a fine one's (NaN without both): their weight when
  // simulations are compared.
  long coarse_simulations = 0;
  double coarse_cost_ratio = NAN;
  double wall_time = 0.0;          // s
  bool project_idisps = false;     // FitOptions::project_idisps used (with free iDisps)
  // The fit trials' noise floor (pooled, m; NAN if unknown) and the extra
  // starts it called for (FitOptions::extra_starts).
  double noise_floor = NAN;
  int extra_starts = 0;
  // Every option the fit ran with, as given (fit.json "options": with the
  // specimen's files they reproduce the fit, the simulations included; the
  // seed, Jacobian, time step, rest, effects ... fit.json also names at its
  // top come from here); `progress` and `threads_now` are cleared (the
  // results do not depend on them, nor on `threads`).
  FitOptions options;
  std::vector<TrialFit> trials;    // fit and validation trials, final set
  std::vector<TrialFit> initial_trials;  // the same with the start set
  std::vector<StartResult> starts;
  // Uncertainty (free parameters, in unknown order; empty when unavailable).
  bool covariance_ok = false;
  std::string covariance_message;
  Eigen::MatrixXd covariance;      // of the scaled unknowns
  double variance_inflation = 1.0; // residual autocorrelation factor applied
  std::vector<double> standard_error;  // scaled unknowns (relative for log-scaled)
  Eigen::MatrixXd correlation;
  Eigen::VectorXd singular_values; // of the scaled Jacobian
  std::vector<std::string> flat_directions;      // described
  std::vector<std::string> correlated_pairs;     // |corr| > 0.95
  std::vector<std::string> undetermined;         // names
  std::vector<std::string> undetermined_reason;  // why, per entry of undetermined
  // The linearity check (FitOptions::linearity_factor), per free parameter
  // (unknown order): the simulated change of the fit trials' curves at the
  // interval's low and high ends over the linear model's prediction; NAN
  // where not checked (the other rules left it undetermined, the check is
  // off, or the bound leaves no room on that side; a failed simulation: +inf).
  std::vector<double> linearity_low, linearity_high;
  // The validation check (FitOptions::validation_noise_ratio): the largest
  // RMSE / noise floor among the fit trials and among the validation trials
  // (NAN: none), and whether the validation trials are consistent with the
  // fit; when not, every free parameter is undetermined ("validation").
  double fit_noise_ratio = NAN, validation_noise_ratio = NAN;
  double validation_ratio_limit = NAN;  // FitOptions::validation_noise_ratio used
  bool validation_consistent = true;
  // Whether validation trials were held out of the fit (false for
  // FitOptions::fit_validation_trials, or a specimen without ramps).
  bool held_out_trials = false;
  // Spread of the near-optimal set: the starts whose final cost is within
  // near_optimal_factor of the best; per free parameter (unknown order) the
  // smallest and largest value among them, in the thesis's units.
  int near_optimal_starts = 0;
  int confirming_starts = 1;       // FitOptions::confirming_starts used
  std::vector<double> near_optimal_min, near_optimal_max;
  // Cost along the K_theta-T_z trade-off (factor on K_theta, T_z moved along
  // their covariance's principal direction), or empty. The other unknowns
  // are held at the optimum: a slice, whose cost bounds the profile's (the
  // others re-optimized) from above, and whose valley can be less steep
  // than this direction. Moving them along their conditional mean
  // C_o2 C_22^-1 d2 (the quadratic model's valley) was tried (session 32):
  // 3 to 6 of the 7 points of 11L, 14L and 2R medial narrow did not
  // simulate, and 11L's outer points cost 3-5 x more, the linear path
  // leaving the quadratic region well before a factor 2 on K_theta.
  std::vector<double> profile_k_theta_factor, profile_t_z_factor, profile_cost;
  bool IsSolutionUsable() const { return termination != FitTermination::kFailed; }
  ParameterSet FittedSet(int fitted_trial) const { return final_parameters.AsParameterSet(fitted_trial); }

  FitSummary(const ParameterVector& p) : initial(p), final_parameters(p) {}
};

// The iDisp (m) of each of `validate`'s trials for the fitted parameters p:
// the trial's own, else the first fit trial's (the thesis ran its ramps with
// the sine's optimum).
std::vector<double> ValidationIdisp(const SpecimenObjective& validate, const ParameterVector& p);

// @throws std::invalid_argument for bad options or a specimen without fit
// trials with data; everything else is a status in the summary.
FitSummary FitSpecimen(const PreparedSpecimen& specimen, const FitOptions& options);
// The same from `start` (options.start_set then only names it in reports):
// its set, and a fit trial's iDisp from start.trial_initial_displacement
// where the file gives one (else the set's). @throws std::invalid_argument
// also for a start outside the bounds.
FitSummary FitSpecimen(const PreparedSpecimen& specimen, const FitOptions& options,
                       const ParameterSetFile& start);

}  // namespace tessera
