#include "calibrate/fit.h"
#include "calibrate/fit_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

using testing::CiTwinBaseYaml;

// Writes and synthesizes the CI twin (tests/testing/ci_twin.h; its
// "initial" set differs from the truth in the four freed parameters only)
// under `root`; its surviving noise in *noise.
// With foreign_ramp_k_theta (N/mm) > 0 the validation ramp's recording is
// replaced by one of the same base with that K_theta in the truth (600): a
// ramp recorded on another specimen, which the fit of the sine cannot
// predict.
PreparedSpecimen* MakeTwin(const fs::path& root, double* noise, double foreign_ramp_k_theta = 0.0) {
  const SynthesisSummary s = testing::SynthesizeCiTwin(root, 11);
  if (!s.ok) return nullptr;
  *noise = s.surviving_displacement_noise;
  if (foreign_ramp_k_theta > 0.0) {
    std::string base = CiTwinBaseYaml();
    const std::string truth_k = "k_theta_N_per_mm: 600";  // the optimized set's (the truth)
    const size_t at = base.find(truth_k);
    if (at == std::string::npos) return nullptr;
    base.replace(at, truth_k.size(), "k_theta_N_per_mm: " + std::to_string(foreign_ramp_k_theta));
    if (!testing::SynthesizeCiTwin(root / "other", 12, base).ok) return nullptr;
    fs::copy_file(root / "other" / "out" / "data" / "twin-ramp.csv", root / "out" / "data" / "twin-ramp.csv",
                  fs::copy_options::overwrite_existing);
  }
  return new PreparedSpecimen(PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string())));
}

// The four free parameters of the twin: K_theta, T_z, DR and iDisp.
FitOptions TwinFitOptions() {
  FitOptions o;
  o.frozen = {"k_theta_r", "k_theta_z", "k_r", "k_rz", "k_z", "t_theta", "t_r", "toe_half_length"};
  o.profile_points = 3;
  return o;
}

// One fit of the twin per test suite, with the options of the suite's
// SetUpTestSuite (ctest runs each TEST in its own process).
class TwinFitTest : public ::testing::Test {
 protected:
  static void FitTwin(const std::string& tag, const FitOptions& o, double foreign_ramp_k_theta = 0.0) {
    root_ = new fs::path(fs::temp_directory_path() / ("tessera_" + tag + "." + std::to_string(::getpid())));
    prepared_ = MakeTwin(*root_, &noise_, foreign_ramp_k_theta);
    ASSERT_NE(prepared_, nullptr);
    summary_ = new FitSummary(FitSpecimen(*prepared_, o));
    // The figures the comments below quote (run the test binary to see them).
    const double rmse = std::sqrt(2.0 * summary_->final_cost / std::max(summary_->fit_residuals, 1));
    long start_simulations = 0;
    for (const StartResult& r : summary_->starts) start_simulations += r.simulations;
    std::printf("[ twin fit ] %s: %ld simulations, %ld in the starts (%ld with tangents, %ld coarse), "
                "cost %.7g mm^2, fit RMSE / noise floor %.3f\n",
                tag.c_str(), summary_->simulations, start_simulations, summary_->tangent_simulations,
                summary_->coarse_simulations, summary_->final_cost,
                units::MToMm(summary_->noise_floor) > 0 ? rmse / units::MToMm(summary_->noise_floor) : 0.0);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete summary_;
    delete prepared_;
    delete root_;
  }
  static fs::path* root_;
  static PreparedSpecimen* prepared_;
  static FitSummary* summary_;
  static double noise_;
};
fs::path* TwinFitTest::root_ = nullptr;
PreparedSpecimen* TwinFitTest::prepared_ = nullptr;
FitSummary* TwinFitTest::summary_ = nullptr;
double TwinFitTest::noise_ = 0.0;

class FitTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    // Five starts: the K_theta-T_z trade-off shows here as separate
    // near-optimal solutions (the thesis's 5.2.1) of about equal cost, which
    // one start's local covariance cannot see; the starts' spread flags
    // them, and so does the pair's correlation in a covariance whose
    // Jacobian sees the slope over the interval (FitOptions::
    // covariance_step). Measured (session 6, with the rest before the
    // profile): the five starts end at K_theta 533-549 N/mm, T_z 154-174
    // N*mm/deg (cost 0.0022809-0.0022862 mm^2; truth 600 / 114), their
    // spread inside the 95 % interval (K_theta +-9 %); the pair's
    // correlation flags both. Session 5 (no rest, the fit's own Jacobian):
    // four near 547 / 155, one at 586 / 121, which alone flagged them.
    // Session 11, at the default h = 20 ms: K_theta 536-567 N/mm, T_z
    // 136-170 N*mm/deg, cost 0.0022818-0.0022916 mm^2, 539 simulations in
    // the five starts (at 10 ms: 364).
    o.multistart = 5;
    FitTwin("fit_test", o);
  }
};

// One fit serves all checks (ctest runs each TEST in its own process).
void CheckConvergesToTheNoise(const FitSummary* summary_, double noise_) {
  ASSERT_TRUE(summary_->IsSolutionUsable()) << summary_->message;
  EXPECT_EQ(summary_->termination, FitTermination::kConverged) << summary_->message;
  ASSERT_EQ(summary_->trials.size(), 2u);
  // At the truth only noise is left: the fit reaches it within 10 % (the
  // RMSE of 1000 correlated samples scatters by about 5 %, see
  // synthesize_test.cc), and the validation ramp, not fitted, also does.
  EXPECT_LT(summary_->trials[0].rmse, 1.10 * noise_) << summary_->trials[0].rmse;
  EXPECT_LT(summary_->trials[1].rmse, 1.25 * noise_) << summary_->trials[1].rmse;
  EXPECT_LT(summary_->final_cost, summary_->initial_cost);
  // The noise floor estimated from the residuals alone is the surviving
  // noise the synthesizer states (within the estimator's scatter, a few %
  // at 1000 samples), and a fit at the noise asks for no extra start.
  EXPECT_NEAR(summary_->noise_floor, noise_, 0.1 * noise_);
  EXPECT_EQ(summary_->extra_starts, 0);
  for (const TrialFit& t : summary_->trials) EXPECT_NEAR(t.noise_floor, noise_, 0.15 * noise_) << t.trial;
  // Both trials at the noise: the validation check passes.
  EXPECT_TRUE(summary_->validation_consistent) << summary_->validation_noise_ratio;
  EXPECT_LT(summary_->validation_noise_ratio, 1.25 * 1.15);
  EXPECT_LT(summary_->fit_noise_ratio, 1.10 * 1.15);
}

