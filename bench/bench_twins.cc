// Benchmark: issue 4's "on synthetic twins (truth: the optimized sets, noise
// only), started from the thesis's initial set: sine RMSE within 10 % of the
// noise that survives the preprocessing".
//
// A noise-only twin is a shipped truth (specimens/truths/<name>.truth.yaml)
// with its withheld effects removed, synthesized with the truth's own seed.
// Each twin is fitted with the default FitOptions (from "initial"), one after
// the other on --threads threads. Printed per fit trial, the sine RMSE over
//   - the stated surviving noise: the truth's displacement noise through
//     the preprocessing's filter (SynthesisSummary::
//     surviving_displacement_noise, 0.00204 mm for the shipped truths);
//   - the realized noise: the RMSE of the truth's own set on the same data
//     (this noise realization, as the preprocessing leaves it, plus the
//     model's resampling error), the lowest a fit can be expected to reach;
//   - the fit's own noise-floor estimate (calibrate/noise_floor.h);
// and per validation (ramp) trial its RMSE over its noise floor. Also the
// simulations, wall time and final cost of each fit.
//
// Usage: bench_twins [--out DIR] [--threads N] [--offset-pass N]
//                    [--jacobian NAME] [--tangent-handover R]
//                    [--project-idisps on|off] [--freeze-bounds on|off]
//                    [--multistart-spread U] [NAME ...]
//   NAME: a truth in specimens/truths/ (default: the five with a sine trial:
//   11L-medial-wide 14L-lateral-narrow 2R-lateral-narrow 2R-lateral-wide
//   2R-medial-narrow). DIR (default /tmp/tessera_bench_twins) gets the
//   synthesized twins. Several minutes per twin on 2 cores.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "calibrate/fit.h"
#include "calibrate/fit_report.h"
#include "calibrate/parameter_vector.h"
#include "calibrate/specimen_objective.h"
#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"

int main(int argc, char** argv) {
  using namespace tessera;
  std::string out = "/tmp/tessera_bench_twins";
  int threads = 2, offset_pass = 0;
  FitOptions defaults;
  std::string jacobian = defaults.jacobian;
  double handover = defaults.tangent_handover_ratio;
  bool project_idisps = defaults.project_idisps;
  bool freeze_bounds = defaults.freeze_bound_columns;
  double spread = defaults.multistart_spread;
  std::vector<std::string> names;
  // on / off into *flag; false for another value.
  auto on_off = [](const char* option, const std::string& v, bool* flag) {
    if (v != "on" && v != "off") {
      std::fprintf(stderr, "%s must be on or off, got %s\n", option, v.c_str());
      return false;
    }
    *flag = v == "on";
    return true;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--offset-pass" && i + 1 < argc) offset_pass = std::atoi(argv[++i]);
    else if (a == "--jacobian" && i + 1 < argc) jacobian = argv[++i];
    else if (a == "--tangent-handover" && i + 1 < argc) handover = std::atof(argv[++i]);
    else if (a == "--multistart-spread" && i + 1 < argc) spread = std::atof(argv[++i]);
    else if (a == "--project-idisps" && i + 1 < argc) {
      if (!on_off("--project-idisps", argv[++i], &project_idisps)) return 2;
    } else if (a == "--freeze-bounds" && i + 1 < argc) {
      if (!on_off("--freeze-bounds", argv[++i], &freeze_bounds)) return 2;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    } else names.push_back(a);
  }
  if (names.empty())
    names = {"11L-medial-wide", "14L-lateral-narrow", "2R-lateral-narrow", "2R-lateral-wide",
             "2R-medial-narrow"};
  constexpr double kMm = 1e3;  // m -> mm for printing
  std::printf("noise-only twins, default fit options%s, jacobian %s, tangent handover %g, iDisps %s, "
              "bound columns %s, multistart spread %g, %d threads; machine: 2 cores, 24 GiB\n",
              offset_pass > 0 ? (" with --offset-pass " + std::to_string(offset_pass)).c_str() : "",
              jacobian.c_str(), handover, project_idisps ? "projected" : "fitted",
              freeze_bounds ? "frozen" : "free", spread, threads);
  std::printf("%-20s %-18s %9s %8s %8s %8s %8s\n", "twin", "trial", "rmse_mm", "/stated", "/truth",
              "/floor", "role");
  int within_stated = 0, within_truth = 0, sines = 0;
  for (const std::string& name : names) {
    TruthDescription truth =
        LoadTruthYaml(std::string(TESSERA_SOURCE_DIR) + "/specimens/truths/" + name + ".truth.yaml");
    truth.effects.clear();  // noise only
    const SynthesisSummary synthesized = Synthesize(truth, out + "/" + name);
    if (!synthesized.ok) {
      std::printf("%s: synthesis failed: %s\n", name.c_str(), synthesized.message.c_str());
      return 1;
    }
    const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml(synthesized.specimen_yaml));

    // The truth's own RMSE per fit trial on these data.
    const SpecimenObjective objective(prepared, "fit", RigOptions{});
    std::vector<std::string> fit_trials;
    for (const ObjectiveTrial& t : objective.trials()) fit_trials.push_back(t.description->name);
    const ParameterVector truth_vector(SelectParameterSet(prepared.description, truth.parameter_set),
                                       fit_trials, {}, ParameterBounds{});
    std::vector<TrialEvaluation> at_truth;
    if (!objective.Evaluate(truth_vector.Tissue(), truth_vector.Idisp(), nullptr, &at_truth)) {
      std::printf("%s: the truth's simulation failed\n", name.c_str());
      return 1;
    }

    FitOptions o;
    o.threads = threads;
    o.offset_pass_iterations = offset_pass;
    o.project_idisps = project_idisps;
    o.freeze_bound_columns = freeze_bounds;
    o.multistart_spread = spread;
    o.jacobian = jacobian;
    o.tangent_handover_ratio = handover;
    const auto t0 = std::chrono::steady_clock::now();
    const FitSummary fit = FitSpecimen(prepared, o);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double stated = synthesized.surviving_displacement_noise;
    for (const TrialFit& t : fit.trials) {
      double truth_rmse = NAN;
      for (const TrialEvaluation& e : at_truth)
        if (e.trial == t.trial) truth_rmse = e.errors.rmse;
      const bool sine = t.role == "fit";
      if (sine) {
        ++sines;
        within_stated += t.rmse <= 1.1 * stated;
        within_truth += t.rmse <= 1.1 * truth_rmse;
      }
      char over_truth[16] = "-";  // the realized noise is computed for the fit trials
      if (sine) std::snprintf(over_truth, sizeof(over_truth), "%.3f", t.rmse / truth_rmse);
      std::printf("%-20s %-18s %9.6f %8.3f %8s %8.3f %8s\n", name.c_str(), t.trial.c_str(), t.rmse * kMm,
                  t.rmse / stated, over_truth, t.rmse / t.noise_floor, t.role.c_str());
    }
    std::printf("%-20s %ld simulations, %.0f s, cost %.4g -> %.6g mm^2, %zu start(s): %s\n",
                name.c_str(), fit.simulations, wall, fit.initial_cost, fit.final_cost,
                fit.starts.size(), FitTerminationName(fit.termination));
    std::fflush(stdout);
  }
  std::printf("sine trials within 10 %%: %d of %d against the stated noise, %d of %d against the "
              "truth's own RMSE\n",
              within_stated, sines, within_truth, sines);
  return 0;
}
