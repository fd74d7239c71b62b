#include "calibrate/fit.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include <ceres/ceres.h>

#include "calibrate/bound_active_set.h"
#include "calibrate/convergence_window.h"
#include "calibrate/covariance_floor.h"
#include "calibrate/idisp_projection.h"
#include "calibrate/linearity_check.h"
#include "calibrate/noise_floor.h"
#include "calibrate/parallel_for.h"
#include "calibrate/point_evaluation.h"
#include "calibrate/secant_update.h"

#include "engine/units.h"

namespace tessera {
namespace {

double HalfSumOfSquares(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return 0.5 * s;
}

// The specimen's residuals as one Ceres cost function of the free unknowns.
// Jacobian by forward differences, every (probe, trial) pair in parallel,
// a probe of one trial's iDisp simulating that trial only
// (EvaluateAtPoints); or (secant mode,
// FitOptions::jacobian) the last Jacobian updated by Broyden's rank-one
// secant formula along the step from its point,
//   J = J_prev + (r - r_prev - J_prev s) s^T / (s^T s),   s = u - u_prev,
// with `secant_columns` columns then recomputed by forward differences in
// cyclic order, so every column is refreshed each n / secant_columns
// updates (the secant Levenberg-Marquardt method of Madsen, Nielsen and
// Tingleff, "Methods for non-linear least squares problems", 2004, 3.4).
//
// Directional line-search gradients (FitOptions::line_search_gradient):
// Ceres's line search along a step d from x (the accepted point, whose
// Jacobian J_x is exact) uses only phi'(a) = g(x + a d) . d at its trial
// points u, so a trial point gets
//   J = J_x + (j_d - J_x e) e^T,   e = (u - x) / |u - x|,
//   j_d = (r(u + eps e) - r(u)) / eps   (one simulation),
// exact along the line (J e = j_d, to the finite difference's error), J_x
// across it. The point Ceres accepts is asked for again (its cost, then its
// Jacobian) and gets a full one.
// The last evaluation with a Jacobian is cached (a line search's trial point
// that Ceres accepts, the covariance at the optimum).
class SpecimenCost : public ceres::CostFunction {
 public:
  // projected_trials (one entry per trial, or empty: none): the trials
  // whose iDisp is projected out. `parameters` then hold those iDisps
  // frozen (TissueOnly), at the values the trials are simulated with, and
  // every point's residuals of those trials are those at their best iDisps
  // (calibrate/idisp_projection.h); a trial whose iDisp the user froze
  // keeps its residuals.
  SpecimenCost(const SpecimenObjective& objective, const ParameterVector& parameters,
               const FitOptions& options, std::vector<char> projected_trials = {})
      : objective_(objective), parameters_(parameters), options_(options),
        lower_(parameters.LowerUnknowns()), upper_(parameters.UpperUnknowns()),
        projected_trials_(std::move(projected_trials)),
        project_(std::count(projected_trials_.begin(), projected_trials_.end(), 1) > 0),
        bound_active_set_(lower_, upper_) {
    set_num_residuals(objective.num_residuals());
    mutable_parameter_block_sizes()->push_back(parameters.num_free());
    if (project_) {
      const std::vector<double> idisp = parameters.Idisp();
      if (projected_trials_.size() != idisp.size() ||
          static_cast<int>(idisp.size()) != objective.num_trials())
        throw std::logic_error("SpecimenCost: one projected_trials entry per trial expected");
      for (size_t t = 0; t < idisp.size(); ++t) {
        const ParameterSpec& spec = parameters.specs()[FieldElementParameters::kCount + t];
        idisp_sim_.push_back(units::MToMm(idisp[t]));
        idisp_lower_.push_back(spec.lower);
        idisp_upper_.push_back(spec.upper);
      }
    }
  }

  // With project_idisps: the best iDisps (mm, one per trial) at a point
  // whose residuals this cost has evaluated; false for another point.
  bool ProjectedIdisps(const std::vector<double>& u, std::vector<double>* idisp_mm) const {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    const auto it = projected_.find(u);
    if (it == projected_.end()) return false;
    *idisp_mm = it->second;
    return true;
  }

  // The residuals' autocorrelation factor (SpecimenObjective::AutocorrelationFactor) at
  // the point of the last evaluation with a Jacobian, if Ceres's `cost`
  // (1/2 sum r^2) is that point's (to 1e-9 relative); else 0: unknown. Ceres
  // evaluates an accepted point's Jacobian before its iteration callback.
  double InflationAtCost(double cost) const {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (!cached_ || !std::isfinite(cost)) return 0.0;
    const double own = HalfSumOfSquares(cached_r_);
    if (!(std::abs(own - cost) <= 1e-9 * std::max(cost, 1e-300))) return 0.0;
    const double f = objective_.AutocorrelationFactor(cached_r_.data());
    return std::isfinite(f) ? f : 0.0;
  }

  // Secant updates on (true) or every Jacobian by finite differences.
  void set_secant(bool on) { secant_ = on; }
  // The next Jacobian by finite differences (a secant pass's first).
  void RequireFiniteDifferenceJacobian() { force_fd_ = true; }
  // Directional Jacobians at line-search trial points (while Ceres solves;
  // off for the covariance's Jacobian).
  void set_directional_line_search(bool on) { directional_ = on; }
  // FitOptions::freeze_bound_columns for the Jacobians Ceres gets from now
  // on, the next one (a pass's first) excepted. Called before every pass.
  void set_freeze_bound_columns(bool on) { bound_active_set_.BeginPass(on); }
  // Jacobian columns handed to Ceres as zero so far (frozen at a bound):
  // every Jacobian this cost gave Ceres, line-search trial points' included.
  long frozen_columns() const { return bound_active_set_.frozen_columns(); }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    if (!EvaluateUnfrozen(x, residuals, jacobians)) return false;
    // FitOptions::freeze_bound_columns on what Ceres gets (the caches took
    // the unfrozen Jacobian).
    if (jacobians != nullptr && jacobians[0] != nullptr)
      bound_active_set_.Apply(x[0], residuals, num_residuals(), parameters_.num_free(), jacobians[0]);
    return true;
  }