void CheckDeterminedParametersHoldTheTruth(const FitSummary* summary_, const PreparedSpecimen* prepared_) {
  ASSERT_TRUE(summary_->covariance_ok) << summary_->covariance_message;
  // The filtered noise is correlated: the reported covariance is inflated
  // for it (about 6 at 10 Hz / 100 Hz, 1 + 2 sum rho_k of a filtfilt'ed white
  // noise).
  EXPECT_GT(summary_->variance_inflation, 3.0);
  EXPECT_LT(summary_->variance_inflation, 10.0);
  const ParameterSet truth = SelectParameterSet(prepared_->description, "optimized");
  const ParameterVector truth_vector(truth, {"twin-sine"}, {}, ParameterBounds{});
  const auto& specs = summary_->final_parameters.specs();
  const auto& free = summary_->final_parameters.free_indices();
  ASSERT_EQ(free.size(), 4u);  // k_theta, t_z, damping_ratio, iDisp
  int determined = 0;
  for (size_t k = 0; k < free.size(); ++k) {
    const ParameterSpec& p = specs[free[k]];
    if (std::count(summary_->undetermined.begin(), summary_->undetermined.end(), p.name)) continue;
    ++determined;
    // It passed the linearity check (FitOptions::linearity_factor): at both
    // ends of its interval the simulated curves changed as the covariance's
    // linear model predicts, within the factor.
    const double f = FitOptions{}.linearity_factor;
    ASSERT_EQ(summary_->linearity_low.size(), free.size());
    for (double q : {summary_->linearity_low[k], summary_->linearity_high[k]}) {
      ASSERT_FALSE(std::isnan(q)) << p.name;  // no bound within the interval here
      EXPECT_GE(q, 1.0 / f) << p.name;
      EXPECT_LE(q, f) << p.name;
    }
    const double se = summary_->standard_error[k];
    const double truth_value = truth_vector.specs()[free[k]].value;  // thesis units
    if (p.log_scaled) {
      // The truth lies within exp(+-1.96 se) of the estimate.
      EXPECT_LE(std::abs(std::log(truth_value / p.value)), 1.96 * se) << p.name << " " << p.value;
    } else {
      EXPECT_LE(std::abs(truth_value - p.value), 1.96 * se) << p.name << " " << p.value;
    }
  }
  for (size_t k = 0; k < free.size(); ++k)
    std::printf("%s: %.6g, se %.3g, near-optimal %.6g - %.6g, linearity %.3g %.3g\n",
                specs[free[k]].name.c_str(), specs[free[k]].value, summary_->standard_error[k],
                summary_->near_optimal_min[k], summary_->near_optimal_max[k], summary_->linearity_low[k],
                summary_->linearity_high[k]);
  // iDisp is always determined on this twin (the report is not vacuous).
  // So is DR here (session 6: 0.2266, +-1.5 %, truth 0.225; session 5's
  // fit-step Jacobian gave +-0.2 % and the starts' spread flagged it).
  EXPECT_GE(determined, 1);
  EXPECT_EQ(std::count(summary_->undetermined.begin(), summary_->undetermined.end(),
                       std::string("initial_displacement:twin-sine")),
            0);
  // The truth itself is near-optimal: within near_optimal_factor (1.1) of
  // the best cost (measured 1.04; its noise-only cost is the floor the fit
  // reaches, up to the fit's own use of the noise).
  RigOptions rig;
  const SpecimenObjective objective(*prepared_, "fit", rig);
  std::vector<double> r(objective.num_residuals());
  ASSERT_TRUE(objective.Evaluate(truth.tissue, {truth.initial_displacement}, r.data(), nullptr));
  double truth_cost = 0.0;
  for (double x : r) truth_cost += 0.5 * x * x;
  EXPECT_LT(truth_cost, FitOptions{}.near_optimal_factor * summary_->final_cost);
  EXPECT_GE(truth_cost, 0.9 * summary_->final_cost);
}

void CheckRunStatistics(const FitSummary* summary_) {
  EXPECT_GT(summary_->iterations, 0);
  EXPECT_GT(summary_->simulations, 10);
  EXPECT_EQ(summary_->options.seed, 1u);
  EXPECT_EQ(summary_->profile_cost.size(), 3u);
  // The profile's middle point is the optimum itself.
  EXPECT_NEAR(summary_->profile_cost[1], summary_->final_cost, 1e-9 * summary_->final_cost + 1e-12);
  // Accounting of every start: each iteration's cost is in the history, the
  // last one the start's final cost; the simulations are those of the
  // evaluations: a cost-only one simulates each fit trial once, a Jacobian
  // each fit trial per free tissue column and its own trial per iDisp
  // column (calibrate/point_evaluation.h), plus at most the point (its
  // residuals may be reused); cache hits none.
  const int n = summary_->final_parameters.num_free();
  long fit_trials = 0;
  for (const TrialFit& t : summary_->trials) fit_trials += t.role == "fit" ? 1 : 0;
  // With the iDisps projected out (FitOptions::project_idisps) Ceres's
  // unknowns are the free tissue ones: no iDisp column.
  long per_jacobian = 0;
  for (int i : summary_->final_parameters.free_indices())
    per_jacobian += i < FieldElementParameters::kCount ? fit_trials : (summary_->project_idisps ? 0 : 1);
  long simulations = 0;
  for (const StartResult& r : summary_->starts) {
    ASSERT_EQ(r.history_cost.size(), static_cast<size_t>(r.iterations));
    ASSERT_EQ(r.history_simulations.size(), r.history_cost.size());
    ASSERT_EQ(r.history_accepted.size(), r.history_cost.size());
    // The start ended at its best accepted point (Ceres returns the
    // minimum; with non-monotonic steps later accepted ones may be higher)
    // of its fine passes (a coarse pass's costs are the coarse model's).
    ASSERT_EQ(r.history_coarse.size(), r.history_cost.size());
    double best_accepted = INFINITY;
    for (size_t i = 0; i < r.history_cost.size(); ++i)
      if (r.history_accepted[i] && !r.history_coarse[i]) best_accepted = std::min(best_accepted, r.history_cost[i]);
    EXPECT_DOUBLE_EQ(best_accepted, r.cost);
    for (size_t i = 1; i < r.history_simulations.size(); ++i)
      EXPECT_GE(r.history_simulations[i], r.history_simulations[i - 1]);
    // One pass, then at most `restarts` (1 by default) from its end point;
    // the secant mode adds at least one secant pass before them.
    const int restarts = FitOptions{}.restarts;
    if (summary_->options.jacobian == "secant") {
      EXPECT_GE(r.passes, 2);
    } else {
      // The tangent mode may add one finite-difference pass after its
      // tangent pass (a stall above the floor).
      EXPECT_GE(r.passes, 1);
      EXPECT_LE(r.passes, 1 + restarts + (summary_->options.jacobian == "tangent" ? 1 : 0));
    }
    // Ceres counts its iteration 0 among the successful steps.
    EXPECT_EQ(r.successful_steps + r.unsuccessful_steps, r.iterations);
    // The window counts effective variances (function_tolerance_
    // autocorrelation) once a pass is at the noise: every pass it ended at
    // a lowest cost L with sqrt(2 L / m) <= extra_start_noise_ratio x the
    // floor found the residuals' autocorrelation factor rho there, which
    // the message then gives; one that it ended above gives none (the
    // uncorrected law, rho = 1). The twins' filtered noise gives rho ~ 5;
    // rho = 1 + 2 sum_{k=1..20} (1 - k/21) rho_k is at most 1 + 2 x 10 = 21.
    if (summary_->options.function_tolerance_autocorrelation && std::isfinite(summary_->noise_floor)) {
      const double at_noise_mm = 1e3 * summary_->options.extra_start_noise_ratio * summary_->noise_floor;
      const double at_noise_cost = 0.5 * summary_->fit_residuals * at_noise_mm * at_noise_mm;
      // (The window's messages; Ceres's own "Function tolerance reached."
      // has no figures to check.)
      const std::string window = "Function tolerance reached over the last";
      for (size_t at = r.message.find(window); at != std::string::npos; at = r.message.find(window, at + 1)) {
        const std::string pass = r.message.substr(at, r.message.find(';', at) - at);
        const size_t arrow = pass.find(" -> ");
        ASSERT_NE(arrow, std::string::npos) << pass;
        const double lowest = std::stod(pass.substr(arrow + 4));
        const size_t rho_at = pass.find(", rho ");
        // (The message rounds L to 6 digits: a pass that close to the
        // threshold is not judged.)
        if (std::abs(lowest - at_noise_cost) < 1e-5 * at_noise_cost) continue;
        if (lowest > at_noise_cost) {
          EXPECT_EQ(rho_at, std::string::npos) << pass << " (above the noise: " << at_noise_cost << ")";
          continue;
        }
        ASSERT_NE(rho_at, std::string::npos) << pass << " (at the noise: " << at_noise_cost << ")";
        const double rho = std::stod(pass.substr(rho_at + 6));
        EXPECT_GT(rho, 1.0) << pass;
        EXPECT_LE(rho, 21.0) << pass;
      }
    }
    // A secant Jacobian simulates its secant_columns (2) columns, a
    // directional one its line (1), plus the point unless its residuals
    // are known.
    // A tangent Jacobian simulates each fit trial once, with tangents, the
    // point included (a fallback to differences as a forward-difference one).
    const int c = std::min(n, FitOptions{}.secant_columns);
    // (The tangent mode's finite-difference Jacobians: its fallbacks and
    // those of the passes after its handover.)
    if (summary_->options.jacobian != "tangent") {
      EXPECT_EQ(r.tangent_jacobians, 0);
    }
    const long differences = r.jacobian_evaluations - r.tangent_jacobians;
    const long jacobian_min = fit_trials * r.tangent_jacobians + per_jacobian * differences;
    const long jacobian_max = fit_trials * r.tangent_jacobians + (per_jacobian + fit_trials) * differences;
    // The counters are the full passes' (the iDisp pass's simulations apart).
    // A secant or directional probe simulates one trial at least, every fit
    // trial at most.
    // A failed probe simulated again from the other side of its point
    // (probe_retries) simulates as many trials as the probe.
    const long passes_simulations = r.simulations - r.offset_simulations;
    EXPECT_GE(passes_simulations, fit_trials * r.residual_evaluations + jacobian_min +
                                      c * r.secant_evaluations + r.directional_evaluations +
                                      r.probe_retries);
    EXPECT_LE(passes_simulations, fit_trials * r.residual_evaluations + jacobian_max +
                                      (c + 1) * fit_trials * r.secant_evaluations +
                                      2 * fit_trials * r.directional_evaluations +
                                      fit_trials * r.probe_retries);
    if (summary_->options.jacobian != "secant") {
      EXPECT_EQ(r.secant_evaluations, 0);
    }
    simulations += r.simulations;
  }
  EXPECT_EQ(summary_->fit_residuals > 0, true);
  // All starts' simulations, plus the start and final evaluations, the
  // covariance's Jacobian when not cached, the profile and the validation.
  EXPECT_LT(simulations, summary_->simulations);
}

