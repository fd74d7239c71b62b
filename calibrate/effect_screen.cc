#include "calibrate/effect_screen.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include <Eigen/Dense>

#include "calibrate/fit.h"
#include "calibrate/fit_report.h"
#include "calibrate/noise_floor.h"
#include "calibrate/parallel_for.h"
#include "calibrate/point_evaluation.h"
#include "calibrate/specimen_objective.h"
#include "engine/units.h"
#include "io/simulation_export.h"

namespace tessera {
namespace {

// A candidate whose change d has an RMS below this fraction of the scored
// trials' noise floor (or below 1e-10 m without a floor) changes nothing
// that data could show: grips far above the load change a curve by about
// 1e-12 m (1 kN on the CI twin: the grips' bounded rows against the vises'
// joints), a two-thousandth of this threshold on data with 0.002 mm noise.
constexpr double kNoChangeNoiseFraction = 1e-3;
constexpr double kNoChangeRms = 1e-10;  // m

// One model's objectives: its fit trials and, when the specimen has any with
// data, its validation trials.
struct Model {
  std::unique_ptr<SpecimenObjective> fit, validate;
  long simulations() const {
    return fit->simulations() + (validate ? validate->simulations() : 0);
  }
};

// The trials of `description` with data and role `role` ("": all).
std::vector<const TrialDescription*> TrialsWithData(const SpecimenDescription& description,
                                                    const std::string& role) {
  std::vector<const TrialDescription*> out;
  for (const TrialDescription& t : description.trials)
    if (t.data && (role.empty() || t.role == role)) out.push_back(&t);
  return out;
}

Model MakeModel(const PreparedSpecimen& specimen, const RigOptions& rig) {
  Model m;
  m.fit = std::make_unique<SpecimenObjective>(specimen, "fit", rig);
  if (!TrialsWithData(specimen.description, "validate").empty())
    m.validate = std::make_unique<SpecimenObjective>(specimen, "validate", rig);
  return m;
}

double RootMeanSquare(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return r.empty() ? NAN : std::sqrt(s / r.size());
}

// Simulates model m at p: the fit trials (their residuals in mm into
// *fit_residuals, their evaluations into *fit_evaluations) and the
// validation trials, each at its iDisp in validation_idisp (m).
ScreenedPoint SimulatePoint(const Model& m, const ParameterVector& p,
                            const std::vector<double>& validation_idisp,
                            std::vector<double>* fit_residuals,
                            std::vector<TrialEvaluation>* fit_evaluations,
                            std::vector<TrialEvaluation>* validation_evaluations) {
  ScreenedPoint pt;
  pt.ok = true;
  auto add = [&pt, &p](const SpecimenObjective& o, const std::vector<double>& idisp, double* rmse,
                   std::vector<double>* residuals, std::vector<TrialEvaluation>* evaluations) {
    std::vector<double> r(o.num_residuals());
    std::vector<TrialEvaluation> ev;
    const bool ok = o.Evaluate(p.Tissue(), idisp, r.data(), &ev);
    for (const TrialEvaluation& e : ev) {
      pt.trials.push_back(e.trial);
      pt.trial_rmse.push_back(e.ok ? e.errors.rmse : NAN);
      if (!e.ok && pt.message.empty()) pt.message = e.trial + ": " + e.message;
    }
    *rmse = ok ? units::MmToM(RootMeanSquare(r)) : NAN;
    pt.ok = pt.ok && ok;
    if (residuals) *residuals = std::move(r);
    if (evaluations) *evaluations = std::move(ev);
  };
  add(*m.fit, p.Idisp(), &pt.fit_rmse, fit_residuals, fit_evaluations);
  if (m.validate) add(*m.validate, validation_idisp, &pt.validation_rmse, nullptr, validation_evaluations);
  return pt;
}

// x minimising |b + A x|: A's columns scaled to unit norm (a zero column
// gets x = 0), then the minimum-norm least squares of the complete
// orthogonal decomposition with `threshold`. *rss: |b + A x|^2.
Eigen::VectorXd LeastSquaresStep(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                 double threshold, double* rss) {
  Eigen::VectorXd scale(A.cols());
  for (int j = 0; j < A.cols(); ++j) {
    const double n = A.col(j).norm();
    scale(j) = n > 0.0 ? 1.0 / n : 0.0;
  }
  const Eigen::MatrixXd As = A * scale.asDiagonal();
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  cod.setThreshold(threshold);
  cod.compute(As);
  const Eigen::VectorXd x = scale.asDiagonal() * cod.solve(-b);
  *rss = (b + A * x).squaredNorm();
  return x;
}

// "name:key=value,..." of an entry as given (keys with units).
std::string CandidateLabel(const EffectEntry& e) {
  std::string s = e.name;
  char sep = ':';
  for (const auto& [k, v] : e.parameters) {
    char value[32];
    std::snprintf(value, sizeof(value), "%g", v);
    s += sep + EffectSet::ParameterKey(e.name, k) + "=" + value;
    sep = ',';
  }
  return s;
}

JsonValue PointToJson(const ScreenedPoint& p) {
  JsonValue j = JsonValue::Object();
  j.Set("ok", p.ok);
  if (!p.message.empty()) j.Set("message", p.message);
  j.Set("fit_rmse_mm", units::MToMm(p.fit_rmse));
  j.Set("validation_rmse_mm", units::MToMm(p.validation_rmse));
  JsonValue trials = JsonValue::Array();
  for (size_t i = 0; i < p.trials.size(); ++i) {
    JsonValue t = JsonValue::Object();
    t.Set("trial", p.trials[i]);
    t.Set("rmse_mm", units::MToMm(p.trial_rmse[i]));
    trials.Append(t);
  }
  j.Set("trials", trials);
  return j;
}

// The pooled RMSEs of a fit's trials (TrialFit::samples weights).
ScreenedPoint PointOfFit(const FitSummary& f) {
  ScreenedPoint p;
  p.ok = true;
  double ss[2] = {0.0, 0.0};
  int count[2] = {0, 0};
  for (const TrialFit& t : f.trials) {
    p.trials.push_back(t.trial);
    p.trial_rmse.push_back(t.ok ? t.rmse : NAN);
    if (!t.ok) {
      p.ok = false;
      if (p.message.empty()) p.message = t.trial + ": " + t.message;
      continue;
    }
    const int k = t.role == "fit" ? 0 : 1;
    ss[k] += t.samples * t.rmse * t.rmse;
    count[k] += t.samples;
  }
  p.fit_rmse = p.ok && count[0] > 0 ? std::sqrt(ss[0] / count[0]) : NAN;
  p.validation_rmse = p.ok && count[1] > 0 ? std::sqrt(ss[1] / count[1]) : NAN;
  return p;
}

// A short fit of the model `rig` from `start` (EffectScreenOptions).
ScreenRefit Refit(const PreparedSpecimen& specimen, const ParameterSetFile& start,
                  const RigOptions& rig, const EffectScreenOptions& o) {
  ScreenRefit r;
  r.done = true;
  FitOptions f;
  f.start_set = start.source_file;
  f.frozen = o.frozen;
  f.bounds = o.bounds;
  f.rig = rig;
  f.jacobian = "finite_differences";
  f.finite_difference_step = o.finite_difference_step;
  f.max_iterations = o.refit_iterations;
  f.multistart = 1;
  f.extra_starts = 0;
  f.compute_covariance = false;
  f.profile_points = 0;
  f.linearity_factor = 0.0;
  f.threads = o.threads;
  try {
    const FitSummary s = FitSpecimen(specimen, f, start);
    r.termination = FitTerminationName(s.termination);
    r.message = s.message;
    r.simulations = s.simulations;
    r.iterations = s.iterations;
    if (s.IsSolutionUsable()) {
      r.end = PointOfFit(s);
      r.set = s.FittedSet(0);
    } else {
      r.end.message = s.message;
    }
  } catch (const std::exception& e) {
    r.termination = "failed";
    r.message = e.what();
    r.end.message = e.what();
  }
  return r;
}

JsonValue RefitToJson(const ScreenRefit& r) {
  JsonValue j = JsonValue::Object();
  j.Set("done", r.done);
  if (!r.done) return j;
  j.Set("termination", r.termination);
  j.Set("message", r.message);
  j.Set("iterations", r.iterations);
  j.Set("simulations", static_cast<double>(r.simulations));
  j.Set("end", PointToJson(r.end));
  if (r.end.ok) j.Set("parameters", ParameterSetToJson(r.set));
  return j;
}

}  // namespace

std::vector<EffectEntry> DefaultEffectCandidates() {
  std::vector<EffectEntry> c;
  for (double tau : {0.02, 0.1, 0.45})
    c.push_back({"tester_control_error", {{"time_constant", tau}, {"dead_time", 0.0}}});
  for (double tau : {0.5, 2.0, 10.0})
    c.push_back({"viscoelastic_relaxation", {{"stiffness_ratio", 0.3}, {"relaxation_time", tau}}});
  for (double force : {5.0, 10.0, 20.0}) c.push_back({"grip_slip", {{"slip_force", force}}});
  return c;
}

std::vector<EffectEntry> DefaultEffectCandidates(const EffectSet& base) {
  std::vector<EffectEntry> out;
  const std::vector<EffectEntry> have = base.ToEntries();
  for (const EffectEntry& c : DefaultEffectCandidates()) {
    bool clash = false;
    for (const EffectEntry& e : have) clash = clash || e.name == c.name;
    if (!clash) out.push_back(c);
  }
  return out;
}

bool EffectScreenOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  std::string rig_error;
  if (!rig.IsValid(&rig_error)) return fail("rig: " + rig_error);
  if (candidates.empty()) return fail("no candidate effect");
  if (!(finite_difference_step > 0 && std::isfinite(finite_difference_step)))
    return fail("finite_difference_step must be > 0");
  if (!(rank_threshold > 0 && rank_threshold < 1)) return fail("rank_threshold must be in (0, 1)");
  if (!(min_shrink >= 0 && min_shrink < 1)) return fail("min_shrink must be in [0, 1)");
  if (refits < 0) return fail("refits must be >= 0");
  if (!(validation_noise_ratio >= 1)) return fail("validation_noise_ratio must be >= 1");
  if (refit_iterations < 1) return fail("refit_iterations must be >= 1");
  if (score_trials != "fit" && score_trials != "all")
    return fail("score_trials must be fit or all, got '" + score_trials + "'");
  if (threads < 1) return fail("threads must be >= 1");
  return true;
}