 private:
  // The residuals and Jacobian before the bounds' active set.
  bool EvaluateUnfrozen(double const* const* x, double* residuals, double** jacobians) const {
    const int n = parameters_.num_free(), m = num_residuals();
    const std::vector<double> u(x[0], x[0] + n);
    const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
    // The Jacobian is asked for at the point whose residuals Ceres has just
    // evaluated (the accepted candidate): reuse them, one simulation fewer.
    bool have_r0 = false;
    std::vector<double> r0(m);
    // The previous Jacobian and its point, for the secant update.
    bool have_previous = false;
    std::vector<double> u_prev, r_prev, j_prev;
    // Directional: the line's unit direction e from the anchor (the last
    // point with an exact Jacobian) and its Jacobian.
    bool directional = false;
    std::vector<double> e, j_anchor;
    {
      std::lock_guard<std::mutex> lock(cache_mutex_);
      // Ceres asks for the accepted point's Jacobian right after its cost.
      const bool accepting = previous_cost_only_ && u == previous_u_;
      previous_cost_only_ = !want_jacobian;
      previous_u_ = u;
      if (cached_ && u == cached_u_ && (!want_jacobian || cached_exact_ || (secant_ && !force_fd_))) {
        // The line search evaluated the Jacobian at the point Ceres now
        // accepts: its cost (and Jacobian) are known.
        std::copy(cached_r_.begin(), cached_r_.end(), residuals);
        if (!want_jacobian) {
          ++residual_cache_hits_;
          return true;
        }
        ++jacobian_cache_hits_;
        force_fd_ = false;  // this one is exact, or secant ones are allowed
        std::copy(cached_j_.begin(), cached_j_.end(), jacobians[0]);
        return true;
      }
      if (want_jacobian && cached_ && u == cached_u_) {
        r0 = cached_r_;  // a secant or directional Jacobian here; a full one wanted
        have_r0 = true;
      } else if (want_jacobian && last_residual_ok_ && u == last_residual_u_) {
        r0 = last_residual_;
        have_r0 = true;
      }
      if (want_jacobian && secant_ && cached_ && !force_fd_) {
        have_previous = true;
        u_prev = cached_u_;
        r_prev = cached_r_;
        j_prev = cached_j_;
      }
      // A pass's first Jacobian (force_fd_) is a full one: a restart begins
      // at the pass's best point, which with non-monotonic steps need not be
      // the last accepted one (the anchor).
      if (want_jacobian && directional_ && !secant_ && !force_fd_ && !accepting && anchor_ &&
          u != anchor_u_) {
        e.resize(n);
        double norm = 0.0;
        for (int k = 0; k < n; ++k) {
          e[k] = u[k] - anchor_u_[k];
          norm += e[k] * e[k];
        }
        norm = std::sqrt(norm);
        for (double& v : e) v /= norm;
        directional = true;
        j_anchor = anchor_j_;
      }
    }
    // The probes: perturbed points, each one simulation. All columns
    // (finite differences, or a secant pass's first Jacobian), the next
    // secant_columns in cyclic order, one along the line, or none (a cost).
    struct Probe {
      std::vector<double> v;
      double h = 0.0;
      int column = -1;  // -1: along e
    };
    std::vector<Probe> probes;
    if (directional) {
      // Forward along the line, or backward where that leaves the bounds.
      for (double h : {options_.finite_difference_step, -options_.finite_difference_step}) {
        Probe p{u, h, -1};
        bool inside = true;
        for (int k = 0; k < n; ++k) {
          p.v[k] += h * e[k];
          inside = inside && p.v[k] >= lower_[k] && p.v[k] <= upper_[k];
        }
        if (inside) {
          probes.push_back(std::move(p));
          break;
        }
      }
      directional = !probes.empty();
    }
    if (want_jacobian && !directional && tangent_) {
      if (TangentJacobian(u, residuals, jacobians[0])) {
        force_fd_ = false;
        ++jacobian_evaluations_;
        ++tangent_jacobians_;
        return true;
      }
      // A failed simulation, or tangents beyond any physical slope: this
      // Jacobian by finite differences.
      ++tangent_fallbacks_;
    }
    if (want_jacobian && !directional) {
      force_fd_ = false;
      const int count = have_previous ? std::min(n, options_.secant_columns) : n;
      for (int i = 0; i < count; ++i) {
        const int c = have_previous ? (next_column_ + i) % n : i;
        Probe p{u, options_.finite_difference_step, c};
        if (p.v[c] + p.h > upper_[c]) p.h = -p.h;  // stay inside the bounds
        p.v[c] += p.h;
        probes.push_back(std::move(p));
      }
      if (have_previous) next_column_ = (next_column_ + count) % n;
    }
    if (!want_jacobian)
      ++residual_evaluations_;
    else if (directional)
      ++directional_evaluations_;
    else if (have_previous)
      ++secant_evaluations_;
    else
      ++jacobian_evaluations_;
    // Point 0: u (not simulated when its residuals are known); 1 + i: probe
    // i, which simulates only the trials whose inputs it changes.
    std::vector<std::vector<double>> points{u}, out;
    for (const Probe& p : probes) points.push_back(p.v);
    if (have_r0) out.push_back(r0);
    std::vector<char> ok;
    EvaluateAtPoints(objective_, parameters_, points, 0, have_r0, options_.Threads(), &out, &ok);
    if (project_) Project(points, have_r0, ok, &out);
    // A probe whose simulation failed (went unstable) about a point whose
    // own simulation did not: the same difference from the other side of
    // the point, where that is inside the bounds. Without it the Jacobian
    // fails, and Ceres ends the start there ("Residual and Jacobian
    // evaluation failed"), its result unusable.
    if (want_jacobian && ok[0]) {
      std::vector<std::vector<double>> retry{u}, retry_out{out[0]};
      std::vector<size_t> which;
      for (size_t i = 1; i < points.size(); ++i) {
        if (ok[i]) continue;
        Probe q = probes[i - 1];
        q.h = -q.h;
        q.v = u;
        bool inside = true;
        for (int k = 0; k < n; ++k) {
          q.v[k] += q.column < 0 ? q.h * e[k] : (k == q.column ? q.h : 0.0);
          inside = inside && q.v[k] >= lower_[k] && q.v[k] <= upper_[k];
        }
        if (!inside) continue;
        probes[i - 1] = q;
        retry.push_back(q.v);
        which.push_back(i);
      }
      if (!which.empty()) {
        std::vector<char> retry_ok;
        EvaluateAtPoints(objective_, parameters_, retry, 0, true, options_.Threads(), &retry_out, &retry_ok);
        if (project_) Project(retry, true, retry_ok, &retry_out);
        for (size_t j = 0; j < which.size(); ++j) {
          points[which[j]] = retry[j + 1];
          out[which[j]] = std::move(retry_out[j + 1]);
          ok[which[j]] = retry_ok[j + 1];
        }
        probe_retries_ += static_cast<long>(which.size());
      }
    }
    r0 = std::move(out[0]);
    std::vector<std::vector<double>> rc(out.begin() + 1, out.end());
    if (!want_jacobian) {
      std::lock_guard<std::mutex> lock(cache_mutex_);
      last_residual_ok_ = ok[0] != 0;
      last_residual_u_ = u;
      last_residual_ = r0;
      // Secant mode: a cost at another point (a trial step) is secant
      // information too; the next Jacobian Ceres gets is updated with it.
      if (secant_ && cached_ && ok[0]) {
        BroydenUpdate(u, r0, cached_u_, cached_r_, cached_j_.data());
        cached_exact_ = false;
      }
    }
    for (char o : ok)
      if (!o) return false;
    std::copy(r0.begin(), r0.end(), residuals);
    if (want_jacobian) {
      Eigen::Map<RowMajorMatrix> J(jacobians[0], m, n);
      if (directional) {
        // J_anchor + (j_d - J_anchor e) e^T is the secant update of J_anchor
        // along the probe's step s = h e (its secant condition J s = r(u + s)
        // - r(u) is j_d's definition).
        std::copy(j_anchor.begin(), j_anchor.end(), jacobians[0]);
        BroydenUpdate(probes[0].v, rc[0], u, r0, jacobians[0]);
      } else {
        if (have_previous) {
          std::copy(j_prev.begin(), j_prev.end(), jacobians[0]);
          BroydenUpdate(u, r0, u_prev, r_prev, jacobians[0]);
        }
        for (size_t i = 0; i < probes.size(); ++i)
          for (int row = 0; row < m; ++row)
            J(row, probes[i].column) = (rc[i][row] - r0[row]) / probes[i].h;
      }
      CacheJacobian(u, r0, jacobians[0],
                    !directional && (!have_previous || static_cast<int>(probes.size()) == n));
    }
    return true;
  }

 public:
  // Every full Jacobian from forward sensitivities (FitOptions::jacobian
  // "tangent"): one simulation with tangents per trial instead of n.
  void set_tangent(bool on) { tangent_ = on; }

  long residual_evaluations() const { return residual_evaluations_; }
  long tangent_fallbacks() const { return tangent_fallbacks_; }
  long probe_retries() const { return probe_retries_; }
  long tangent_jacobians() const { return tangent_jacobians_; }
  long jacobian_evaluations() const { return jacobian_evaluations_; }
  long secant_evaluations() const { return secant_evaluations_; }
  long directional_evaluations() const { return directional_evaluations_; }
  long jacobian_cache_hits() const { return jacobian_cache_hits_; }
  long residual_cache_hits() const { return residual_cache_hits_; }

 private:
  // Residuals and Jacobian at u from one simulation per trial with forward
  // sensitivities (trials in parallel), cached as an exact Jacobian. False
  // when a simulation fails or a tangent exceeds kMaxTangentSlope.
  // kMaxTangentSlope: mm of displacement per unit of a scaled unknown. The
  // whole curve spans a few mm and a unit of u is a factor e on a stiffness
  // or 1 mm of iDisp, so 1e3 is no physical slope: the tangents have grown
  // without bound (an explicit term of the step's linearisation amplifying
  // round-off), not measured one.
  static constexpr double kMaxTangentSlope = 1e3;
  bool TangentJacobian(const std::vector<double>& u, double* residuals, double* jacobian) const {
    const int n = parameters_.num_free(), m = num_residuals();
    ParameterVector p = parameters_;
    p.SetFreeUnknowns(u.data());
    const FieldElementParameters tissue = p.Tissue();
    const std::vector<double> idisp = p.Idisp();
    const int trials = objective_.num_trials();
    std::vector<TrialTangentRequest> requests(trials);
    for (int c = 0; c < n; ++c) {
      const FieldElementParameters rate = p.TissueRate(c);
      const std::vector<double> idisp_rate = p.IdispRate(c);
      for (int t = 0; t < trials; ++t) {
        requests[t].tissue.push_back(rate);
        requests[t].idisp.push_back(idisp_rate.at(t));
      }
    }
    std::vector<double> r(m);
    std::vector<std::vector<double>> jt(trials);
    std::vector<char> ok(trials, 0);
    ParallelFor(trials, options_.Threads(), [&](int t) {
      const ObjectiveTrial& trial = objective_.trials()[t];
      jt[t].resize(static_cast<size_t>(trial.residual_count) * n);
      TrialEvaluation ev;
      ok[t] = objective_.EvaluateTrial(t, tissue, idisp[t], &requests[t],
                                       r.data() + trial.residual_offset, jt[t].data(), &ev)
                  ? 1
                  : 0;
    });
    for (char o : ok)
      if (!o) return false;
    for (const std::vector<double>& j : jt)
      for (double v : j)
        if (!(std::abs(v) <= kMaxTangentSlope)) return false;
    if (project_) {
      std::vector<double> best(trials);
      for (int t = 0; t < trials; ++t) {
        best[t] = idisp_sim_[t];
        if (!projected_trials_[t]) continue;
        const ProjectedIdisp pi = ProjectTrial(t, r.data());
        ProjectTrialJacobian(pi, objective_.trials()[t].residual_count, n, jt[t].data());
        best[t] = pi.idisp;
      }
      std::lock_guard<std::mutex> lock(cache_mutex_);
      projected_[u] = best;
    }
    std::copy(r.begin(), r.end(), residuals);
    for (int t = 0; t < trials; ++t)
      std::copy(jt[t].begin(), jt[t].end(),
                jacobian + static_cast<size_t>(objective_.trials()[t].residual_offset) * n);
    CacheJacobian(u, r, jacobian, true);
    return true;
  }

  // The last evaluation with a Jacobian (row-major m x n at u); an exact one
  // is also the anchor of the directional line-search Jacobians.
  void CacheJacobian(const std::vector<double>& u, const std::vector<double>& r,
                     const double* jacobian, bool exact) const {
    const size_t size = static_cast<size_t>(num_residuals()) * parameters_.num_free();
    std::lock_guard<std::mutex> lock(cache_mutex_);
    cached_ = true;
    cached_exact_ = exact;
    cached_u_ = u;
    cached_r_ = r;
    cached_j_.assign(jacobian, jacobian + size);
    if (exact) {
      anchor_ = true;
      anchor_u_ = u;
      anchor_j_ = cached_j_;
    }
  }

  // SecantUpdate of j (row-major m x n, at u0 with residuals r0) along the
  // step from u0 to u (residuals r).
  void BroydenUpdate(const std::vector<double>& u, const std::vector<double>& r,
                     const std::vector<double>& u0, const std::vector<double>& r0,
                     double* j) const {
    const int n = parameters_.num_free(), m = num_residuals();
    using Map = Eigen::Map<const Eigen::VectorXd>;
    SecantUpdate(Map(u0.data(), n), Map(r0.data(), m), Map(u.data(), n), Map(r.data(), m),
                 Eigen::Map<RowMajorMatrix>(j, m, n));
  }