// The two checks every converged twin fit passes, each under its trace.
void CheckReachesTheNoise(const FitSummary* summary, double noise) {
  {
    SCOPED_TRACE("converges to the surviving noise");
    CheckConvergesToTheNoise(summary, noise);
  }
  {
    SCOPED_TRACE("run statistics");
    CheckRunStatistics(summary);
  }
}

TEST_F(FitTest, SyntheticTwin) {
  for (const StartResult& r : summary_->starts) {
    ParameterVector p = summary_->final_parameters;
    p.SetFreeUnknowns(r.unknowns.data());
    std::printf("start: %ld simulations, %d iterations, cost %.6g mm^2, K_theta %.1f N/mm, T_z %.1f N*mm/deg\n",
                r.simulations, r.iterations, r.cost, p.specs()[0].value, p.specs()[8].value);
  }
  {
    SCOPED_TRACE("converges to the surviving noise");
    CheckConvergesToTheNoise(summary_, noise_);
  }
  {
    SCOPED_TRACE("determined parameters hold the truth");
    CheckDeterminedParametersHoldTheTruth(summary_, prepared_);
  }
  {
    SCOPED_TRACE("run statistics");
    CheckRunStatistics(summary_);
  }
  {
    // Each trial's residual signature is of its own residuals: the same
    // samples and RMS as its error measures (rounding apart).
    SCOPED_TRACE("residual signatures");
    for (const std::vector<TrialFit>* trials : {&summary_->trials, &summary_->initial_trials})
      for (const TrialFit& t : *trials) {
        ASSERT_TRUE(t.ok) << t.trial;
        ASSERT_TRUE(t.signature.ok) << t.trial << ": " << t.signature.message;
        EXPECT_EQ(t.signature.samples, t.samples) << t.trial;
        EXPECT_NEAR(t.signature.rms, t.rmse, 1e-12 * t.rmse) << t.trial;
      }
  }
}

// The same twin with tangent Jacobians handed over to finite differences
// (jacobian "tangent", tangent_handover_ratio 10: each start's first pass
// from tangents until its fit RMSE is within 10 x the noise floor, finite
// differences after that). It reaches the noise as the default fit does;
// the first start begins at the initial set, far above the floor, so it
// hands over; every start took both kinds of Jacobian.
class FitTangentHandoverTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.jacobian = "tangent";
    FitTwin("fit_tangent_handover_test", o);
  }
};

TEST_F(FitTangentHandoverTest, TangentsFarFromTheOptimumThenFiniteDifferences) {
  CheckReachesTheNoise(summary_, noise_);
  const FitOptions defaults;
  EXPECT_EQ(summary_->options.jacobian, "tangent");
  ASSERT_EQ(defaults.tangent_handover_ratio, 10.0);
  const double rmse0_mm = std::sqrt(2.0 * summary_->initial_cost / summary_->fit_residuals);
  ASSERT_GT(rmse0_mm, defaults.tangent_handover_ratio * units::MToMm(summary_->noise_floor));
  const StartResult& first = summary_->starts.front();
  EXPECT_NE(first.message.find("fit RMSE within 10 x the noise floor"), std::string::npos) << first.message;
  EXPECT_NE(first.message.find("finite differences from there"), std::string::npos) << first.message;
  for (const StartResult& r : summary_->starts) {
    EXPECT_GT(r.tangent_jacobians, 0);
    EXPECT_GT(r.jacobian_evaluations, r.tangent_jacobians);
    // After the handover no simulation carries tangents.
    const long tangent_end = r.history_tangent_simulations.back();
    size_t i = 0;
    while (r.history_tangent_simulations[i] < tangent_end) ++i;
    for (size_t k = i; k < r.history_tangent_simulations.size(); ++k)
      EXPECT_EQ(r.history_tangent_simulations[k], tangent_end);
    EXPECT_LT(i + 1, r.history_tangent_simulations.size());  // finite-difference iterations follow
  }
}

// The same twin fitted with secant Jacobians (one start): it reaches the
// noise as the finite-difference fit does, with fewer simulations per
// iteration, and its accounting adds up. Its covariance rests on a finite-
// difference Jacobian (the second pass ends on one).
class FitSecantTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.jacobian = "secant";
    // Without the default restart of the closing finite-difference pass
    // (measured: 63 simulations in session 5, 53 in session 6 with the rest,
    // 129 at h = 20 ms in session 11, where 10 ms took 57).
    o.restarts = 0;
    FitTwin("fit_secant_test", o);
  }
};

TEST_F(FitSecantTest, SyntheticTwin) {
  {
    SCOPED_TRACE("converges to the surviving noise");
    CheckConvergesToTheNoise(summary_, noise_);
  }
  {
    SCOPED_TRACE("run statistics");
    CheckRunStatistics(summary_);
    ASSERT_EQ(summary_->starts.size(), 1u);
    const StartResult& r = summary_->starts[0];
    std::printf("secant fit: %ld simulations, %d passes, %d iterations, cost %.6g mm^2; %s\n",
                r.simulations, r.passes, r.iterations, r.cost, r.message.c_str());
    EXPECT_EQ(summary_->options.jacobian, "secant");
    EXPECT_GT(r.secant_evaluations, 0);
    // The first Jacobian of each pass by finite differences at least.
    EXPECT_GE(r.jacobian_evaluations, 2);
  }
  {
    SCOPED_TRACE("covariance from finite differences");
    ASSERT_TRUE(summary_->covariance_ok) << summary_->covariance_message;
    EXPECT_EQ(summary_->standard_error.size(), 4u);
  }
  {
    // One start: nothing is confirmed by a second near-optimal one, so no
    // parameter is called determined (FitOptions::confirming_starts = 2),
    // while FitTest's five starts determine iDisp.
    SCOPED_TRACE("unconfirmed");
    EXPECT_EQ(summary_->near_optimal_starts, 1);
    EXPECT_EQ(summary_->confirming_starts, FitOptions{}.confirming_starts);
    ASSERT_EQ(summary_->undetermined.size(), 4u);
    ASSERT_EQ(summary_->undetermined_reason.size(), 4u);  // the loop below checks each
    for (const std::string& why : summary_->undetermined_reason)
      EXPECT_NE(why.find("unconfirmed"), std::string::npos) << why;
  }
}