namespace {

// Each candidate's model: the base's effects and the candidate.
// @throws std::invalid_argument for a candidate the base model has, or one
// the catalogue rejects.
std::vector<RigOptions> CandidateRigs(const EffectScreenOptions& o) {
  std::vector<RigOptions> rigs;
  for (const EffectEntry& c : o.candidates) {
    std::vector<EffectEntry> entries = o.rig.effects.ToEntries();
    for (const EffectEntry& e : entries)
      if (e.name == c.name)
        throw std::invalid_argument("ScreenEffects: candidate " + CandidateLabel(c) +
                                    ": the base model already has " + e.name);
    entries.push_back(c);
    RigOptions r = o.rig;
    r.effects = EffectSet::FromEntries(entries);
    rigs.push_back(r);
  }
  return rigs;
}

// The unknowns over `trials` at `set`, each trial at its iDisp there
// (ParameterSetFile::InitialDisplacement). @throws std::invalid_argument
// for a value outside the bounds.
ParameterVector StartVector(const ParameterSetFile& set, const std::vector<const TrialDescription*>& trials,
                            const EffectScreenOptions& o) {
  std::vector<std::string> names;
  for (const TrialDescription* t : trials) names.push_back(t->name);
  ParameterVector p(set.set, names, o.frozen, o.bounds);
  for (const TrialDescription* t : trials)
    p.SetValue("initial_displacement:" + t->name, units::MToMm(set.InitialDisplacement(*t)));
  return p;
}

// The noise in the residuals of `objective`'s trials (their evaluations
// `ev`, one per trial), pooled over their samples (calibrate/noise_floor.h);
// NAN when no trial has an estimate.
double PooledNoiseFloor(const SpecimenObjective& objective, const std::vector<TrialEvaluation>& ev) {
  std::vector<int> samples;
  std::vector<double> floors;
  for (size_t i = 0; i < ev.size(); ++i) {
    const ErrorMeasures& e = ev[i].errors;
    samples.push_back(static_cast<int>(e.simulated.size()));
    floors.push_back(EstimateNoiseFloor(e.simulated.data(), e.measured.data(), samples.back(),
                                        objective.trials()[i].measured.trial.summary.filter));
  }
  return PoolNoiseFloors(samples, floors);
}

// *J (residuals x free unknowns, mm per unit of u) of `objective` at p's
// free unknowns, whose residuals are r0, by differences of step h: forward,
// backward where that would leave the upper bound (as the fit's, calibrate/
// fit.cc; the bounds span a factor 3000 or 4 mm about the start, so the
// backward step stays inside); a probe whose simulation failed is taken
// again from the other side where that is inside. False, with *error, when
// a probe failed.
bool ForwardJacobian(const SpecimenObjective& objective, const ParameterVector& p,
                     const std::vector<double>& r0, double h, int threads, Eigen::MatrixXd* J,
                     std::string* error) {
  const std::vector<double> u0 = p.FreeUnknowns();
  const std::vector<double> lower = p.LowerUnknowns(), upper = p.UpperUnknowns();
  const int n = static_cast<int>(u0.size()), m = static_cast<int>(r0.size());
  std::vector<double> step(n);
  std::vector<std::vector<double>> points(1 + n, u0);
  for (int k = 0; k < n; ++k) {
    step[k] = u0[k] + h <= upper[k] ? h : -h;
    points[1 + k][k] += step[k];
  }
  std::vector<std::vector<double>> residuals(1 + n);
  residuals[0] = r0;
  std::vector<char> ok;
  EvaluateAtPoints(objective, p, points, 0, true, threads, &residuals, &ok);
  std::vector<int> retry;
  for (int k = 0; k < n; ++k)
    if (!ok[1 + k] && u0[k] - step[k] >= lower[k] && u0[k] - step[k] <= upper[k]) retry.push_back(k);
  if (!retry.empty()) {
    std::vector<std::vector<double>> again(1 + retry.size(), u0), r_again(1 + retry.size());
    r_again[0] = r0;
    for (size_t j = 0; j < retry.size(); ++j) {
      step[retry[j]] = -step[retry[j]];
      again[1 + j][retry[j]] += step[retry[j]];
    }
    std::vector<char> ok_again;
    EvaluateAtPoints(objective, p, again, 0, true, threads, &r_again, &ok_again);
    for (size_t j = 0; j < retry.size(); ++j) {
      ok[1 + retry[j]] = ok_again[1 + j];
      residuals[1 + retry[j]] = r_again[1 + j];
    }
  }
  J->resize(m, n);
  for (int k = 0; k < n; ++k) {
    if (!ok[1 + k]) {
      const bool retried = std::find(retry.begin(), retry.end(), k) != retry.end();
      *error = "the Jacobian's probe of " + p.specs()[p.free_indices()[k]].name + " failed" +
               (retried ? " on both sides" : "");
      return false;
    }
    for (int i = 0; i < m; ++i) (*J)(i, k) = (residuals[1 + k][i] - r0[i]) / step[k];
  }
  return true;
}

}  // namespace

