#include "calibrate/indentation_fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <ceres/ceres.h>

namespace tessera {
namespace {

// 1 mm^e in m^e is 1e-3^e: k [N/mm^e] = k [N/m^e] * 1e-3^e.
double PerMmPow(double exponent) { return std::pow(1e-3, exponent); }

struct DepthResidual {
  const IndentationRig* rig;
  const LoadProfile* load;
  const IndentationOptions* simulation;
  double measured_depth;
  int* simulations;

  bool operator()(const double* u, double* residual) const {
    IndentationRig r = *rig;
    r.contact.stiffness = std::exp(u[0]);
    const IndentationResult result = RunIndentationTrial(r, *load, *simulation);
    ++*simulations;
    if (!result.summary.ok() || result.series.depth.empty()) return false;
    const double depth = result.series.depth.back();
    if (!std::isfinite(depth)) return false;
    residual[0] = (depth - measured_depth) / measured_depth;
    return true;
  }
};

}  // namespace

const char* IndentationFitTerminationName(IndentationFitTermination t) {
  switch (t) {
    case IndentationFitTermination::kConverged:
      return "converged";
    case IndentationFitTermination::kNoConvergence:
      return "no convergence";
    case IndentationFitTermination::kFailed:
      return "failed";
  }
  return "failed";
}

IndentationFitSummary FitContactStiffnessToDepth(const IndentationRig& rig, const LoadProfile& load,
                                                 double measured_depth,
                                                 const IndentationFitOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  if (!(measured_depth > 0.0 &&
        measured_depth < std::min(rig.grid.thickness, rig.indenter_radius)))
    throw std::invalid_argument(
        "FitContactStiffnessToDepth: the measured depth must be in (0, min(thickness, radius))");
  if (!(options.depth_tolerance > 0.0 && options.depth_tolerance < 0.1) ||
      options.max_iterations < 1)
    throw std::invalid_argument(
        "FitContactStiffnessToDepth: depth_tolerance must be in (0, 0.1), max_iterations >= 1");
  const double e = rig.contact.exponent;
  const double k_min = options.stiffness_min > 0.0 ? options.stiffness_min : 1e-3 / PerMmPow(e);
  const double k_max = options.stiffness_max > 0.0 ? options.stiffness_max : 1e6 / PerMmPow(e);
  if (!(k_min < k_max) || !std::isfinite(k_max))
    throw std::invalid_argument("FitContactStiffnessToDepth: need 0 < stiffness_min < stiffness_max");
  // Throws for anything the simulation rejects, before the fit starts.
  std::string error;
  if (!options.simulation.IsValid(&error))
    throw std::invalid_argument("FitContactStiffnessToDepth: " + error);

  IndentationFitSummary sum;
  sum.exponent = e;
  sum.measured_depth = measured_depth;
  double u = std::log(std::clamp(rig.contact.stiffness, k_min, k_max));
  auto* functor =
      new DepthResidual{&rig, &load, &options.simulation, measured_depth, &sum.simulations};
  ceres::NumericDiffOptions diff;
  // A step of 1e-3 in ln k moves the depth by about 3e-4 relative: far
  // above the simulation's rounding, well inside its smooth range.
  diff.relative_step_size = 1e-3;
  ceres::Problem problem;
  problem.AddResidualBlock(
      new ceres::NumericDiffCostFunction<DepthResidual, ceres::CENTRAL, 1, 1>(
          functor, ceres::TAKE_OWNERSHIP, 1, diff),
      nullptr, &u);
  problem.SetParameterLowerBound(&u, 0, std::log(k_min));
  problem.SetParameterUpperBound(&u, 0, std::log(k_max));
  ceres::Solver::Options so;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.max_num_iterations = options.max_iterations;
  // Cost 0.5 r^2: at |r| = depth_tolerance it is 0.5 tolerance^2.
  so.function_tolerance = 0.0;
  so.gradient_tolerance = 0.0;
  so.parameter_tolerance = 1e-12;
  struct StopAtTolerance : ceres::IterationCallback {
    double tolerance;
    ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
      return std::sqrt(2.0 * s.cost) <= tolerance ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                                                  : ceres::SOLVER_CONTINUE;
    }
  } stop;
  stop.tolerance = options.depth_tolerance;
  so.callbacks.push_back(&stop);
  ceres::Solver::Summary ss;
  ceres::Solve(so, &problem, &ss);
  sum.iterations = static_cast<int>(ss.iterations.size());
  sum.stiffness = std::exp(u);
  // The depth at the answer, from its own run.
  IndentationRig at = rig;
  at.contact.stiffness = sum.stiffness;
  const IndentationResult final_run = RunIndentationTrial(at, load, options.simulation);
  ++sum.simulations;
  if (!final_run.summary.ok() || final_run.series.depth.empty()) {
    sum.termination = IndentationFitTermination::kFailed;
    sum.message = "the run at the fitted stiffness did not complete: " + final_run.summary.message;
  } else {
    sum.final_depth = final_run.series.depth.back();
    const double miss = std::abs(sum.final_depth - measured_depth) / measured_depth;
    if (miss <= options.depth_tolerance) {
      sum.termination = IndentationFitTermination::kConverged;
      sum.message = "the depth is within the tolerance of the measured one";
    } else {
      sum.termination = IndentationFitTermination::kNoConvergence;
      sum.message = "the depth misses the measured one by " + std::to_string(miss * 100.0) +
                    " % (Ceres: " + ss.message + ")";
    }
  }
  sum.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return sum;
}

}  // namespace tessera