// The same twin fitted with tangent Jacobians (one start): it reaches the
// noise with fewer simulations than forward differences take (each Jacobian
// one simulation with tangents instead of n = 4; measured at h = 20 ms: 22
// simulations, 8 of them with tangents, against the default directional
// fit's 103; at 10 ms 22 against 47), every full
// Jacobian came from tangents (no fallback), and its one tangent pass ends
// at the floor, so no finite-difference pass follows.
class FitTangentTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.jacobian = "tangent";
    o.tangent_handover_ratio = 0;  // the tangent pass to its own convergence
    FitTwin("fit_tangent_test", o);
  }
};

TEST_F(FitTangentTest, ReachesTheNoiseWithTangentJacobians) {
  ASSERT_EQ(summary_->starts.size(), 1u);
  const StartResult& r = summary_->starts[0];
  std::printf("tangent fit: %ld simulations (%ld with tangents), %d iterations, cost %.6g mm^2, "
              "%ld Jacobians, %ld fallbacks; %s\n",
              r.simulations, summary_->tangent_simulations, r.iterations, r.cost,
              r.jacobian_evaluations, r.tangent_fallbacks, r.message.c_str());
  CheckReachesTheNoise(summary_, noise_);
  EXPECT_EQ(summary_->options.jacobian, "tangent");
  EXPECT_GT(r.jacobian_evaluations, 0);
  EXPECT_EQ(r.tangent_fallbacks, 0);
  EXPECT_EQ(r.passes, 1);
  EXPECT_NE(r.message.find("tangent pass"), std::string::npos) << r.message;
  // One tangent simulation per full Jacobian of the fit (one fit trial).
  EXPECT_GE(summary_->tangent_simulations, r.jacobian_evaluations);
}

// The same twin with a coarse first pass (coarse_step_factor 2: its
// simulations at 2 x the twin's time step): the coarse pass converges, the
// fine passes go on from its end point and reach the noise, near-optimal
// for the fine-only fit's basin; the coarse simulations are counted apart
// (not in StartResult::simulations), their measured cost ratio is below 1,
// and the history marks the coarse pass's iterations, which come first.
class FitCoarsePassTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.coarse_step_factor = 2;
    FitTwin("fit_coarse_pass_test", o);
  }
};

TEST_F(FitCoarsePassTest, AFirstPassAtTwiceTheStepThenTheFinePasses) {
  ASSERT_EQ(summary_->starts.size(), 1u);
  const StartResult& r = summary_->starts[0];
  std::printf("coarse pass: %d iterations, %ld coarse simulations (cost ratio %.3g), cost %.6g; "
              "then %ld fine simulations to %.6g mm^2; %s\n",
              r.coarse_iterations, r.coarse_simulations, summary_->coarse_cost_ratio, r.coarse_cost,
              r.simulations, r.cost, r.message.c_str());
  CheckReachesTheNoise(summary_, noise_);
  EXPECT_EQ(summary_->options.coarse_step_factor, 2);
  EXPECT_GT(r.coarse_iterations, 0);
  EXPECT_GT(r.coarse_simulations, 0);
  EXPECT_EQ(summary_->coarse_simulations, r.coarse_simulations);
  EXPECT_TRUE(std::isfinite(r.coarse_cost));
  EXPECT_NE(r.message.find("coarse pass (h x 2)"), std::string::npos) << r.message;
  // Half the steps: each coarse simulation costs about 0.58 of a fine one
  // ((25 + 100 + 250) / (50 + 100 + 500) steps: iDisp, rest, the 10 s sine).
  // The ratio is of wall times, so it is recorded, not asserted (a loaded
  // machine moves it; performance belongs to the benchmarks).
  RecordProperty("coarse_cost_ratio", std::to_string(summary_->coarse_cost_ratio));
  EXPECT_GT(summary_->coarse_cost_ratio, 0.0);
  // The history: the coarse pass's iterations first, then the fine ones.
  ASSERT_EQ(r.history_coarse.size(), r.history_cost.size());
  ASSERT_GT(r.history_coarse.size(), static_cast<size_t>(r.coarse_iterations));
  for (size_t i = 0; i < r.history_coarse.size(); ++i)
    EXPECT_EQ(r.history_coarse[i], i < static_cast<size_t>(r.coarse_iterations) ? 1 : 0) << i;
  EXPECT_EQ(r.history_coarse_simulations.back(), r.coarse_simulations);
  // Near-optimal for the fine-only fit's basin (FitDirectionalTest's
  // default fit of the same twin; the twin's starts spread by 3 % in cost).
  const FitSummary fine_only = FitSpecimen(*prepared_, TwinFitOptions());
  ASSERT_EQ(fine_only.starts.size(), 1u);
  EXPECT_EQ(fine_only.coarse_simulations, 0);
  EXPECT_EQ(fine_only.starts[0].coarse_iterations, 0);
  EXPECT_LT(r.cost, FitOptions{}.near_optimal_factor * fine_only.starts[0].cost);
}

// The iDisp pass (FitOptions::offset_pass_iterations): each start first
// fits its iDisp alone, the tissue held at the start, then the full passes.
class FitOffsetPassTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.offset_pass_iterations = 5;
    o.project_idisps = false;  // the iDisp pass runs where the iDisps are unknowns
    FitTwin("fit_offset_pass_test", o);
  }
};

TEST_F(FitOffsetPassTest, FitsTheIdispsAloneFirstThenEveryFreeParameter) {
  ASSERT_EQ(summary_->starts.size(), 1u);
  const StartResult& r = summary_->starts[0];
  std::printf("iDisp pass: %d iterations, %ld simulations, cost %.7g mm^2 (start %.7g); "
              "then to %.7g mm^2 in %ld simulations; %s\n",
              r.offset_iterations, r.offset_simulations, r.offset_cost, summary_->initial_cost, r.cost,
              r.simulations, r.message.c_str());
  CheckReachesTheNoise(summary_, noise_);
  EXPECT_GT(r.offset_iterations, 0);
  EXPECT_LE(r.offset_iterations, 5);
  EXPECT_NE(r.message.find("iDisp pass: "), std::string::npos) << r.message;
  // One free iDisp: each of the pass's Jacobians is one simulation, its
  // points one each; Ceres's line search adds at most two per iteration
  // (a trial point and its directional slope). So at most 4 per iteration.
  EXPECT_GT(r.offset_simulations, 0);
  EXPECT_LE(r.offset_simulations, 4L * r.offset_iterations) << r.offset_simulations;
  EXPECT_LT(r.offset_simulations, r.simulations);
  // The pass ends at the minimum over iDisp alone: the fit of the same
  // twin with the tissue frozen at its start (every other free parameter
  // frozen) ends at the same cost. The pass stops on the first accepted
  // step that gains less than function_tolerance (1e-4, relative), so it
  // ends within a few times that of the frozen fit's minimum: kSameMinimum.
  constexpr double kSameMinimum = 1e-3;
  FitOptions frozen = TwinFitOptions();
  frozen.frozen.insert(frozen.frozen.end(), {"k_theta", "t_z", "damping_ratio"});
  frozen.compute_covariance = false;
  frozen.profile_points = 0;
  frozen.extra_starts = 0;
  const FitSummary idisp_alone = FitSpecimen(*prepared_, frozen);
  ASSERT_TRUE(idisp_alone.IsSolutionUsable()) << idisp_alone.message;
  ASSERT_EQ(idisp_alone.final_parameters.num_free(), 1);
  EXPECT_NEAR(r.offset_cost, idisp_alone.final_cost, kSameMinimum * idisp_alone.final_cost);
  EXPECT_LT(r.offset_cost, summary_->initial_cost);
  // The history: the pass's iterations first (costs non-increasing over
  // its accepted steps), then the full passes from its end cost.
  ASSERT_GT(r.history_cost.size(), static_cast<size_t>(r.offset_iterations));
  // (Ceres's sum and the summary's differ in the last digits: kSameSum.)
  constexpr double kSameSum = 1e-8;
  EXPECT_NEAR(r.history_cost[0], summary_->initial_cost, kSameSum * summary_->initial_cost);
  EXPECT_LE(r.history_cost[r.offset_iterations], r.offset_cost * (1.0 + 1e-12));
  // The report carries the pass per start.
  const std::string json = FitSummaryToJson("twin", *summary_).Dump();
  EXPECT_NE(json.find("\"offset_pass_simulations\": " + std::to_string(r.offset_simulations)), std::string::npos);
  EXPECT_NE(json.find("\"offset_pass_cost_mm2\""), std::string::npos);
  // With nothing but iDisps free there is no iDisp pass (it would be the
  // fit itself).
  EXPECT_EQ(idisp_alone.starts[0].offset_iterations, 0);
  EXPECT_EQ(idisp_alone.starts[0].offset_simulations, 0);
  EXPECT_TRUE(std::isnan(idisp_alone.starts[0].offset_cost));
}