void CheckEffectScreenInputs(const SpecimenDescription& description, const ParameterSetFile& set,
                             const EffectScreenOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("ScreenEffects: " + error);
  CandidateRigs(o);
  const auto fit = TrialsWithData(description, "fit");
  if (fit.empty())
    throw std::invalid_argument(description.source_file +
                                ": no trial with role 'fit' has measured data to diagnose");
  try {
    StartVector(set, TrialsWithData(description, o.score_trials == "all" ? "" : "fit"), o);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(set.source_file + ": " + e.what());
  }
}

EffectScreenSummary ScreenEffects(const PreparedSpecimen& specimen, const ParameterSetFile& set,
                                  const EffectScreenOptions& o) {
  const auto started = std::chrono::steady_clock::now();
  CheckEffectScreenInputs(specimen.description, set, o);
  EffectScreenSummary out;
  out.specimen = specimen.description.name;
  out.parameter_source = set.source_file;
  out.score_trials = o.score_trials;
  const std::vector<RigOptions> rigs = CandidateRigs(o);
  std::atomic<long> simulations{0};
  std::unique_ptr<Model> base_model;
  std::unique_ptr<SpecimenObjective> all_trials;
  auto finish = [&]() {
    out.simulations += simulations.load() + (base_model ? base_model->simulations() : 0) +
                       (all_trials ? all_trials->simulations() : 0);
    out.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  };
  // The inputs are checked: what can still throw here is the alignment, a
  // failed run.
  try {
    base_model = std::make_unique<Model>(MakeModel(specimen, o.rig));
    if (o.score_trials == "all") all_trials = std::make_unique<SpecimenObjective>(specimen, "", o.rig);
  } catch (const std::invalid_argument& e) {
    out.message = std::string("the base model: ") + e.what();
    finish();
    return out;
  }
  const Model& base = *base_model;
  // The start: the set, each fit trial with its own iDisp.
  ParameterSetFile start = set;
  for (const ObjectiveTrial& t : base.fit->trials())
    start.trial_initial_displacement[t.description->name] = set.InitialDisplacement(*t.description);
  const ParameterVector p_fit = StartVector(set, TrialsWithData(specimen.description, "fit"), o);
  std::vector<double> validation_idisp;
  if (base.validate)
    for (const ObjectiveTrial& t : base.validate->trials())
      validation_idisp.push_back(set.InitialDisplacement(*t.description));

  // The base model at the set, each trial at the set's iDisp for it.
  std::vector<double> r_fit;
  std::vector<TrialEvaluation> fit_evaluations;
  std::vector<TrialEvaluation> validation_evaluations;
  out.base = SimulatePoint(base, p_fit, validation_idisp, &r_fit, &fit_evaluations, &validation_evaluations);
  if (!out.base.ok) {
    out.message = "the base model failed at the given set: " + out.base.message;
    finish();
    return out;
  }
  // The scored trials: the fit trials, or every trial with data (each with
  // its own iDisp unknown; a validation trial's start as the fit runs it).
  const bool score_all = o.score_trials == "all";
  const SpecimenObjective& scored = score_all ? *all_trials : *base.fit;
  const ParameterVector p0 = score_all ? StartVector(set, TrialsWithData(specimen.description, ""), o) : p_fit;
  const int n = p0.num_free();
  out.free_unknowns = n;
  std::vector<double> r0 = r_fit;
  std::vector<TrialEvaluation> scored_evaluations = fit_evaluations;
  if (score_all) {
    r0.assign(scored.num_residuals(), 0.0);
    if (!scored.Evaluate(p0.Tissue(), p0.Idisp(), r0.data(), &scored_evaluations)) {
      out.message = "the base model failed at the given set on the scored trials";
      for (const TrialEvaluation& e : scored_evaluations)
        if (!e.ok) out.message += ": " + e.trial + ": " + e.message;
      finish();
      return out;
    }
  }
  out.noise_floor = PooledNoiseFloor(scored, scored_evaluations);
  if (base.validate) out.validation_noise_floor = PooledNoiseFloor(*base.validate, validation_evaluations);

  const int m = static_cast<int>(r0.size());
  Eigen::MatrixXd J;
  if (!ForwardJacobian(scored, p0, r0, o.finite_difference_step, o.threads, &J, &out.message)) {
    finish();
    return out;
  }
  const Eigen::Map<const Eigen::VectorXd> b(r0.data(), m);
  double rss = 0.0;
  LeastSquaresStep(J, b, o.rank_threshold, &rss);
  out.predicted_base_rmse = units::MmToM(std::sqrt(rss / m));

  // Stage 1, the scores: each candidate's change d at u0, in parallel.
  out.candidates.resize(o.candidates.size());
  ParallelFor(static_cast<int>(o.candidates.size()), o.threads, [&](int c) {
    EffectCandidateResult& res = out.candidates[c];
    res.candidate = o.candidates[c];
    try {
      const SpecimenObjective model(specimen, score_all ? "" : "fit", rigs[c]);
      std::vector<double> rc(m);
      std::vector<TrialEvaluation> ev;
      const bool ok = model.Evaluate(p0.Tissue(), p0.Idisp(), rc.data(), &ev);
      simulations += model.simulations();
      if (!ok) {
        res.verdict = "failed";
        res.message = "at the given set:";
        for (const TrialEvaluation& e : ev)
          if (!e.ok) res.message += " " + e.trial + ": " + e.message;
        return;
      }
      Eigen::VectorXd d(m);
      for (int i = 0; i < m; ++i) d(i) = rc[i] - r0[i];
      res.change_rms = units::MmToM(d.norm() / std::sqrt(m));
      if (!std::isfinite(res.change_rms)) {
        res.verdict = "failed";
        res.message = "non-finite residuals with the candidate";
        return;
      }
      const double no_change = std::isfinite(out.noise_floor)
                                   ? std::max(kNoChangeRms, kNoChangeNoiseFraction * out.noise_floor)
                                   : kNoChangeRms;
      if (res.change_rms < no_change) {
        res.verdict = "no change";
        res.message = "the candidate does not change these trials' curves";
        return;
      }
      Eigen::MatrixXd A(m, n + 1);
      A << J, d;
      double rss_free = 0.0, rss_one = 0.0;
      const Eigen::VectorXd x = LeastSquaresStep(A, b, o.rank_threshold, &rss_free);
      res.amplitude = x(n);
      // Its standard error: a = -p^T b with p the pseudo-inverse's last row,
      // |p| = 1 / |d_perp| (d_perp: the part of d that J's columns cannot
      // make), so sd(a) = sqrt(rho s^2) / |d_perp|, s^2 the free fit's
      // residual variance (m - n - 1 degrees of freedom) and rho their
      // autocorrelation factor (the preprocessing filter correlates them).
      double rss_perp = 0.0;
      LeastSquaresStep(J, d, o.rank_threshold, &rss_perp);
      const Eigen::VectorXd free_residuals = b + A * x;
      if (m > n + 1 && rss_perp > 0.0)
        res.amplitude_standard_error =
            std::sqrt(model.AutocorrelationFactor(free_residuals.data()) * rss_free / (m - n - 1) / rss_perp);
      res.predicted_free_rmse = units::MmToM(std::sqrt(rss_free / m));
      LeastSquaresStep(J, b + d, o.rank_threshold, &rss_one);
      res.predicted_rmse = units::MmToM(std::sqrt(rss_one / m));
      res.verdict = std::isfinite(res.predicted_rmse) ? "not refitted" : "failed";
      if (res.verdict == "failed") res.message = "non-finite score";
    } catch (const std::exception& e) {
      res.verdict = "failed";
      res.message = e.what();
    } catch (...) {
      res.verdict = "failed";
      res.message = "unknown exception";
    }
  });
  // Best scores first: the predicted fit RMSE with the candidate as given.
  std::vector<int> order(o.candidates.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  auto score = [&](int i) -> std::pair<int, double> {
    const EffectCandidateResult& c = out.candidates[i];
    if (c.verdict == "failed") return {2, 0.0};
    if (c.verdict == "no change") return {1, 0.0};
    return {0, c.predicted_rmse};
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return score(a) < score(b); });
  // A score that does not shrink the linearized base fit's RMSE by
  // min_shrink is not refitted.
  const double promising = (1.0 - o.min_shrink) * out.predicted_base_rmse;
  std::vector<int> to_refit;
  for (int i : order) {
    EffectCandidateResult& c = out.candidates[i];
    if (c.verdict != "not refitted") continue;
    if (!(c.predicted_rmse <= promising)) {
      c.verdict = "no gain";
      c.message = "scored: the linearized fit with it shrinks the RMSE by less than min_shrink";
    } else if (static_cast<int>(to_refit.size()) < o.refits) {
      to_refit.push_back(i);
    }
  }

  // Stage 2, the refits: the control, then the candidates that scored best.
  if (!to_refit.empty()) {
    out.control = Refit(specimen, start, o.rig, o);
    out.simulations += out.control.simulations;
  }
  for (int i : to_refit) {
    EffectCandidateResult& c = out.candidates[i];
    c.refit = Refit(specimen, start, rigs[i], o);
    out.simulations += c.refit.simulations;
    if (!c.refit.end.ok) {
      c.verdict = "failed";
      c.message = "refit: " + (c.refit.end.message.empty() ? c.refit.message : c.refit.end.message);
      continue;
    }
    if (!out.control.end.ok) {
      c.verdict = "no control";
      c.message = "refitted, but the control's refit failed: " + out.control.message;
      continue;
    }
    c.fit_shrink = 1.0 - c.refit.end.fit_rmse / out.control.end.fit_rmse;
    if (std::isfinite(out.control.end.validation_rmse))
      c.validation_shrink = 1.0 - c.refit.end.validation_rmse / out.control.end.validation_rmse;
    if (!(c.fit_shrink >= o.min_shrink)) {
      c.verdict = "no gain";
      c.message = "refitted: the fit trials' RMSE shrinks by less than min_shrink";
    } else if (!std::isfinite(c.validation_shrink) || c.validation_shrink >= o.min_shrink ||
               (c.validation_shrink > -o.min_shrink &&
                c.refit.end.validation_rmse <= o.validation_noise_ratio * out.validation_noise_floor)) {
      c.verdict = "explains";
    } else {
      c.verdict = "fit only";
      c.message = c.validation_shrink < -o.min_shrink
                      ? "the validation trials' RMSE grows by more than min_shrink"
                      : "the validation trials' RMSE shrinks by less than min_shrink and stays above "
                        "validation_noise_ratio x their noise floor";
    }
  }
  // The ranking: refitted by their refit's fit RMSE, then by score, failed last.
  auto rank = [&](int i) -> std::pair<int, double> {
    const EffectCandidateResult& c = out.candidates[i];
    if (c.verdict == "failed") return std::make_pair(3, 0.0);
    if (c.refit.done) return std::make_pair(0, c.refit.end.fit_rmse);
    if (c.verdict == "no change") return std::make_pair(2, 0.0);
    return std::make_pair(1, c.predicted_rmse);
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rank(a) < rank(b); });
  std::vector<EffectCandidateResult> ranked;
  for (int i : order) ranked.push_back(std::move(out.candidates[i]));
  out.candidates = std::move(ranked);
  out.ok = true;
  finish();
  return out;
}

