#include "calibrate/indentation_fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/units.h"
#include "fixtures/load_profile.h"

namespace tessera {
namespace {

// Step of the bracket search in ln k: a factor e^2 = 7.4 of k, about
// e^(2 / 3.25) = 1.85 of the depth at e = 2.25.
constexpr double kBracketStep = 2.0;

}  // namespace

const char* IndentationFitTerminationName(IndentationFitTermination t) {
  switch (t) {
    case IndentationFitTermination::kConverged:
      return "converged";
    case IndentationFitTermination::kOutOfBounds:
      return "out of bounds";
    case IndentationFitTermination::kNoConvergence:
      return "no convergence";
  }
  return "no convergence";
}

IndentationFitSummary FitContactStiffnessToDepth(const IndentationRig& rig, const LoadProfile& load,
                                                 double measured_depth,
                                                 const IndentationFitOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  if (!(measured_depth > 0.0 && measured_depth < rig.DepthLimit()))
    throw std::invalid_argument(
        "FitContactStiffnessToDepth: the measured depth must be in (0, min(thickness, radius))");
  if (!(options.depth_tolerance > 0.0 && options.depth_tolerance < 0.1) ||
      options.max_simulations < 2)
    throw std::invalid_argument(
        "FitContactStiffnessToDepth: depth_tolerance must be in (0, 0.1), max_simulations >= 2");
  const double e = rig.contact.exponent;
  const double u_min = std::log(units::ContactStiffnessFromNPerMmPow(options.stiffness_min_N_per_mm_pow, e));
  const double u_max = std::log(units::ContactStiffnessFromNPerMmPow(options.stiffness_max_N_per_mm_pow, e));
  if (!(options.stiffness_min_N_per_mm_pow > 0.0 && u_min < u_max && std::isfinite(u_max)))
    throw std::invalid_argument("FitContactStiffnessToDepth: need 0 < stiffness_min < stiffness_max");
  ValidateIndentationTrial(rig, load, options.simulation);  // throws before any run
  // A depth measured at no load says nothing of the stiffness (and a run
  // that ends unloaded ends at no depth, which would count as too soft).
  if (!(CommandedForce(load, load.duration) > 0.0))
    throw std::invalid_argument("FitContactStiffnessToDepth: the load must be > 0 at the profile's end");

  IndentationFitSummary sum;
  sum.exponent = e;
  sum.measured_depth = measured_depth;
  sum.final_depth = NAN;
  // f(u) = ln(depth / measured); a run that does not complete counts as too
  // soft (+infinity).
  struct Point {
    double u, f, depth;
  };
  // The runs that did not complete, for the message of a fit that fails
  // (all of them leaving the model's range says why better than the bound).
  int failed_runs = 0;
  std::string last_failure;
  auto run = [&](double u) -> Point {
    IndentationRig r = rig;
    r.contact.stiffness = std::exp(u);
    const IndentationResult result = RunIndentationTrial(r, load, options.simulation);
    ++sum.simulations;
    if (!result.summary.ok()) {
      ++failed_runs;
      char k[96];
      std::snprintf(k, sizeof(k), "k = %.4g N/mm^%g: ", units::ContactStiffnessToNPerMmPow(r.contact.stiffness, e),
                    e);
      last_failure = k + result.summary.message;
    }
    // The depth at the profile's end (the run's end state, not the output
    // grid's last multiple of the period).
    if (!result.summary.ok() || !(result.summary.end_depth > 0.0)) return {u, INFINITY, NAN};
    const double depth = result.summary.end_depth;
    return {u, std::log(depth / measured_depth), depth};
  };
  auto converged = [&](const Point& p) {
    return std::isfinite(p.f) && std::abs(p.depth / measured_depth - 1.0) <= options.depth_tolerance;
  };
  Point best{0.0, INFINITY, NAN};
  auto keep = [&](const Point& p) {
    if (std::abs(p.f) < std::abs(best.f) || !std::isfinite(best.f)) best = p;
  };
  auto finish = [&](IndentationFitTermination why, const std::string& message) {
    sum.termination = why;
    sum.message = message;
    if (why != IndentationFitTermination::kConverged && failed_runs > 0)
      sum.message += "; " + std::to_string(failed_runs) + " of " + std::to_string(sum.simulations) +
                     " runs did not complete (the last, at " + last_failure + ")";
    sum.stiffness = std::exp(best.u);
    sum.final_depth = best.depth;
    sum.wall_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    return sum;
  };

  const double u0 = std::clamp(std::log(rig.contact.stiffness), u_min, u_max);
  sum.start_stiffness = std::exp(u0);
  Point a = run(u0);
  best = a;
  if (converged(a)) return finish(IndentationFitTermination::kConverged, "the start is within the tolerance");
  // Bracket: step towards the answer (f > 0: too deep, stiffer) until f
  // changes sign.
  Point b = a;
  const double direction = a.f > 0.0 ? 1.0 : -1.0;
  while ((b.f > 0.0) == (a.f > 0.0)) {
    if (sum.simulations >= options.max_simulations)
      return finish(IndentationFitTermination::kNoConvergence, "no bracket within max_simulations");
    const double at_bound = direction > 0 ? u_max : u_min;
    if (b.u == at_bound)
      return finish(IndentationFitTermination::kOutOfBounds,
                    std::string("the measured depth needs a stiffness ") +
                        (direction > 0 ? "above stiffness_max" : "below stiffness_min"));
    a = b;
    b = run(direction > 0 ? std::min(u_max, a.u + kBracketStep) : std::max(u_min, a.u - kBracketStep));
    keep(b);
    if (converged(b)) return finish(IndentationFitTermination::kConverged, "converged while bracketing");
  }
  // a and b bracket the root (f of opposite signs; a soft end may be +inf).
  int side = 0;  // Illinois: the end kept twice in a row has its f halved
  double fa = a.f, fb = b.f;
  while (sum.simulations < options.max_simulations) {
    double u;
    if (std::isfinite(fa) && std::isfinite(fb)) {
      u = (a.u * fb - b.u * fa) / (fb - fa);
    } else {
      u = 0.5 * (a.u + b.u);
    }
    const Point c = run(u);
    keep(c);
    if (converged(c)) return finish(IndentationFitTermination::kConverged, "converged");
    if ((c.f > 0.0) == (fa > 0.0)) {
      a = c;
      fa = c.f;
      if (side == -1 && std::isfinite(fb)) fb *= 0.5;
      side = -1;
    } else {
      b = c;
      fb = c.f;
      if (side == 1 && std::isfinite(fa)) fa *= 0.5;
      side = 1;
    }
  }
  return finish(IndentationFitTermination::kNoConvergence, "max_simulations reached");
}

}  // namespace tessera