// The iDisps projected out (FitOptions::project_idisps): Ceres fits K_theta,
// T_z and DR (the twin's free tissue parameters), each evaluation with the
// sine's best iDisp. It reaches the noise like the full fit, its Jacobians
// have no iDisp column (3 probes instead of 4), and the iDisp it reports
// is the projection's: the final evaluation, simulated at that iDisp, has
// the cost the passes ended at.
class FitProjectedIdispTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.project_idisps = true;
    o.multistart = 2;  // two starts, so a parameter can be confirmed (determined)
    FitTwin("fit_projected_idisp_test", o);
  }
};

TEST_F(FitProjectedIdispTest, FitsTheTissueWithEachTrialAtItsBestIdisp) {
  ASSERT_TRUE(summary_->project_idisps);
  CheckReachesTheNoise(summary_, noise_);
  ASSERT_EQ(summary_->starts.size(), 2u);
  const StartResult& r = summary_->starts[0].cost <= summary_->starts[1].cost ? summary_->starts[0]
                                                                              : summary_->starts[1];
  // The passes' cost (residuals projected from simulations at the start's
  // iDisp) and the final evaluation's (simulated at the projected iDisp)
  // differ by the shift law's error only (idisp_projection_test: below
  // 1e-4 mm per mm of shift on every residual; the shift here is < 1 mm,
  // the cost ~ m s^2 / 2 with s ~ 0.002 mm, so a relative 0.1 is far above
  // it: kSameCost).
  constexpr double kSameCost = 0.1;
  EXPECT_NEAR(summary_->final_cost, r.cost, kSameCost * r.cost);
  // The reported iDisp is the best one for the fitted tissue: moving it by
  // +-5 um (simulated) raises the sine's cost, by m (5 um)^2 / 2 = 0.0125
  // mm^2 for m ~ 1000 samples (the parabola of idisp_projection_test),
  // far above the shift law's error.
  {
    const SpecimenObjective sine(*prepared_, "fit", RigOptions{});
    ParameterVector p = summary_->final_parameters;
    const double d = p.Idisp().at(0);
    for (double delta_mm : {-0.005, 0.005}) {
      std::vector<double> residuals(sine.num_residuals());
      ASSERT_TRUE(sine.Evaluate(p.Tissue(), {d + units::MmToM(delta_mm)}, residuals.data(), nullptr));
      double cost = 0.0;
      for (double v : residuals) cost += 0.5 * v * v;
      const double rise = 0.5 * sine.num_residuals() * delta_mm * delta_mm;
      EXPECT_NEAR(cost, summary_->final_cost + rise, 0.05 * rise) << delta_mm;
    }
  }
  // A Jacobian is one probe per free tissue parameter: the simulations of
  // every Jacobian and cost are counted by CheckRunStatistics with no iDisp
  // column. The truth's iDisp (the optimized set's) is within the fit's
  // interval, like every determined parameter's.
  CheckDeterminedParametersHoldTheTruth(summary_, prepared_);
  const std::string json = FitSummaryToJson("twin", *summary_).Dump();
  EXPECT_NE(json.find("\"idisps\": \"projected\""), std::string::npos);
}

// A joint fit (sine and ramp) with the ramp's iDisp frozen by the user and
// the sine's projected: only the sine's residuals are projected, the
// ramp's stay at its frozen iDisp. The start's iDisp (-0.1 mm) is 0.15 mm
// from the truth's (0.05 mm), so projecting the ramp too would end the
// passes at a cost far below the final evaluation's (the ramp's offset
// alone is m_ramp (0.15 mm)^2 / 2 ~ 5 mm^2 for ~500 samples): the two must
// agree (kSameCost, FitProjectedIdispTest).
class FitProjectedFrozenIdispTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.project_idisps = true;
    o.fit_validation_trials = true;
    o.frozen.push_back("initial_displacement:twin-ramp");
    o.compute_covariance = false;
    o.profile_points = 0;
    o.extra_starts = 0;
    o.max_iterations = 8;  // the check holds at any end point: a few iterations
    FitTwin("fit_projected_frozen_idisp_test", o);
  }
};

TEST_F(FitProjectedFrozenIdispTest, ProjectsOnlyTheFreeIdisps) {
  ASSERT_TRUE(summary_->IsSolutionUsable()) << summary_->message;
  EXPECT_TRUE(summary_->project_idisps);
  ASSERT_EQ(summary_->starts.size(), 1u);
  constexpr double kSameCost = 0.1;
  EXPECT_NEAR(summary_->final_cost, summary_->starts[0].cost, kSameCost * summary_->starts[0].cost);
  const std::vector<double> idisp = summary_->final_parameters.Idisp();
  ASSERT_EQ(idisp.size(), 2u);
  // The ramp's iDisp stays where the user froze it (the initial set's),
  // the sine's moved to its best.
  const double start = SelectParameterSet(prepared_->description, "initial").initial_displacement;
  EXPECT_DOUBLE_EQ(idisp[1], start);
  EXPECT_GT(std::abs(idisp[0] - start), 1e-5);
}

// Directional line-search slopes (the default) against full finite-
// difference Jacobians at every line-search trial point, one start each from
// the same initial set: both reach the noise, to near-optimal costs, along
// the same iterations. A trial point costs the directional fit 2
// simulations instead of n + 1 = 5, and the point Ceres accepts then n more
// for its full Jacobian, so directional slopes simulate less only where
// line searches try more than one point: on the twin with its segments
// chattering in the V (the face rule, before session 36) 103 against 115
// simulations at h = 20 ms; on the smooth twin every line search takes its
// first point, and the directional fit simulates more (the one-way law,
// fixtures/v_block.h: 41 against 35, 7 iterations each; session 36's
// entry-surface law 59 against 45, 8 each).
class FitDirectionalTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.line_search_gradient = "full";
    o.project_idisps = false;  // as measured: the iDisp an unknown of Ceres's
    FitTwin("fit_directional_test", o);
  }
};