JsonValue EffectScreenToJson(const EffectScreenSummary& s) {
  JsonValue j = JsonValue::Object();
  j.Set("specimen", s.specimen);
  j.Set("parameter_source", s.parameter_source);
  j.Set("ok", s.ok);
  if (!s.message.empty()) j.Set("message", s.message);
  j.Set("free_unknowns", s.free_unknowns);
  j.Set("simulations", static_cast<double>(s.simulations));
  j.Set("wall_time_s", s.wall_time);
  j.Set("score_trials", s.score_trials);
  j.Set("scored_noise_floor_mm", units::MToMm(s.noise_floor));
  j.Set("validation_noise_floor_mm", units::MToMm(s.validation_noise_floor));
  JsonValue base = PointToJson(s.base);
  base.Set("predicted_scored_rmse_mm", units::MToMm(s.predicted_base_rmse));
  j.Set("base", base);
  j.Set("control_refit", RefitToJson(s.control));
  JsonValue candidates = JsonValue::Array();
  int rank = 0;
  for (const EffectCandidateResult& c : s.candidates) {
    JsonValue e = JsonValue::Object();
    e.Set("rank", ++rank);
    e.Set("candidate", CandidateLabel(c.candidate));
    e.Set("effect", EffectSetToJson(EffectSet::FromEntries({c.candidate})));
    e.Set("verdict", c.verdict);
    if (!c.message.empty()) e.Set("message", c.message);
    e.Set("change_rms_mm", units::MToMm(c.change_rms));
    e.Set("amplitude", c.amplitude);
    e.Set("amplitude_standard_error", c.amplitude_standard_error);
    e.Set("predicted_free_scored_rmse_mm", units::MToMm(c.predicted_free_rmse));
    e.Set("predicted_scored_rmse_mm", units::MToMm(c.predicted_rmse));
    e.Set("refit", RefitToJson(c.refit));
    e.Set("fit_shrink", c.fit_shrink);
    e.Set("validation_shrink", c.validation_shrink);
    candidates.Append(e);
  }
  j.Set("candidates", candidates);
  return j;
}