  // Trial t's slice of the residuals r (all trials', as simulated) at its
  // best iDisp.
  ProjectedIdisp ProjectTrial(int t, double* r) const {
    const ObjectiveTrial& trial = objective_.trials()[t];
    return ProjectTrialResiduals(idisp_sim_[t], idisp_lower_[t], idisp_upper_[t], trial.residual_count,
                                 r + trial.residual_offset);
  }

  // Projects the iDisps out of EvaluateAtPoints's residuals at `points`
  // (point 0 the reference): every pair that holds simulated residuals,
  // i.e. all but those of a known reference (have_r0: its residuals, and
  // the pairs that copied them, are projected already). Records point 0's
  // best iDisps.
  void Project(const std::vector<std::vector<double>>& points, bool have_r0, const std::vector<char>& ok,
               std::vector<std::vector<double>>* out) const {
    const int trials = objective_.num_trials();
    // With a known reference, the pairs EvaluateAtPoints copied from it
    // (the same inputs) hold projected residuals already.
    ParameterVector p0 = parameters_;
    if (have_r0) p0.SetFreeUnknowns(points[0].data());
    std::vector<double> best;
    if (ok[0] && !have_r0) best = idisp_sim_;  // point 0 freshly simulated
    for (size_t i = have_r0 ? 1 : 0; i < points.size(); ++i) {
      if (!ok[i]) continue;
      std::vector<char> copied(trials, 0);
      if (have_r0) {
        ParameterVector pi = parameters_;
        pi.SetFreeUnknowns(points[i].data());
        for (int t = 0; t < trials; ++t)
          copied[t] = SameTrialInputs(p0.Tissue(), p0.Idisp()[t], pi.Tissue(), pi.Idisp()[t]) ? 1 : 0;
      }
      for (int t = 0; t < trials; ++t) {
        if (copied[t] || !projected_trials_[t]) continue;
        const ProjectedIdisp pt = ProjectTrial(t, (*out)[i].data());
        if (i == 0) best[t] = pt.idisp;
      }
    }
    if (!best.empty()) {
      std::lock_guard<std::mutex> lock(cache_mutex_);
      projected_[points[0]] = best;
    }
  }

  const SpecimenObjective& objective_;
  const ParameterVector parameters_;
  const FitOptions& options_;
  const std::vector<double> lower_, upper_;
  const std::vector<char> projected_trials_;
  const bool project_;
  std::vector<double> idisp_sim_, idisp_lower_, idisp_upper_;  // mm, per trial
  mutable std::map<std::vector<double>, std::vector<double>> projected_;
  bool secant_ = false;
  bool tangent_ = false;
  bool directional_ = false;
  // Ceres evaluates one point at a time (num_threads = 1), so the active
  // set's pass state needs no lock.
  mutable BoundActiveSet bound_active_set_;
  mutable bool force_fd_ = false;
  mutable int next_column_ = 0;
  mutable std::mutex cache_mutex_;
  mutable bool cached_ = false, cached_exact_ = false;
  mutable std::vector<double> cached_u_, cached_r_, cached_j_;
  mutable bool anchor_ = false;
  mutable std::vector<double> anchor_u_, anchor_j_;
  mutable bool previous_cost_only_ = false;
  mutable std::vector<double> previous_u_;
  mutable bool last_residual_ok_ = false;
  mutable std::vector<double> last_residual_u_, last_residual_;
  mutable std::atomic<long> residual_evaluations_{0}, jacobian_evaluations_{0},
      secant_evaluations_{0}, directional_evaluations_{0}, jacobian_cache_hits_{0},
      residual_cache_hits_{0}, tangent_fallbacks_{0}, tangent_jacobians_{0}, probe_retries_{0};
};

// A cost function that returns given residuals and Jacobian (those of the
// optimum, for ceres::Covariance).
class FixedJacobianCost : public ceres::CostFunction {
 public:
  FixedJacobianCost(std::vector<double> r, std::vector<double> j, int n)
      : r_(std::move(r)), j_(std::move(j)) {
    set_num_residuals(static_cast<int>(r_.size()));
    mutable_parameter_block_sizes()->push_back(n);
  }
  bool Evaluate(double const* const*, double* residuals, double** jacobians) const override {
    std::copy(r_.begin(), r_.end(), residuals);
    if (jacobians != nullptr && jacobians[0] != nullptr) std::copy(j_.begin(), j_.end(), jacobians[0]);
    return true;
  }