TEST_F(FitDirectionalTest, ReachesTheNoiseAlongTheSameIterations) {
  const FitSummary& full = *summary_;
  FitOptions directional_options = TwinFitOptions();
  directional_options.project_idisps = false;
  const FitSummary directional = FitSpecimen(*prepared_, directional_options);
  ASSERT_EQ(full.starts.size(), 1u);
  ASSERT_EQ(directional.starts.size(), 1u);
  const StartResult &f = full.starts[0], &d = directional.starts[0];
  std::printf("full: %ld simulations, %d iterations, cost %.6g; directional: %ld, %d, %.6g "
              "(%ld directional Jacobians)\n",
              f.simulations, f.iterations, f.cost, d.simulations, d.iterations, d.cost,
              d.directional_evaluations);
  {
    SCOPED_TRACE("full");
    CheckReachesTheNoise(&full, noise_);
  }
  {
    SCOPED_TRACE("directional");
    CheckReachesTheNoise(&directional, noise_);
  }
  EXPECT_EQ(f.directional_evaluations, 0);
  EXPECT_GT(d.directional_evaluations, 0);
  // The same path: as many iterations, and the directional fit's extra cost
  // at most its directional Jacobians (1 simulation each) and one full
  // Jacobian's worth (the last accepted point's).
  EXPECT_EQ(d.iterations, f.iterations);
  const long n = static_cast<long>(full.final_parameters.num_free());
  EXPECT_LE(d.simulations, f.simulations + d.directional_evaluations + n);
  // Either end point is near-optimal for the other's basin (the twin's
  // starts spread by 3 % in cost: FitTest).
  EXPECT_LT(d.cost, FitOptions{}.near_optimal_factor * f.cost);
  EXPECT_LT(f.cost, FitOptions{}.near_optimal_factor * d.cost);
}

// The bounds' active set (FitOptions::freeze_bound_columns) on the twin
// with K_theta's lower bound at 960 / 1.25 = 768 N/mm, above its truth (600):
// the fit ends on that bound, where the gradient keeps pushing K_theta out
// of the box, so its column is frozen there, and the other three unknowns
// (T_z, DR, iDisp) go to their minimum given K_theta at the bound. That
// constrained minimum is also where a fit of those three alone, K_theta held
// at 768 N/mm, ends (the reference below; the alignment is the same, it
// uses the "initial" set). Without the active set Ceres projects every step
// that pushes K_theta through the bound back onto it, its model predicts
// decreases the projected steps do not reach, and the fit stops above that
// minimum (measured, session 22: 266 simulations to 0.0033837 mm^2,
// against 167 to 0.0030320 with the active set; the reference: 76
// simulations to 0.0030322).
class FitBoundActiveSetTest : public TwinFitTest {
 protected:
  static FitOptions BoundedOptions(bool freeze) {
    FitOptions o = TwinFitOptions();
    o.bounds.stiffness_factor_below = 1.25;
    o.profile_points = 0;
    o.compute_covariance = false;
    o.extra_starts = 0;
    o.freeze_bound_columns = freeze;
    return o;
  }
  // The constrained minimum: K_theta held on its bound (768 N/mm) from the
  // start, the other unknowns fitted with `o`.
  static FitSummary HeldOnTheBound(FitOptions o) {
    PreparedSpecimen held = *prepared_;
    ParameterSet on_bound = held.description.parameter_sets.at("initial");
    on_bound.tissue.k_theta = 768e3;  // N/m
    held.description.parameter_sets["on_bound"] = on_bound;
    o.start_set = "on_bound";
    o.frozen.push_back("k_theta");
    return FitSpecimen(held, o);
  }
  static void SetUpTestSuite() {
    FitOptions o = BoundedOptions(true);
    o.compute_covariance = true;  // for AParameterOnABoundIsUndetermined (the starts are the same)
    FitTwin("fit_bound_active_set_test", o);
  }
};

// The identifiability report on that fit: K_theta ends on its bound, so its
// interval is cut there and says nothing about where the data would put it:
// "at bound", whatever else holds; T_z, inside its bounds, is not.
TEST_F(FitBoundActiveSetTest, AParameterOnABoundIsUndetermined) {
  const FitSummary& s = *summary_;
  ASSERT_TRUE(s.covariance_ok) << s.covariance_message;
  const auto& specs = s.final_parameters.specs();
  auto reason = [&](const std::string& name) {
    for (size_t k = 0; k < s.undetermined.size(); ++k)
      if (s.undetermined[k] == name) return s.undetermined_reason.at(k);
    return std::string();
  };
  for (size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].frozen) continue;
    const bool has = reason(specs[i].name).find("at bound") != std::string::npos;
    EXPECT_EQ(has, static_cast<bool>(s.at_bound[i])) << specs[i].name << ": " << reason(specs[i].name);
    if (specs[i].name == "k_theta") {
      EXPECT_TRUE(has);
    }
    if (specs[i].name == "t_z") {
      EXPECT_FALSE(has);
    }
  }
}

// The fit with the active set (`frozen`) ends on the bound at the
// constrained minimum (`reference`: K_theta held there), the one without
// (`free`) never lower; `label` names the pair in the printed figures.
void CheckTheConstrainedMinimum(const FitSummary& frozen, const FitSummary& free, const FitSummary& reference,
                                const char* label) {
  ASSERT_TRUE(frozen.IsSolutionUsable()) << frozen.message;
  ASSERT_TRUE(free.IsSolutionUsable()) << free.message;
  ASSERT_TRUE(reference.IsSolutionUsable()) << reference.message;
  ASSERT_EQ(frozen.starts.size(), 1u);
  ASSERT_EQ(free.starts.size(), 1u);
  const StartResult &f = frozen.starts[0], &p = free.starts[0];
  std::printf("%sfrozen bound columns: %ld simulations, cost %.7g, %ld columns frozen; "
              "projected steps only: %ld, %.7g; K_theta held on the bound: %ld, %.7g\n",
              label, f.simulations, f.cost, f.frozen_columns, p.simulations, p.cost, reference.simulations,
              reference.final_cost);
  EXPECT_GT(f.frozen_columns, 0);
  EXPECT_EQ(p.frozen_columns, 0);
  // K_theta on its lower bound (the summary's at_bound: within 1e-6).
  const auto& specs = frozen.final_parameters.specs();
  for (size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].name != "k_theta") continue;
    EXPECT_NEAR(specs[i].lower, 768.0, 768.0 * 1e-12);  // N/mm, the thesis's unit
    EXPECT_TRUE(frozen.at_bound[i]);
    EXPECT_NEAR(specs[i].value, 768.0, 768.0 * 1e-6);
  }
  // The constrained minimum, to the window's tolerance (1e-4 of the cost
  // over three steps; 1e-3 leaves room for where on its flat bottom each
  // fit stopped; measured 7e-10 mm^2 apart under session 37's one-way law
  // at the lip, 6.1e-6 under the laws of sessions 35 and 36), and never
  // above the projected steps' end.
  EXPECT_LT(std::abs(f.cost - reference.final_cost), 1e-3 * reference.final_cost);
  EXPECT_LE(f.cost, p.cost);
}

TEST_F(FitBoundActiveSetTest, EndsOnTheBoundAtTheConstrainedMinimum) {
  const FitSummary& frozen = *summary_;
  const FitSummary free = FitSpecimen(*prepared_, BoundedOptions(false));
  CheckTheConstrainedMinimum(frozen, free, HeldOnTheBound(BoundedOptions(false)), "");
  EXPECT_TRUE(frozen.options.freeze_bound_columns);
  EXPECT_FALSE(free.options.freeze_bound_columns);
}

// The same with the iDisps projected out (FitOptions::project_idisps): Ceres
// then sees the tissue unknowns alone, and the active set's bounds must be
// theirs (a column index or bound taken from the full unknowns would freeze
// the wrong column or none). The reference is K_theta held on the bound,
// projected as well.
TEST_F(FitBoundActiveSetTest, WithTheIdispsProjectedToo) {
  FitOptions frozen_options = BoundedOptions(true), free_options = BoundedOptions(false);
  frozen_options.project_idisps = free_options.project_idisps = true;
  const FitSummary frozen = FitSpecimen(*prepared_, frozen_options);
  const FitSummary free = FitSpecimen(*prepared_, free_options);
  CheckTheConstrainedMinimum(frozen, free, HeldOnTheBound(free_options), "projected iDisps, ");
  EXPECT_TRUE(frozen.project_idisps);
}