std::string EffectScreenToMarkdown(const EffectScreenSummary& s) {
  auto mm = [](double v) {
    char b[32];
    if (!std::isfinite(v)) return std::string("-");
    std::snprintf(b, sizeof(b), "%.5f", units::MToMm(v));
    return std::string(b);
  };
  auto num = [](double v, const char* format) {
    char b[32];
    if (!std::isfinite(v)) return std::string("-");
    std::snprintf(b, sizeof(b), format, v);
    return std::string(b);
  };
  std::string t = "# Effect screen: " + s.specimen + " (parameters: " + s.parameter_source + ")\n\n";
  if (!s.ok) return t + "Failed: " + s.message + "\n";
  t += "Scored trials: " + s.score_trials + ", their noise floor " + mm(s.noise_floor) + " mm; " + std::to_string(s.simulations) +
       " simulations. Score: the linearized fit with the candidate in the model (amplitude: how much of " +
       "its change the data want, 1 as given, +- its standard error from the noise); refit: a short fit with it, validated on the trials it did " +
       "not see (calibrate/effect_screen.h).\n\n";
  t += "| rank | model | verdict | score: RMSE (mm) | amplitude | refit: fit RMSE (mm) | validation RMSE (mm) | fit shrink | validation shrink |\n";
  t += "|---|---|---|---|---|---|---|---|---|\n";
  t += "| - | base at the given set | | " + mm(s.predicted_base_rmse) + " (linearized) | | " +
       mm(s.base.fit_rmse) + " (as given) | " + mm(s.base.validation_rmse) + " (as given) | | |\n";
  if (s.control.done)
    t += "| - | base refitted (control) | " + s.control.termination + " | | | " + mm(s.control.end.fit_rmse) +
         " | " + mm(s.control.end.validation_rmse) + " | | |\n";
  int rank = 0;
  for (const EffectCandidateResult& c : s.candidates) {
    t += "| " + std::to_string(++rank) + " | " + CandidateLabel(c.candidate) + " | " + c.verdict + " | " +
         mm(c.predicted_rmse) + " | " + num(c.amplitude, "%.3g") +
         (std::isfinite(c.amplitude_standard_error) ? " +- " + num(c.amplitude_standard_error, "%.2g") : "") + " | " +
         (c.refit.done ? mm(c.refit.end.fit_rmse) : "-") + " | " +
         (c.refit.done ? mm(c.refit.end.validation_rmse) : "-") + " | " + num(c.fit_shrink, "%.3f") +
         " | " + num(c.validation_shrink, "%.3f") + " |\n";
  }
  return t;
}

}  // namespace tessera