 private:
  const std::vector<double> r_, j_;
};

// Residuals (m of them) at u and their Jacobian by central differences of
// step h (scaled unknowns): column k is (r(u + h e_k) - r(u - h e_k)) / 2h,
// one-sided with the full step 2h where a bound leaves no room; 2n + 1
// points of `objective`'s trials (EvaluateAtPoints: a trial whose inputs a
// point leaves at u's is not simulated again) in parallel. False if one
// fails.
bool CentralJacobian(const SpecimenObjective& objective, const ParameterVector& parameters,
                     const std::vector<double>& u, const std::vector<double>& lower,
                     const std::vector<double>& upper, double h, int threads,
                     std::vector<double>* r, std::vector<double>* jac) {
  const int m = objective.num_residuals();
  const int n = static_cast<int>(u.size());
  std::vector<std::vector<double>> points(2 * n + 1, u);
  for (int k = 0; k < n; ++k) {
    double lo = u[k] - h, hi = u[k] + h;
    if (hi > upper[k]) hi = u[k], lo = u[k] - 2.0 * h;
    if (lo < lower[k]) lo = u[k], hi = u[k] + 2.0 * h;
    points[1 + 2 * k][k] = hi;
    points[2 + 2 * k][k] = lo;
  }
  std::vector<std::vector<double>> out;
  std::vector<char> ok;
  EvaluateAtPoints(objective, parameters, points, 0, false, threads, &out, &ok);
  for (char o : ok)
    if (!o) return false;
  *r = out[0];
  jac->assign(static_cast<size_t>(m) * n, 0.0);
  for (int k = 0; k < n; ++k) {
    const double* rp = out[1 + 2 * k].data();
    const double* rm = out[2 + 2 * k].data();
    const double span = points[1 + 2 * k][k] - points[2 + 2 * k][k];
    for (int i = 0; i < m; ++i) (*jac)[static_cast<size_t>(i) * n + k] = (rp[i] - rm[i]) / span;
  }
  return true;
}

std::vector<TrialFit> TrialFits(const std::vector<TrialEvaluation>& ev,
                                const SpecimenObjective& objective, const std::string& role) {
  std::vector<TrialFit> out;
  for (size_t i = 0; i < ev.size(); ++i) {
    const TrialEvaluation& e = ev[i];
    TrialFit t;
    t.trial = e.trial;
    t.role = role;
    t.ok = e.ok;
    t.message = e.message;
    // A trial that failed has no error measures (NaN: null in fit.json,
    // "-" in the tables), only its data's maximum.
    t.rmse = e.ok ? e.errors.rmse : NAN;
    t.nrms = e.ok ? e.errors.nrms : NAN;
    t.max_simulated = e.ok ? e.errors.max_simulated : NAN;
    t.max_measured = e.ok || i >= objective.trials().size()
                         ? e.errors.max_measured
                         : MaxMeasuredDisplacement(objective.trials()[i].measured);
    if (e.ok && i < objective.trials().size()) {
      const int m = static_cast<int>(e.errors.simulated.size());
      t.noise_floor = EstimateNoiseFloor(e.errors.simulated.data(), e.errors.measured.data(), m,
                                         objective.trials()[i].measured.trial.summary.filter);
      t.samples = m;
      t.signature = ComputeResidualSignature(e.errors);
    }
    out.push_back(t);
  }
  return out;
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  // `objective`: the fit's (its simulations are the history's); `coarse`
  // (or null): the coarse pass's objective, whose simulations the history
  // counts apart; `in_coarse`: this pass is the coarse one.
  ProgressCallback(const std::function<void(int, int, double, long)>& f, int start,
                   const SpecimenObjective& objective, int iteration_offset, StartResult* record,
                   const SpecimenObjective* coarse = nullptr, bool in_coarse = false)
      : f_(f), start_(start), objective_(objective), coarse_(coarse), in_coarse_(in_coarse),
        offset_(iteration_offset), record_(record) {}
  // A secant pass ends (Ceres's USER_SUCCESS) once its last `window`
  // simulations, at least `window` after its first, lowered its cost by
  // less than the fraction min_gain.
  void EndOnStall(long window, double min_gain) {
    stall_window_ = window;
    stall_min_gain_ = min_gain;
    pass_start_ = objective_.simulations();
  }
  // The pass converges (Ceres's USER_SUCCESS, converged() true) once its
  // lowest accepted cost stops falling (CheckConvergenceWindow). With
  // `inflation_from` (the pass's cost function; FitOptions::
  // function_tolerance_autocorrelation), the variance term counts effective
  // variances, rho s^2, rho that cost's residuals' autocorrelation factor at
  // the lowest accepted point, once that point's cost is at most
  // `at_noise_cost` (mm^2; above it, and where rho cannot be told, the
  // uncorrected law).
  void ConvergeOnWindow(const ConvergenceWindow& rule, const SpecimenCost* inflation_from = nullptr,
                        double at_noise_cost = -INFINITY) {
    rule_ = rule;
    inflation_from_ = inflation_from;
    at_noise_cost_ = at_noise_cost;
  }
  // The pass converges (converged() true) on the first accepted step at or
  // below `cost` (mm^2).
  void EndAtOrBelow(double cost, std::string message) {
    end_cost_ = cost;
    end_message_ = std::move(message);
  }
  bool converged() const { return !message_.empty(); }
  bool ended_at_cost() const { return ended_at_cost_; }
  // The lowest cost of an accepted step (iteration 0 included) so far.
  double lowest_accepted() const { return lowest_.empty() ? INFINITY : lowest_.back(); }
  const std::string& message() const { return message_; }
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    const bool accepted = s.iteration == 0 || s.step_is_successful;
    const long sims = objective_.simulations();
    const long coarse_sims = coarse_ != nullptr ? coarse_->simulations() : 0;
    record_->history_cost.push_back(s.cost);
    record_->history_accepted.push_back(accepted ? 1 : 0);
    record_->history_simulations.push_back(sims);
    record_->history_tangent_simulations.push_back(objective_.tangent_simulations());
    record_->history_coarse_simulations.push_back(coarse_sims);
    record_->history_coarse.push_back(in_coarse_ ? 1 : 0);
    if (f_) f_(start_, offset_ + s.iteration, s.cost, sims + coarse_sims);
    if (accepted && rule_ && inflation_from_ != nullptr && s.cost < lowest_accepted()) {
      const double rho = s.cost <= at_noise_cost_ ? inflation_from_->InflationAtCost(s.cost) : 1.0;
      rule_->inflation = rho >= 1.0 ? rho : 1.0;
    }
    if (accepted) lowest_.push_back(std::min(lowest_accepted(), s.cost));
    if (accepted && s.cost <= end_cost_) {
      message_ = end_message_;
      ended_at_cost_ = true;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    if (accepted && rule_) {
      const WindowVerdict v = CheckConvergenceWindow(lowest_, *rule_);
      if (v.converged) {
        message_ = v.message;
        return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
      }
    }
    if (stall_window_ <= 0 || !accepted) return ceres::SOLVER_CONTINUE;
    trace_.push_back({sims, s.cost});
    if (sims - pass_start_ < 2 * stall_window_) return ceres::SOLVER_CONTINUE;
    // The cost `window` simulations ago: the last accepted one by then.
    double earlier = -1.0;
    for (const auto& [at, cost] : trace_)
      if (at <= sims - stall_window_) earlier = cost;
    if (earlier > 0.0 && s.cost > (1.0 - stall_min_gain_) * earlier) return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::optional<ConvergenceWindow> rule_;  // none: Ceres's own tolerances
  const SpecimenCost* inflation_from_ = nullptr;
  double at_noise_cost_ = -INFINITY;  // mm^2
  std::vector<double> lowest_;  // the lowest accepted cost after each accepted step
  std::string message_;         // why the window ended the pass
  double end_cost_ = -INFINITY;  // EndAtOrBelow's
  std::string end_message_;
  bool ended_at_cost_ = false;
  long stall_window_ = 0, pass_start_ = 0;
  double stall_min_gain_ = 0.0;
  std::vector<std::pair<long, double>> trace_;
  const std::function<void(int, int, double, long)>& f_;
  int start_;
  const SpecimenObjective& objective_;
  const SpecimenObjective* coarse_;
  bool in_coarse_;
  int offset_;
  StartResult* record_;
};

}  // namespace

std::vector<double> ValidationIdisp(const SpecimenObjective& validate, const ParameterVector& p) {
  std::vector<double> idisp;
  for (const ObjectiveTrial& t : validate.trials())
    idisp.push_back(t.description->initial_displacement.value_or(p.Idisp().front()));
  return idisp;
}

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  for (const std::string& f : frozen) {
    // (A single trial's iDisp, "initial_displacement:<trial>", is checked
    // against the specimen's trials by ParameterVector.)
    bool known = f == "initial_displacement" || f.rfind("initial_displacement:", 0) == 0;
    for (const char* name : FieldElementParameters::Names()) known = known || f == name;
    if (!known)
      return fail("frozen: unknown parameter '" + f +
                  "' (k_theta, ..., toe_half_length, damping_ratio, initial_displacement[:trial])");
  }
  std::string rig_error;
  if (!rig.IsValid(&rig_error)) return fail("rig: " + rig_error);
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(bounds.stiffness_factor_below >= 1 && bounds.stiffness_factor_above >= 1 &&
        std::isfinite(bounds.stiffness_factor_below) && std::isfinite(bounds.stiffness_factor_above)))
    return fail("bounds: the stiffness factors must be finite and >= 1");
  if (!(bounds.damping_ratio_min > 0 && bounds.damping_ratio_min <= bounds.damping_ratio_max &&
        std::isfinite(bounds.damping_ratio_max)))
    return fail("bounds: need 0 < damping_ratio_min <= damping_ratio_max (finite)");
  if (!(bounds.toe_min > 0 && bounds.toe_min <= bounds.toe_max && std::isfinite(bounds.toe_max)))
    return fail("bounds: need 0 < toe_min <= toe_max (finite)");
  if (!(bounds.idisp_min <= bounds.idisp_max && std::isfinite(bounds.idisp_min) && std::isfinite(bounds.idisp_max)))
    return fail("bounds: need idisp_min <= idisp_max (finite)");
  if (!(function_tolerance >= 0)) return fail("function_tolerance must be >= 0");
  if (bounds_line_search_steps < 0) return fail("bounds_line_search_steps must be >= 0");
  if (restarts < 0) return fail("restarts must be >= 0");
  if (function_tolerance_window < 0) return fail("function_tolerance_window must be >= 0");
  if (!(function_tolerance_variance >= 0)) return fail("function_tolerance_variance must be >= 0");
  if (!(restart_min_gain >= 0)) return fail("restart_min_gain must be >= 0");
  if (line_search_interpolation != "cubic" && line_search_interpolation != "quadratic" &&
      line_search_interpolation != "bisection")
    return fail("line_search_interpolation must be cubic, quadratic or bisection, got '" +
                line_search_interpolation + "'");
  if (!(finite_difference_step > 0)) return fail("finite_difference_step must be > 0");
  if (!(covariance_step >= 0 && covariance_step <= 1)) return fail("covariance_step must be in [0, 1]");
  if (threads < 1) return fail("threads must be >= 1");
  if (coarse_step_factor < 1) return fail("coarse_step_factor must be >= 1");
  if (!(rig.time_step * coarse_step_factor <= RigOptions::kMaxTimeStep))
    return fail("coarse_step_factor x time_step must be <= 0.1 s (the rig's largest step)");
  if (multistart < 1) return fail("multistart must be >= 1");
  if (extra_starts < 0) return fail("extra_starts must be >= 0");
  if (!(extra_start_noise_ratio >= 1)) return fail("extra_start_noise_ratio must be >= 1");
  if (!(validation_noise_ratio >= 1)) return fail("validation_noise_ratio must be >= 1");
  if (confirming_starts < 1) return fail("confirming_starts must be >= 1");
  if (!(linearity_factor == 0 || linearity_factor >= 1))
    return fail("linearity_factor must be 0 (off) or >= 1");
  if (!(multistart_spread >= 0)) return fail("multistart_spread must be >= 0");
  if (offset_pass_iterations < 0) return fail("offset_pass_iterations must be >= 0");
  if (project_idisps && compute_covariance && covariance_step == 0)
    return fail("project_idisps needs covariance_step > 0 (the fit's last Jacobian has no iDisp columns)");
  if (line_search_gradient != "directional" && line_search_gradient != "full")
    return fail("line_search_gradient must be directional or full, got '" + line_search_gradient + "'");
  if (jacobian != "finite_differences" && jacobian != "secant" && jacobian != "tangent")
    return fail("jacobian must be finite_differences, secant or tangent, got '" + jacobian + "'");
  if (jacobian == "tangent" && rig.effects.HasEffectWithoutTangents())
    return fail("jacobian tangent: the model's effects (viscoelastic_relaxation, grip_slip) have "
                "no tangents (use finite_differences or secant)");
  if (jacobian == "tangent" && rig.contact_friction_disk)
    return fail("jacobian tangent: the contact friction disk (rig.contact_friction_disk) has no "
                "tangents (use finite_differences or secant)");
  if (!(tangent_handover_ratio >= 0 && std::isfinite(tangent_handover_ratio)))
    return fail("tangent_handover_ratio must be >= 0 (0: off)");
  if (secant_columns < 0) return fail("secant_columns must be >= 0");
  if (!(secant_min_gain >= 0 && secant_min_gain < 1)) return fail("secant_min_gain must be in [0, 1)");
  if (multistart_from != "initial" && multistart_from != "best")
    return fail("multistart_from must be initial or best, got '" + multistart_from + "'");
  if (!(near_optimal_factor >= 1)) return fail("near_optimal_factor must be >= 1");
  if (profile_points < 0) return fail("profile_points must be >= 0");
  return true;
}

FitSummary FitSpecimen(const PreparedSpecimen& specimen, const FitOptions& options) {
  ParameterSetFile start;
  start.source_file = options.start_set;
  start.set = SelectParameterSet(specimen.description, options.start_set);
  return FitSpecimen(specimen, options, start);
}