// A start cut short (1 iteration) ends above the noise floor (measured:
// 1.28 x at h = 10 ms, 1.30 x at 20 ms): with the ratio at 1 the fit draws extra starts, each also cut
// short, up to extra_starts (2), and reports them. (At the default ratio,
// 1.2, the fits at the noise of FitTest draw none.)
class FitExtraStartsTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.max_iterations = 1;
    o.restarts = 0;
    o.extra_start_noise_ratio = 1.0;
    o.profile_points = 0;
    o.compute_covariance = false;
    FitTwin("fit_extra_starts_test", o);
  }
};

TEST_F(FitExtraStartsTest, ExtraStartsWhileAboveTheNoise) {
  ASSERT_TRUE(summary_->IsSolutionUsable()) << summary_->message;
  const double rmse = std::sqrt(2.0 * summary_->final_cost / summary_->fit_residuals);  // mm
  EXPECT_GT(units::MmToM(rmse), summary_->noise_floor);
  EXPECT_EQ(summary_->extra_starts, FitOptions{}.extra_starts);
  EXPECT_EQ(summary_->starts.size(), 1u + FitOptions{}.extra_starts);
  // The extra starts are drawn (seeded) around the initial set: not the
  // first start again.
  EXPECT_NE(summary_->starts[1].unknowns, summary_->starts[0].unknowns);
}

// The validation check. The ramp was recorded on a stiffer specimen
// (K_theta 900 N/mm against the sine's 600): the sine's fit reaches its
// noise, the ramp stays far above its own (measured, session 7: RMSE /
// noise floor 0.98 for the sine, 8.5 for the ramp), so the fit's local
// intervals bound nothing and the report calls every free parameter
// undetermined, saying why.
class FitValidationCheckTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.profile_points = 0;
    FitTwin("fit_validation_check_test", o, 900.0);
  }
};

TEST_F(FitValidationCheckTest, AValidationFarAboveItsNoiseLeavesNothingDetermined) {
  ASSERT_TRUE(summary_->IsSolutionUsable()) << summary_->message;
  ASSERT_EQ(summary_->trials.size(), 2u);
  // The sine is fitted to its noise (as FitTest's), the ramp is not.
  EXPECT_LT(summary_->trials[0].rmse, 1.10 * noise_) << summary_->trials[0].rmse;
  EXPECT_LT(summary_->fit_noise_ratio, 1.10 * 1.15);
  EXPECT_GT(summary_->validation_noise_ratio,
            FitOptions{}.validation_noise_ratio * std::max(1.0, summary_->fit_noise_ratio));
  std::printf("RMSE / noise floor: fit %.3f, validation %.3f\n", summary_->fit_noise_ratio,
              summary_->validation_noise_ratio);
  EXPECT_FALSE(summary_->validation_consistent);
  EXPECT_TRUE(summary_->held_out_trials);
  EXPECT_EQ(summary_->validation_ratio_limit, FitOptions{}.validation_noise_ratio);
  // Every free parameter is undetermined, each with "validation" among its
  // reasons; the local intervals are still reported.
  ASSERT_TRUE(summary_->covariance_ok) << summary_->covariance_message;
  const auto& specs = summary_->final_parameters.specs();
  const auto& free = summary_->final_parameters.free_indices();
  ASSERT_EQ(summary_->undetermined.size(), free.size());
  ASSERT_EQ(summary_->undetermined_reason.size(), free.size());
  for (size_t k = 0; k < free.size(); ++k) {
    EXPECT_EQ(summary_->undetermined[k], specs[free[k]].name);
    EXPECT_NE(summary_->undetermined_reason[k].find("validation"), std::string::npos)
        << summary_->undetermined_reason[k];
    EXPECT_GT(summary_->standard_error[k], 0.0);
  }
}

// The twin's sine and ramp fitted together (FitOptions::
// fit_validation_trials): one least squares, each trial with its own iDisp,
// nothing held out.
class FitJointTest : public TwinFitTest {
 protected:
  static void SetUpTestSuite() {
    FitOptions o = TwinFitOptions();
    o.fit_validation_trials = true;
    FitTwin("fit_joint_test", o);
  }
};

TEST_F(FitJointTest, FitsTheRampTooWithItsOwnIdisp) {
  ASSERT_TRUE(summary_->IsSolutionUsable()) << summary_->message;
  CheckRunStatistics(summary_);
  ASSERT_EQ(summary_->trials.size(), 2u);
  // Both trials are fitted (role "fit") and both reach the noise: the
  // truth, which made both, is a minimum of the joint cost at the noise.
  for (const TrialFit& t : summary_->trials) EXPECT_EQ(t.role, "fit") << t.trial;
  EXPECT_LT(summary_->trials[0].rmse, 1.10 * noise_) << summary_->trials[0].rmse;
  EXPECT_LT(summary_->trials[1].rmse, 1.25 * noise_) << summary_->trials[1].rmse;
  // The residuals are the sine's and the ramp's samples together.
  EXPECT_EQ(summary_->fit_residuals, summary_->trials[0].samples + summary_->trials[1].samples);
  // One iDisp per trial, the ramp's free like the sine's.
  bool ramp_idisp = false;
  for (int i : summary_->final_parameters.free_indices())
    ramp_idisp |= summary_->final_parameters.specs()[i].name == "initial_displacement:twin-ramp";
  EXPECT_TRUE(ramp_idisp);
  ASSERT_EQ(summary_->final_parameters.Idisp().size(), 2u);
  // Nothing was held out: the validation check does not apply, and the
  // report says so.
  EXPECT_FALSE(summary_->held_out_trials);
  EXPECT_TRUE(std::isnan(summary_->validation_noise_ratio));
  EXPECT_TRUE(summary_->validation_consistent);
  const std::string json = FitSummaryToJson("twin", *summary_).Dump();
  EXPECT_NE(json.find("\"held_out_trials\": false"), std::string::npos);
  EXPECT_NE(json.find("no validation trial was held out"), std::string::npos);
}

TEST(FitFrozenTest, EveryParameterFrozenEndsAtTheStartWithItsWallTimeAndSimulations) {
  // With nothing free the fit only evaluates its start: converged, the
  // initial cost as the final one, and the time that took (every return of
  // FitSpecimen stamps it; before session 18 this one reported 0 s) and the
  // simulations: the start's sine and its validation ramp, 2 (before
  // session 19: 0).
  const fs::path root = fs::temp_directory_path() / ("tessera_frozen." + std::to_string(::getpid()));
  double noise = 0.0;
  std::unique_ptr<PreparedSpecimen> twin(MakeTwin(root, &noise));
  ASSERT_NE(twin, nullptr);
  FitOptions o = TwinFitOptions();
  o.frozen.insert(o.frozen.end(), {"k_theta", "t_z", "damping_ratio", "initial_displacement"});
  const FitSummary fit = FitSpecimen(*twin, o);
  fs::remove_all(root);
  EXPECT_EQ(fit.termination, FitTermination::kConverged);
  EXPECT_NE(fit.message.find("every parameter is frozen"), std::string::npos) << fit.message;
  EXPECT_EQ(fit.final_cost, fit.initial_cost);
  EXPECT_GT(fit.initial_cost, 0.0);
  EXPECT_GT(fit.wall_time, 0.0);
  EXPECT_EQ(fit.simulations, 2);
}

TEST(FitNoUsableStartTest, StartsThatCannotBeSimulatedHaveNoCostNotALowOne) {
  // Every simulation fails: the vises hold the horns with 1 mN and no
  // damper (grip_slip, which alignment does not use), so every trial's
  // block runs away at its first load, an unstable status, as an unstable
  // model's would fail. (Until session 24 a negative rest duration did it,
  // which the options' check now refuses before any simulation.)
  // Every cost is then unknown (NaN), where the fit used to report an
  // initial cost of 0 (the unset residuals summed) and each start Ceres's
  // initial cost of -1 (what it reports when the first evaluation fails),
  // which counted as near-optimal.
  const fs::path root = fs::temp_directory_path() / ("tessera_unusable." + std::to_string(::getpid()));
  double noise = 0.0;
  std::unique_ptr<PreparedSpecimen> twin(MakeTwin(root, &noise));
  ASSERT_NE(twin, nullptr);
  FitOptions o = TwinFitOptions();
  o.multistart = 2;
  o.rig.effects = EffectSet::FromEntries({EffectEntry{"grip_slip", {{"slip_force", 1e-3}, {"slip_damping", 0.0}}}});
  const FitSummary fit = FitSpecimen(*twin, o);
  FitOptions projected = o;
  projected.project_idisps = true;
  const FitSummary projected_fit = FitSpecimen(*twin, projected);
  fs::remove_all(root);
  EXPECT_FALSE(fit.IsSolutionUsable());
  EXPECT_NE(fit.message.find("no start gave a usable solution"), std::string::npos) << fit.message;
  EXPECT_TRUE(std::isnan(fit.initial_cost)) << fit.initial_cost;
  EXPECT_TRUE(std::isnan(fit.final_cost)) << fit.final_cost;
  ASSERT_EQ(fit.starts.size(), 2u);
  for (const StartResult& r : fit.starts) {
    EXPECT_FALSE(r.usable);
    EXPECT_TRUE(std::isnan(r.cost)) << r.cost;
  }
  EXPECT_EQ(fit.near_optimal_starts, 0);
  // The start set's sine and ramp (2), then each start's first evaluation,
  // which Ceres asks with the Jacobian: the point and its four probes
  // (K_theta, T_z, DR, iDisp), one sine each (2 x 5). No probe is
  // simulated again (a failed point has no difference to retry).
  EXPECT_EQ(fit.simulations, 12);
  // With the iDisps projected out, three probes (no iDisp column): 2 + 2 x 4.
  EXPECT_FALSE(projected_fit.IsSolutionUsable());
  EXPECT_EQ(projected_fit.simulations, 10);
}

TEST(FitOptionsTest, RejectsBadOptions) {
  FitOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  // The rig's options (RigOptions::IsValid), the bounds and the frozen names.
  o.rig.rest_duration = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("rig: rest_duration"), std::string::npos) << error;
  o = FitOptions();
  o.bounds.damping_ratio_min = 5.0;  // above damping_ratio_max (2 s)
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("damping_ratio_min <= damping_ratio_max"), std::string::npos) << error;
  o = FitOptions();
  o.bounds.stiffness_factor_below = 0.5;
  EXPECT_FALSE(o.IsValid(&error));
  o = FitOptions();
  o.frozen = {"k_theta", "initial_displacement:sine", "k_thetta"};
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("'k_thetta'"), std::string::npos) << error;
  o.frozen.pop_back();
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o = FitOptions();
  o.function_tolerance = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  o = FitOptions();
  o.multistart = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("multistart"), std::string::npos);
  o = FitOptions();
  o.restarts = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("restarts"), std::string::npos);
  o = FitOptions();
  o.confirming_starts = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("confirming_starts"), std::string::npos);
  o = FitOptions();
  o.linearity_factor = 0.5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("linearity_factor"), std::string::npos);
  o.linearity_factor = 0.0;  // off
  EXPECT_TRUE(o.IsValid(&error));
  o = FitOptions();
  o.offset_pass_iterations = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("offset_pass_iterations"), std::string::npos);
  o = FitOptions();
  o.coarse_step_factor = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("coarse_step_factor"), std::string::npos);
  o = FitOptions();
  o.extra_starts = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("extra_starts"), std::string::npos);
  o = FitOptions();
  o.extra_start_noise_ratio = 0.9;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("extra_start_noise_ratio"), std::string::npos);
  o = FitOptions();
  o.validation_noise_ratio = 0.9;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("validation_noise_ratio"), std::string::npos);
  o = FitOptions();
  o.covariance_step = -0.1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("covariance_step"), std::string::npos);
  o.covariance_step = 0.0;  // the fit's own Jacobian
  EXPECT_TRUE(o.IsValid(&error));
  o.project_idisps = true;  // that Jacobian has no iDisp column then
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("project_idisps"), std::string::npos);
  o.compute_covariance = false;
  EXPECT_TRUE(o.IsValid(&error));
  o = FitOptions();
  o.jacobian = "tangent";
  o.rig.effects.viscoelastic_relaxation = ViscoelasticRelaxation{0.3, 2.0};
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("viscoelastic_relaxation"), std::string::npos);
  o.jacobian = "finite_differences";  // the effect has no tangents, differences do
  EXPECT_TRUE(o.IsValid(&error));
  o = FitOptions();
  o.jacobian = "tangent";
  o.rig.contact_friction_disk = true;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("contact_friction_disk"), std::string::npos);
  o.jacobian = "secant";
  EXPECT_TRUE(o.IsValid(&error));
  o = FitOptions();
  o.line_search_gradient = "exact";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("line_search_gradient"), std::string::npos);
  o = FitOptions();
  o.line_search_interpolation = "spline";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("line_search_interpolation"), std::string::npos);
  o.line_search_interpolation = "quadratic";
  EXPECT_TRUE(o.IsValid(&error));
  o.multistart_from = "elsewhere";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("multistart_from"), std::string::npos);
  o = FitOptions();
  o.tangent_handover_ratio = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("tangent_handover_ratio"), std::string::npos);
  o.tangent_handover_ratio = 0.0;  // off: the tangent pass to its convergence
  EXPECT_TRUE(o.IsValid(&error));
  o = FitOptions();
  o.jacobian = "broyden";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("jacobian"), std::string::npos);
  o.jacobian = "secant";
  EXPECT_TRUE(o.IsValid(&error));
  o.secant_columns = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("secant_columns"), std::string::npos);
}

// FitSpecimen from a parameter-set file: each fit trial starts at the
// file's iDisp for it (a set file's per-trial value, as calibrate's
// optimized_set.yaml writes them), the overload by name at the set's own;
// a file value outside the bounds (+-2 mm) is bad input.
TEST(FitFromAFileTest, EachFitTrialStartsAtTheFilesIdisp) {
  const fs::path root = fs::temp_directory_path() / ("tessera_fit_from_file." + std::to_string(::getpid()));
  double noise = 0.0;
  std::unique_ptr<PreparedSpecimen> prepared(MakeTwin(root, &noise));
  ASSERT_NE(prepared, nullptr);
  FitOptions o = TwinFitOptions();
  o.start_set = "optimized";
  o.max_iterations = 1;
  o.multistart = 1;
  o.extra_starts = 0;
  o.compute_covariance = false;
  o.profile_points = 0;
  ParameterSetFile start;
  start.source_file = "optimized";
  start.set = SelectParameterSet(prepared->description, "optimized");
  start.trial_initial_displacement["twin-sine"] = 0.3e-3;
  const FitSummary from_file = FitSpecimen(*prepared, o, start);
  EXPECT_DOUBLE_EQ(from_file.initial.Idisp()[0], 0.3e-3);
  const FitSummary by_name = FitSpecimen(*prepared, o);
  EXPECT_DOUBLE_EQ(by_name.initial.Idisp()[0], start.set.initial_displacement);  // 0.05 mm
  // 0.25 mm of offset in the start shows in the start's sine RMSE.
  ASSERT_FALSE(from_file.initial_trials.empty());
  EXPECT_GT(from_file.initial_trials[0].rmse, 0.1e-3);
  EXPECT_LT(by_name.initial_trials[0].rmse, 1.5 * noise);
  start.trial_initial_displacement["twin-sine"] = 5e-3;
  EXPECT_THROW(FitSpecimen(*prepared, o, start), std::invalid_argument);
  fs::remove_all(root);
}

}  // namespace
}  // namespace tessera