FitSummary FitSpecimen(const PreparedSpecimen& specimen, const FitOptions& options,
                       const ParameterSetFile& start_file) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("FitOptions: " + error);
  const SpecimenDescription& d = specimen.description;
  // Without fit trials with data there is nothing to fit, even jointly.
  bool has_fit = false, has_validation = false;
  for (const TrialDescription& t : d.trials) {
    has_fit |= t.role == "fit" && t.data.has_value();
    has_validation |= t.role == "validate" && t.data.has_value();
  }
  if (!has_fit) throw std::invalid_argument(d.source_file + ": no trial with role 'fit' has measured data");
  // Joint: every trial with data (role ""), none held out.
  const SpecimenObjective fit(specimen, options.fit_validation_trials ? "" : "fit", options.rig);
  std::unique_ptr<SpecimenObjective> validate;
  // The coarse passes' objective (FitOptions::coarse_step_factor): the same
  // trials at a coarser time step, aligned at it.
  std::unique_ptr<SpecimenObjective> coarse_fit;
  if (options.coarse_step_factor > 1) {
    RigOptions coarse_rig = options.rig;
    coarse_rig.time_step *= options.coarse_step_factor;
    coarse_fit = std::make_unique<SpecimenObjective>(specimen, options.fit_validation_trials ? "" : "fit",
                                                     coarse_rig);
  }
  if (has_validation && !options.fit_validation_trials)
    validate = std::make_unique<SpecimenObjective>(specimen, "validate", options.rig);

  std::vector<std::string> fit_names;
  for (const ObjectiveTrial& t : fit.trials()) fit_names.push_back(t.description->name);
  const ParameterSet& start = start_file.set;
  ParameterVector initial(start, fit_names, options.frozen, options.bounds);
  for (const std::string& name : fit_names) {
    const auto it = start_file.trial_initial_displacement.find(name);
    if (it != start_file.trial_initial_displacement.end())
      initial.SetValue("initial_displacement:" + name, units::MToMm(it->second));
  }
  FitSummary summary(initial);
  summary.options = options;
  summary.options.progress = nullptr;
  summary.options.threads_now = nullptr;
  // FitOptions::project_idisps: the trials whose iDisp is free are
  // projected out, while some tissue parameter is free to fit.
  const bool project =
      options.project_idisps && initial.HasFreeIdisp() && initial.TissueOnly().num_free() > 0;
  std::vector<char> projected_trials(fit.num_trials(), 0);
  if (project)
    for (int i : initial.free_indices())
      if (i >= FieldElementParameters::kCount) projected_trials.at(i - FieldElementParameters::kCount) = 1;
  summary.project_idisps = project;
  summary.fit_residuals = fit.num_residuals();
  summary.held_out_trials = validate != nullptr;
  summary.confirming_starts = options.confirming_starts;

  // The summary's simulation counts (every objective's) and the measured
  // cost ratios of tangent and coarse simulations.
  auto count_simulations = [&]() {
    summary.simulations = fit.simulations() + (validate ? validate->simulations() : 0);
    summary.tangent_simulations = fit.tangent_simulations();
    summary.tangent_cost_ratio = fit.tangent_cost_ratio();
    if (coarse_fit) {
      summary.coarse_simulations = coarse_fit->simulations();
      summary.coarse_cost_ratio = coarse_fit->mean_plain_seconds() / fit.mean_plain_seconds();
    }
  };
  auto evaluate_all = [&](const ParameterVector& p, std::vector<TrialFit>* out, double* cost) {
    std::vector<TrialEvaluation> ev;
    std::vector<double> r(fit.num_residuals());
    const bool ok = fit.Evaluate(p.Tissue(), p.Idisp(), r.data(), &ev);
    *out = TrialFits(ev, fit, "fit");
    // A failed trial leaves its residuals unset: no cost, not a low one.
    if (cost) *cost = ok ? HalfSumOfSquares(r) : NAN;
    if (validate) {
      validate->Evaluate(p.Tissue(), ValidationIdisp(*validate, p), nullptr, &ev);
      const std::vector<TrialFit> v = TrialFits(ev, *validate, "validate");
      out->insert(out->end(), v.begin(), v.end());
    }
  };
  evaluate_all(initial, &summary.initial_trials, &summary.initial_cost);
  {
    // The fit trials' noise floor, pooled over their samples (estimated at
    // the start set: the estimate does not depend on the misfit).
    std::vector<int> samples;
    std::vector<double> floors;
    for (const TrialFit& t : summary.initial_trials)
      if (t.role == "fit") {
        samples.push_back(t.samples);
        floors.push_back(t.noise_floor);
      }
    summary.noise_floor = PoolNoiseFloors(samples, floors);
  }

  auto stamp_wall_time = [&]() {
    summary.wall_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  // Without a covariance (a failed fit, a failed Jacobian at the optimum,
  // compute_covariance off) nothing is determined: every free parameter is
  // listed as undetermined, "no covariance", never an empty list.
  auto undetermined_without_covariance = [&]() {
    if (summary.covariance_ok) return;
    const auto& specs = summary.final_parameters.specs();
    for (int k : summary.final_parameters.free_indices()) {
      summary.undetermined.push_back(specs[k].name);
      summary.undetermined_reason.push_back("no covariance");
    }
  };
  const int n = initial.num_free();
  if (n == 0) {
    summary.termination = FitTermination::kConverged;
    summary.message = "every parameter is frozen";
    summary.trials = summary.initial_trials;
    summary.final_cost = summary.initial_cost;
    count_simulations();
    stamp_wall_time();
    return summary;
  }
  const std::vector<double> lower = initial.LowerUnknowns(), upper = initial.UpperUnknowns();
  // The cost on the unknowns u, each within its bounds.
  // (add_bounded_by: a subset's unknowns, with their own bounds.)
  auto add_bounded_by = [](ceres::Problem* problem, SpecimenCost* cost, double* u,
                           const std::vector<double>& lo, const std::vector<double>& hi) {
    problem->AddResidualBlock(cost, nullptr, u);
    for (size_t k = 0; k < lo.size(); ++k) {
      problem->SetParameterLowerBound(u, static_cast<int>(k), lo[k]);
      problem->SetParameterUpperBound(u, static_cast<int>(k), hi[k]);
    }
  };
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int best = -1;
  // The cost functions outlive their problems: with covariance_step = 0 the
  // covariance below reuses the best start's last Jacobian.
  std::vector<std::unique_ptr<SpecimenCost>> costs;
  // The best start's fit RMSE (m) against the noise floor: above
  // extra_start_noise_ratio, one more start (at most extra_starts).
  // The fit trials' RMSE (m) at a cost (mm^2).
  auto FitRmse = [&](double cost) { return units::MmToM(std::sqrt(2.0 * cost / fit.num_residuals())); };
  // The cost (mm^2) of a fit RMSE of `ratio` x the noise floor (FitRmse's
  // inverse), -inf without a floor.
  auto CostAtFloorRatio = [&](double ratio) -> double {
    if (!std::isfinite(summary.noise_floor)) return -INFINITY;
    const double rmse_mm = units::MToMm(ratio * summary.noise_floor);
    return 0.5 * fit.num_residuals() * rmse_mm * rmse_mm;
  };
  // At or below it only noise is left to fit.
  const double at_noise_cost = CostAtFloorRatio(options.extra_start_noise_ratio);
  auto wants_extra_start = [&]() {
    if (summary.extra_starts >= options.extra_starts || !std::isfinite(summary.noise_floor)) return false;
    if (best < 0) return true;
    return FitRmse(summary.starts[best].cost) > options.extra_start_noise_ratio * summary.noise_floor;
  };
  for (int s = 0; s < options.multistart || wants_extra_start(); ++s) {
    if (s >= options.multistart) ++summary.extra_starts;
    std::vector<double> u = initial.FreeUnknowns();
    if (s > 0 && options.multistart_from == "best" && best >= 0) u = summary.starts[best].unknowns;
    if (s > 0)
      for (int k = 0; k < n; ++k)
        u[k] = std::clamp(u[k] + options.multistart_spread * unit(rng), lower[k], upper[k]);
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    // Ceres's unknowns x: u, or with project_idisps u's free tissue
    // unknowns, every trial simulated at this start's iDisp and its
    // residuals at its best (FitOptions::project_idisps).
    ParameterVector at_start = initial;
    at_start.SetFreeUnknowns(u.data());
    const ParameterVector x_parameters = project ? at_start.TissueOnly() : initial;
    const std::vector<char> x_projected = project ? projected_trials : std::vector<char>{};
    std::vector<int> x_of;  // x[j] is u[x_of[j]]
    for (int k = 0; k < n; ++k)
      if (!project || initial.free_indices()[k] < FieldElementParameters::kCount) x_of.push_back(k);
    std::vector<double> x, x_lower, x_upper;
    for (int k : x_of) {
      x.push_back(u[k]);
      x_lower.push_back(lower[k]);
      x_upper.push_back(upper[k]);
    }
    costs.push_back(std::make_unique<SpecimenCost>(fit, x_parameters, options, x_projected));
    SpecimenCost* cost = costs.back().get();
    add_bounded_by(&problem, cost, x.data(), x_lower, x_upper);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    so.max_num_iterations = options.max_iterations;
    // Ceres applies its function and parameter tolerances to every
    // candidate step, accepted or not: a step its projected line search on
    // the bounds has shrunk to nothing (small change, small step) ends the
    // solve far from the minimum (session 7: 2R lateral wide's first start
    // stopped at 5.30 mm^2 with the gradient still at 4.1; it went on to
    // 0.0039). So Ceres's own function tolerance is off (0: only an
    // exactly unchanged cost stops it), its parameter tolerance far below
    // any step that matters, and the pass converges on the window of
    // accepted steps instead (ProgressCallback::ConvergeOnWindow).
    so.function_tolerance = options.function_tolerance_window > 0 ? 0.0 : options.function_tolerance;
    so.gradient_tolerance = options.gradient_tolerance;
    so.parameter_tolerance =
        options.function_tolerance_window > 0 ? 1e-4 * options.parameter_tolerance : options.parameter_tolerance;
    so.use_nonmonotonic_steps = options.nonmonotonic_steps;
    so.logging_type = ceres::SILENT;
    // Ceres's projected line search on the bounds evaluates a Jacobian (n
    // simulations) at every trial point, but its steps reach far better
    // minima here (11L twin: sine RMSE 0.00196 mm in 822 simulations with
    // it, 0.0063 mm in 587 without); 0 disables it.
    so.max_num_line_search_step_size_iterations = options.bounds_line_search_steps;
    const ceres::LineSearchInterpolationType interpolation =
        options.line_search_interpolation == "cubic"       ? ceres::CUBIC
        : options.line_search_interpolation == "quadratic" ? ceres::QUADRATIC
                                                           : ceres::BISECTION;
    so.num_threads = 1;  // the cost function parallelises its own columns
    ceres::Solver::Summary ss;
    const long sims_before = fit.simulations();
    StartResult r;
    int iterations = 0, successful = 0, unsuccessful = 0, passes = 0;
    // Secant mode: passes with secant Jacobians, each from a finite-
    // difference one, while a pass lowers the cost by more than
    // restart_min_gain (a pass that Ceres ends on a tolerance may have
    // stalled on a stale Jacobian: its trust region shrinks on steps the
    // secant model mispredicts); then finite-difference passes (Ceres's
    // tolerances are then met on the true Jacobian). Restarts: Ceres stops
    // on its tolerances when a line search has shrunk the step to nothing,
    // which on this objective (contact and friction switching under the
    // finite differences) can happen before the minimum (seen with the
    // quadratic line search); a fresh finite-difference solve from the end
    // point goes on while it gains more than restart_min_gain, at most
    // `restarts` times.
    bool secant_phase = options.jacobian == "secant";
    // Tangent mode: a tangent pass first. One that ends above
    // extra_start_noise_ratio x the noise floor has stalled (the tangents
    // miss the slope that the contacts' switching adds, which finite
    // differences of 1 % see) and hands over to finite-difference passes
    // from its end point, under the restarts' rules; one at the floor ends
    // the start.
    bool tangent_phase = options.jacobian == "tangent";
    std::string tangent_message;
    bool pass_converged = false;
    double pass_cost = INFINITY;
    std::string secant_message, pass_message, fd_messages;
    int fd_passes = 0;
    // Every pass (the coarse one too) converges on the window of its
    // accepted steps, unless that rule is off (Ceres's own tolerances).
    auto converge_on_window = [&](ProgressCallback* callback, const SpecimenCost* pass_cost_function) {
      if (options.function_tolerance_window > 0)
        callback->ConvergeOnWindow({options.function_tolerance_window, options.function_tolerance,
                                    options.function_tolerance_variance,
                                    std::max(1, fit.num_residuals() - n)},
                                   options.function_tolerance_autocorrelation ? pass_cost_function : nullptr,
                                   at_noise_cost);
    };
    // A pass before the full ones (the iDisp pass, the coarse pass), with
    // its own callback: its iterations and steps count with the start's.
    auto solve_first_pass = [&](const ceres::Solver::Options& pass_options, ceres::Problem* pass_problem,
                                ProgressCallback* callback, ceres::Solver::Summary* pass_summary) {
      ceres::Solver::Options o = pass_options;
      o.callbacks = {callback};
      ceres::Solve(o, pass_problem, pass_summary);
      const int pass_iterations = static_cast<int>(pass_summary->iterations.size());
      iterations += pass_iterations;
      successful += pass_summary->num_successful_steps;
      unsuccessful += pass_summary->num_unsuccessful_steps;
      return pass_iterations;
    };
    std::string offset_message;
    const ParameterVector offsets = at_start.IdispsOnly();
    if (!project && options.offset_pass_iterations > 0 && offsets.num_free() > 0 && offsets.num_free() < n) {
      // The iDisp pass: the fit's objective over the free iDisps alone, the
      // tissue at this start's values; the full passes go on from its end
      // point when its solution is usable.
      std::vector<double> uo = offsets.FreeUnknowns();
      SpecimenCost offset_cost(fit, offsets, options);
      ceres::Problem offset_problem(po);
      add_bounded_by(&offset_problem, &offset_cost, uo.data(), offsets.LowerUnknowns(), offsets.UpperUnknowns());
      offset_cost.set_directional_line_search(options.line_search_gradient == "directional");
      offset_cost.set_freeze_bound_columns(options.freeze_bound_columns);
      offset_cost.RequireFiniteDifferenceJacobian();
      ceres::Solver::Options oo = so;
      oo.max_num_iterations = std::min(options.offset_pass_iterations, options.max_iterations);
      oo.line_search_interpolation_type = interpolation;
      ProgressCallback callback(options.progress, s, fit, 0, &r);
      // Converged on the first accepted step that gains less than the
      // window's tolerances (a window of one step: the cost of iDisps alone
      // is nearly quadratic, its first Gauss-Newton step lands at the
      // minimum to 1e-5 of the cost on the shipped specimens).
      if (options.function_tolerance_window > 0)
        callback.ConvergeOnWindow({1, options.function_tolerance, options.function_tolerance_variance,
                                   std::max(1, fit.num_residuals() - offsets.num_free())},
                                  options.function_tolerance_autocorrelation ? &offset_cost : nullptr, at_noise_cost);
      const long offset_before = fit.simulations();
      ceres::Solver::Summary offset_summary;
      r.offset_iterations = solve_first_pass(oo, &offset_problem, &callback, &offset_summary);
      r.offset_simulations = fit.simulations() - offset_before;
      const bool usable = offset_summary.IsSolutionUsable();
      if (usable) {
        r.offset_cost = std::min(offset_summary.initial_cost, callback.lowest_accepted());
        // Back into the full unknowns: the iDisps' (linear) unknowns by spec.
        const std::vector<int>& full = initial.free_indices();
        const std::vector<int>& sub = offsets.free_indices();
        for (size_t j = 0; j < sub.size(); ++j)
          for (size_t k = 0; k < full.size(); ++k)
            if (full[k] == sub[j]) x[k] = uo[j];
      }
      offset_message = "iDisp pass: " + (callback.converged() ? callback.message() : offset_summary.message) +
                       (usable ? "; " : " (not usable: the full passes begin at the start); ");
    }
    std::string coarse_message;
    if (coarse_fit) {
      // The coarse pass: the same solve on the coarse objective (finite-
      // difference Jacobians whatever FitOptions::jacobian says), from the
      // start to its window's convergence; the fine passes go on from its
      // end point when its solution is usable, else from the start.
      const long coarse_before = coarse_fit->simulations();
      std::vector<double> uc = x;
      auto coarse_cost_function = std::make_unique<SpecimenCost>(*coarse_fit, x_parameters, options, x_projected);
      SpecimenCost* coarse_cost = coarse_cost_function.get();
      ceres::Problem coarse_problem(po);
      add_bounded_by(&coarse_problem, coarse_cost, uc.data(), x_lower, x_upper);
      coarse_cost->set_directional_line_search(options.line_search_gradient == "directional");
      coarse_cost->set_freeze_bound_columns(options.freeze_bound_columns);
      coarse_cost->RequireFiniteDifferenceJacobian();
      so.line_search_interpolation_type = interpolation;
      ProgressCallback callback(options.progress, s, fit, 0, &r, coarse_fit.get(), true);
      converge_on_window(&callback, coarse_cost);
      ceres::Solver::Summary coarse_summary;
      r.coarse_iterations = solve_first_pass(so, &coarse_problem, &callback, &coarse_summary);
      r.coarse_simulations = coarse_fit->simulations() - coarse_before;
      const bool usable = coarse_summary.IsSolutionUsable();
      if (usable) {
        r.coarse_cost = std::min(coarse_summary.initial_cost, callback.lowest_accepted());
        x = uc;
      }
      char head[64];
      std::snprintf(head, sizeof(head), "coarse pass (h x %d): ", options.coarse_step_factor);
      coarse_message = head + (callback.converged() ? callback.message() : coarse_summary.message) +
                       (usable ? "; " : " (not usable: the fine passes begin at the start); ");
    }
    for (int pass = 0;; ++pass) {
      so.max_num_iterations = options.max_iterations - iterations;
      if (so.max_num_iterations <= 0) break;
      cost->set_secant(secant_phase);
      cost->set_tangent(tangent_phase);
      cost->set_directional_line_search(options.line_search_gradient == "directional");
      cost->set_freeze_bound_columns(options.freeze_bound_columns);
      cost->RequireFiniteDifferenceJacobian();
      // A secant pass's line search interpolates costs only (a trial
      // point's Jacobian would cost simulations for a gradient that is
      // itself a secant estimate).
      so.line_search_interpolation_type = secant_phase ? ceres::QUADRATIC : interpolation;
      ProgressCallback callback(options.progress, s, fit, iterations, &r, coarse_fit.get());
      // A secant pass that gains less per a Jacobian's worth of simulations
      // than secant_min_gain hands over (a long curved valley, where the
      // secant model mispredicts its steps).
      if (secant_phase) {
        // One finite-difference Jacobian's simulations (EvaluateAtPoints:
        // an iDisp's probe simulates its own trial only).
        long jacobian_simulations = 0;
        for (int i : x_parameters.free_indices())
          jacobian_simulations += i < FieldElementParameters::kCount ? fit.num_trials() : 1;
        callback.EndOnStall(jacobian_simulations, options.secant_min_gain);
      }
      converge_on_window(&callback, cost);
      // A tangent pass hands over once its fit RMSE is within
      // tangent_handover_ratio x the noise floor.
      if (tangent_phase && options.tangent_handover_ratio > 0 && std::isfinite(summary.noise_floor)) {
        char why[128];
        std::snprintf(why, sizeof(why), "fit RMSE within %.3g x the noise floor (%.3g mm)",
                      options.tangent_handover_ratio,
                      units::MToMm(options.tangent_handover_ratio * summary.noise_floor));
        callback.EndAtOrBelow(CostAtFloorRatio(options.tangent_handover_ratio), why);
      }
      so.callbacks.clear();
      so.callbacks.push_back(&callback);
      const std::vector<double> x_before = x;
      ceres::Solver::Summary pass_summary;
      ceres::Solve(so, &problem, &pass_summary);
      if (pass > 0 && !pass_summary.IsSolutionUsable()) {
        x = x_before;  // keep the last usable pass
        break;
      }
      ++passes;
      iterations += static_cast<int>(pass_summary.iterations.size());
      successful += pass_summary.num_successful_steps;
      unsuccessful += pass_summary.num_unsuccessful_steps;
      const double before = pass == 0 ? pass_summary.initial_cost : pass_cost;
      ss = pass_summary;
      // The cost at the parameters Ceres returns: its lowest accepted one.
      // (Summary::final_cost is the lowest cost of any iteration, a
      // rejected candidate's included, which with the function tolerance
      // off can be a hair below the returned point's.)
      pass_cost = std::min(before, callback.lowest_accepted());
      // Converged: on Ceres's tolerances, or on the window of accepted steps.
      pass_converged = ss.termination_type == ceres::CONVERGENCE || callback.converged();
      pass_message = callback.converged() ? callback.message() : ss.message;
      if (!ss.IsSolutionUsable()) break;
      const bool gained = before - pass_cost > options.restart_min_gain * before;
      if (secant_phase) {
        secant_message += "secant pass: " + pass_message + "; ";
        if (!gained || !pass_converged) secant_phase = false;
        continue;
      }
      if (tangent_phase) {
        tangent_message += "tangent pass: " + pass_message;
        if (!pass_converged) break;
        const bool handed_over = callback.ended_at_cost();
        if (!handed_over && std::isfinite(summary.noise_floor) &&
            FitRmse(pass_cost) <= options.extra_start_noise_ratio * summary.noise_floor)
          break;
        char why[96];
        if (handed_over)
          std::snprintf(why, sizeof(why), "; finite differences from there; ");
        else
          std::snprintf(why, sizeof(why), "; above %.3g x the noise floor: finite differences; ",
                        options.extra_start_noise_ratio);
        tangent_message += why;
        tangent_phase = false;
        continue;
      }
      ++fd_passes;
      fd_messages += (fd_messages.empty() ? "" : "; ") + ("pass " + std::to_string(passes) + ": ") + pass_message;
      if (!pass_converged) break;
      if (fd_passes > options.restarts || (fd_passes > 1 && !gained)) break;
      // A pass that the window ended at the noise floor has nothing left
      // to find nearby: no restart (FitOptions::restarts).
      if (options.restart_only_above_noise && callback.converged() && std::isfinite(summary.noise_floor) &&
          FitRmse(pass_cost) <= options.extra_start_noise_ratio * summary.noise_floor)
        break;
    }
    // The covariance's Jacobian: finite differences.
    cost->set_secant(false);
    cost->set_directional_line_search(false);
    cost->set_freeze_bound_columns(false);
    r.frozen_columns = cost->frozen_columns();
    r.iterations = iterations;
    r.passes = passes;
    r.successful_steps = successful;
    r.unsuccessful_steps = unsuccessful;
    r.residual_evaluations = cost->residual_evaluations();
    r.jacobian_evaluations = cost->jacobian_evaluations();
    r.secant_evaluations = cost->secant_evaluations();
    r.directional_evaluations = cost->directional_evaluations();
    r.jacobian_cache_hits = cost->jacobian_cache_hits();
    r.residual_cache_hits = cost->residual_cache_hits();
    r.tangent_fallbacks = cost->tangent_fallbacks();
    r.probe_retries = cost->probe_retries();
    r.tangent_jacobians = cost->tangent_jacobians();
    r.simulations = fit.simulations() - sims_before;
    // Back into the full unknowns; the projected iDisps are those of the
    // point the passes ended at (u = iDisp / 1 mm).
    for (size_t j = 0; j < x_of.size(); ++j) u[x_of[j]] = x[j];
    std::string projection_message;
    if (project) {
      std::vector<double> idisp_mm;
      if (cost->ProjectedIdisps(x, &idisp_mm)) {
        for (int k = 0; k < n; ++k) {
          const int i = initial.free_indices()[k];
          if (i >= FieldElementParameters::kCount) u[k] = idisp_mm.at(i - FieldElementParameters::kCount);
        }
      } else if (ss.IsSolutionUsable()) {
        // Every point Ceres returns was evaluated by this cost; kept as a
        // check, never silent.
        projection_message = "; the end point's projected iDisps are unknown: the start's are kept";
      }
    }
    r.unknowns = u;
    // An unusable start has no cost (Ceres reports an initial cost of -1
    // when the start point's first evaluation fails).
    r.cost = ss.IsSolutionUsable() ? pass_cost : NAN;
    r.message = offset_message + coarse_message + secant_message + tangent_message +
                (fd_messages.empty() ? (tangent_message.empty() ? pass_message : "") : fd_messages) +
                projection_message;
    r.converged = ss.IsSolutionUsable() && pass_converged;
    r.usable = ss.IsSolutionUsable();
    summary.starts.push_back(r);
    if (r.usable && (best < 0 || r.cost < summary.starts[best].cost)) best = s;
  }
  if (best < 0) {
    summary.termination = FitTermination::kFailed;
    summary.message = "no start gave a usable solution: " + summary.starts.front().message;
    summary.trials = summary.initial_trials;
    summary.final_cost = summary.initial_cost;
    undetermined_without_covariance();
    count_simulations();
    stamp_wall_time();
    return summary;
  }
  summary.termination =
      summary.starts[best].converged ? FitTermination::kConverged : FitTermination::kNoConvergence;
  summary.message = summary.starts[best].message;
  summary.iterations = summary.starts[best].iterations;
  {
    // The near-optimal set: every usable start within near_optimal_factor of
    // the best cost (the thesis's "several near-optimal solutions", 5.2.1).
    const auto& free = initial.free_indices();
    summary.near_optimal_min.assign(n, INFINITY);
    summary.near_optimal_max.assign(n, -INFINITY);
    for (const StartResult& r : summary.starts) {
      if (!r.usable || !(r.cost <= options.near_optimal_factor * summary.starts[best].cost)) continue;
      ++summary.near_optimal_starts;
      ParameterVector pv = initial;
      pv.SetFreeUnknowns(r.unknowns.data());
      for (int k = 0; k < n; ++k) {
        const double v = pv.specs()[free[k]].value;
        summary.near_optimal_min[k] = std::min(summary.near_optimal_min[k], v);
        summary.near_optimal_max[k] = std::max(summary.near_optimal_max[k], v);
      }
    }
  }
  std::vector<double> u_best = summary.starts[best].unknowns;
  summary.final_parameters.SetFreeUnknowns(u_best.data());
  for (const ParameterSpec& s : summary.final_parameters.specs()) {
    const double tol = 1e-6 * std::max(1.0, std::abs(s.upper - s.lower));
    summary.at_bound.push_back(!s.frozen && (s.value - s.lower < tol || s.upper - s.value < tol));
  }
  evaluate_all(summary.final_parameters, &summary.trials, &summary.final_cost);
  // The validation check. The intervals below are local (the curvature at
  // the fit's minimum). A set that fits its trials at the noise but misses
  // the validation trials by far more sits in one of several minima of the
  // fit trials' cost (the thesis's "several near-optimal solutions", 5.2.1),
  // which the curvature cannot show: then no parameter is determined by the
  // fit trials alone.
  {
    double fit_ratio = 0.0, validation_ratio = 0.0;
    bool any_validation = false;
    for (const TrialFit& t : summary.trials) {
      const double q = t.ok && t.noise_floor > 0 ? t.rmse / t.noise_floor : INFINITY;
      double& worst = t.role == "fit" ? fit_ratio : validation_ratio;
      worst = std::max(worst, q);
      any_validation |= t.role == "validate";
    }
    summary.fit_noise_ratio = fit_ratio;
    summary.validation_ratio_limit = options.validation_noise_ratio;
    if (any_validation) {
      summary.validation_noise_ratio = validation_ratio;
      summary.validation_consistent =
          !(validation_ratio > options.validation_noise_ratio * std::max(1.0, fit_ratio));
    }
  }

  if (options.compute_covariance) {
    // Jacobian at the optimum: central differences of covariance_step, or
    // (covariance_step = 0) the best start's last forward-difference one.
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    const int m = fit.num_residuals();
    std::vector<double> r(m), jac(static_cast<size_t>(m) * n);
    bool jacobian_ok = false;
    std::unique_ptr<FixedJacobianCost> fixed;
    // The fit trials' residuals at scaled unknowns v about the optimum (the
    // linearity check's interval ends, in parallel there): a trial whose
    // inputs v leaves at the optimum's gets its residuals r there
    // (EvaluateAtPoints; r is set below before the check runs).
    auto residuals = [&](const std::vector<double>& v, double* out) {
      std::vector<std::vector<double>> res{r};
      std::vector<char> ok;
      EvaluateAtPoints(fit, summary.final_parameters, {u_best, v}, 0, true, 1, &res, &ok);
      std::copy(res[1].begin(), res[1].end(), out);
      return ok[1] != 0;
    };
    if (options.covariance_step > 0.0) {
      jacobian_ok = CentralJacobian(fit, summary.final_parameters, u_best, lower, upper,
                                    options.covariance_step, options.Threads(), &r, &jac);
      fixed = std::make_unique<FixedJacobianCost>(r, jac, n);
      problem.AddResidualBlock(fixed.get(), nullptr, u_best.data());
    } else {
      SpecimenCost* cost = costs[best].get();
      problem.AddResidualBlock(cost, nullptr, u_best.data());
      const double* x[] = {u_best.data()};
      double* jp[] = {jac.data()};
      jacobian_ok = cost->Evaluate(x, r.data(), jp);
    }
    if (!jacobian_ok) {
      summary.covariance_message = "the simulation failed at the optimum's finite differences";
    } else {
      const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
          J(jac.data(), m, n);
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
      summary.singular_values = svd.singularValues();
      const double smax = svd.singularValues()(0);
      const auto& specs = summary.final_parameters.specs();
      const auto& free = summary.final_parameters.free_indices();
      for (int k = 0; k < n; ++k) {
        const double s = svd.singularValues()(k);
        if (smax > 0 && s / smax < 1e-4) {
          std::string dir;
          const Eigen::VectorXd v = svd.matrixV().col(k);
          for (int i = 0; i < n; ++i)
            if (std::abs(v(i)) > 0.2) {
              char buf[96];
              std::snprintf(buf, sizeof(buf), "%s%+.2f %s", dir.empty() ? "" : " ", v(i),
                            specs[free[i]].name.c_str());
              dir += buf;
            }
          char head[64];
          std::snprintf(head, sizeof(head), "sigma/sigma_max = %.1e along:", s / smax);
          summary.flat_directions.push_back(std::string(head) + " " + dir);
        }
      }
      ceres::Covariance::Options co;
      co.algorithm_type = ceres::DENSE_SVD;
      co.null_space_rank = -1;
      co.min_reciprocal_condition_number = 1e-14;
      co.apply_loss_function = false;
      ceres::Covariance covariance(co);
      std::vector<std::pair<const double*, const double*>> blocks = {{u_best.data(), u_best.data()}};
      // The residuals are correlated (the 10 Hz filter of the preprocessing
      // spreads each noise sample over ~5 samples), so m residuals carry
      // fewer independent ones: inflate by 1 + 2 sum_k w_k rho_k (Bartlett
      // weights, lags up to kAutocorrelationMaxLag, pooled over the trials).
      summary.variance_inflation = fit.AutocorrelationFactor(r.data());
      if (!std::isfinite(summary.variance_inflation)) {
        summary.covariance_message = "the residuals at the optimum are not finite";
      } else if (covariance.Compute(blocks, &problem)) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(n, n);
        covariance.GetCovarianceBlock(u_best.data(), u_best.data(), c.data());
        const double dof = std::max(1, m - n);
        const double s2 = 2.0 * summary.final_cost / dof;  // residual variance, mm^2
        summary.covariance = s2 * summary.variance_inflation * c;
        summary.covariance_ok = true;
        summary.correlation = Eigen::MatrixXd::Zero(n, n);
        for (int i = 0; i < n; ++i) summary.standard_error.push_back(std::sqrt(std::max(0.0, summary.covariance(i, i))));
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j) {
            const double si = summary.standard_error[i], sj = summary.standard_error[j];
            summary.correlation(i, j) = si > 0 && sj > 0 ? summary.covariance(i, j) / (si * sj) : 0.0;
          }
        // Directions the pseudo-inverse dropped have variance at least
        // s^2 rho / sigma_c^2, not 0 (calibrate/covariance_floor.h): the
        // standard errors of the parameters sharing them are floored there
        // (2R lateral wide's K_theta_z, along a direction at 5.6e-8
        // sigma_max, had 0.096). The correlations stay the pseudo-inverse's.
        ApplyDroppedDirectionFloor(svd.singularValues(), svd.matrixV(), co.min_reciprocal_condition_number,
                                   s2 * summary.variance_inflation, &summary.standard_error);
        for (int i = 0; i < n; ++i)
          for (int j = i + 1; j < n; ++j)
            if (std::abs(summary.correlation(i, j)) > 0.95) {
              char buf[160];
              std::snprintf(buf, sizeof(buf), "%s ~ %s: %+.3f", specs[free[i]].name.c_str(),
                            specs[free[j]].name.c_str(), summary.correlation(i, j));
              summary.correlated_pairs.push_back(buf);
            }
        // Undetermined: sigma_u > 1, i.e. a 95 % interval wider than a factor
        // e^(+-1.96) ~ 7 on a log-scaled parameter or +-1.96 mm on an iDisp
        // ("wide"); or one of a pair with |corr| > 0.95 (the data fix a
        // combination, not each: the thesis's K_theta-T_z trade-off;
        // "correlated"); or near-optimal starts spread wider than the
        // interval, 2 x 1.96 sigma_u ("near-optimal spread"); or a share
        // above 0.3 of a flat direction, sigma / sigma_max < 1e-4 (listed
        // in flat_directions with its shares above 0.2; below 1e-7 the
        // pseudo-inverse drops it, and the standard errors are floored
        // there, calibrate/covariance_floor.h) ("flat"); or
        // every parameter when the validation check fails ("validation"), or
        // when fewer than confirming_starts starts end near-optimal
        // ("unconfirmed": other minima at the same cost are not excluded);
        // or the curves at the interval's ends are not what the linear
        // model predicts ("nonlinear", FitOptions::linearity_factor); or it
        // ended on one of its bounds ("at bound": the fit's minimum is the
        // bound's, its interval is cut there and the linearity check cannot
        // look past it, and starts that agree on it agree on the bound;
        // session 23, the 14L nightly twin with wider start draws: T_r on
        // its lower bound, 0.40 N*mm/deg against the truth's 4.67, confirmed
        // by two starts and passed by the check's one end inside the bounds).
        std::vector<std::string> reasons(n);
        for (int i = 0; i < n; ++i) {
          bool flat = false;
          for (int k = 0; k < n; ++k)
            if (smax > 0 && svd.singularValues()(k) / smax < 1e-4 && std::abs(svd.matrixV()(i, k)) > 0.3)
              flat = true;
          bool paired = false;
          for (int j = 0; j < n; ++j)
            if (j != i && std::abs(summary.correlation(i, j)) > 0.95) paired = true;
          // Or the near-optimal starts disagree by more than the 95 %
          // interval: the local curvature understates the valley.
          bool spread = false;
          if (summary.near_optimal_starts > 1) {
            const double lo = summary.near_optimal_min[i], hi = summary.near_optimal_max[i];
            const double width = specs[free[i]].log_scaled ? std::log(hi / lo) : hi - lo;
            spread = width > 2.0 * 1.96 * summary.standard_error[i];
          }
          std::string why;
          for (const auto& [on, reason] : {std::pair<bool, const char*>{flat, "flat"},
                                           {paired, "correlated"},
                                           {spread, "near-optimal spread"},
                                           {summary.standard_error[i] > 1.0, "wide"},
                                           {!summary.validation_consistent, "validation"},
                                           {summary.near_optimal_starts < options.confirming_starts,
                                            "unconfirmed"},
                                           {summary.at_bound.at(free[i]), "at bound"}})
            if (on) why += std::string(why.empty() ? "" : ", ") + reason;
          reasons[i] = why;
        }
        summary.linearity_low.assign(n, NAN);
        summary.linearity_high.assign(n, NAN);
        if (options.linearity_factor > 0 &&
            std::any_of(reasons.begin(), reasons.end(), [](const std::string& w) { return w.empty(); })) {
          std::vector<bool> checked(n);
          for (int i = 0; i < n; ++i) checked[i] = reasons[i].empty();
          const LinearityRatios q = CheckLinearity(residuals, r, jac, u_best, lower, upper,
                                                   summary.standard_error, checked, options.Threads());
          summary.linearity_low = q.low;
          summary.linearity_high = q.high;
          const double f = options.linearity_factor;
          for (int i = 0; i < n; ++i) {
            if (!checked[i]) continue;
            for (double ratio : {q.low[i], q.high[i]})
              if (!std::isnan(ratio) && !(ratio >= 1.0 / f && ratio <= f)) reasons[i] = "nonlinear";
          }
        }
        for (int i = 0; i < n; ++i)
          if (!reasons[i].empty()) {
            summary.undetermined.push_back(specs[free[i]].name);
            summary.undetermined_reason.push_back(reasons[i]);
          }
      } else {
        summary.covariance_message = "ceres::Covariance could not be computed";
      }
    }
    // Profile along the K_theta-T_z trade-off.
    int ik = -1, it = -1;
    const auto& free = summary.final_parameters.free_indices();
    for (int k = 0; k < n; ++k) {
      if (free[k] == 0) ik = k;  // k_theta
      if (free[k] == 8) it = k;  // t_z
    }
    if (options.profile_points > 0 && ik >= 0 && it >= 0 && summary.covariance_ok) {
      Eigen::Matrix2d c2;
      c2 << summary.covariance(ik, ik), summary.covariance(ik, it), summary.covariance(it, ik),
          summary.covariance(it, it);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(c2);
      Eigen::Vector2d dir = es.eigenvectors().col(1);
      if (dir(0) < 0) dir = -dir;
      // Span +-ln 2 along the trade-off (a factor 2 on K_theta), as the
      // thesis's "doubling of one factor" (5.2.1).
      const double span = std::log(2.0) / std::max(1e-12, std::abs(dir(0)));
      const int np = options.profile_points;
      summary.profile_k_theta_factor.assign(np, NAN);
      summary.profile_t_z_factor.assign(np, NAN);
      summary.profile_cost.assign(np, NAN);
      std::vector<std::vector<double>> points(np, u_best), r;
      for (int p = 0; p < np; ++p) {
        const double s = np == 1 ? 0.0 : -span + 2.0 * span * p / (np - 1);
        points[p][ik] += s * dir(0);
        points[p][it] += s * dir(1);
        // The factors of the values simulated (SetFreeUnknowns clamps a
        // point to the bounds).
        ParameterVector pv = summary.final_parameters;
        pv.SetFreeUnknowns(points[p].data());
        summary.profile_k_theta_factor[p] =
            pv.specs()[free[ik]].value / summary.final_parameters.specs()[free[ik]].value;
        summary.profile_t_z_factor[p] =
            pv.specs()[free[it]].value / summary.final_parameters.specs()[free[it]].value;
      }
      std::vector<char> ok;
      EvaluateAtPoints(fit, summary.final_parameters, points, -1, false, options.Threads(), &r,
                       &ok);
      for (int p = 0; p < np; ++p) summary.profile_cost[p] = ok[p] ? HalfSumOfSquares(r[p]) : NAN;
    }
  }
  undetermined_without_covariance();
  count_simulations();
  stamp_wall_time();
  return summary;
}

}  // namespace tessera
