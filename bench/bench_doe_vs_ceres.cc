// Benchmark: the thesis's design-of-experiments calibration (32-run
// resolution IV screening + central composite designs, calibrate/
// design_of_experiments.h) against the Ceres fit (calibrate/fit.h), both from
// the specimen's "initial" parameter set on its "fit" trials. Prints each
// method's final RMS of the displacement residuals (mm) and the number of
// trial simulations it needed. Thesis baseline to beat: Ceres with <= 1/5 of
// the DOE's simulations at equal or lower RMS.
//
// Usage: bench_doe_vs_ceres [SPECIMEN.yaml] [--time-step S] [--quick]
//                           [--threads N] [--no-ceres] [--no-doe] [--verbose]
//                           [--failure-penalty MM] [--max-rounds N] [--lean]
//                           [--line-search cubic|quadratic|bisection]
//   --lean: the DOE without the thesis's 155-run first CCD.
//   --quick: at most 2 DOE rounds and 10 Ceres iterations, no covariance.
// A 20 s sine trial costs ~1-1.5 s at the default step (0.01 s): the full run
// takes several minutes.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "calibrate/design_of_experiments.h"
#include "calibrate/fit.h"
#include "calibrate/fit_report.h"
#include "calibrate/parameter_vector.h"
#include "calibrate/specimen_objective.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"

int main(int argc, char** argv) {
  using namespace tessera;
  std::string file = std::string(TESSERA_SOURCE_DIR) + "/specimens/2R-lateral-narrow.yaml";
  RigOptions rig;
  bool quick = false, run_ceres = true, run_doe = true, verbose = false, lean = false;
  std::string line_search;
  int threads = 2, max_rounds = 0;
  double penalty = NAN;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--time-step" && i + 1 < argc) rig.time_step = std::atof(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--failure-penalty" && i + 1 < argc) penalty = std::atof(argv[++i]);
    else if (a == "--max-rounds" && i + 1 < argc) max_rounds = std::atoi(argv[++i]);
    else if (a == "--quick") quick = true;
    else if (a == "--lean") lean = true;
    else if (a == "--line-search" && i + 1 < argc) line_search = argv[++i];
    else if (a == "--no-ceres") run_ceres = false;
    else if (a == "--no-doe") run_doe = false;
    else if (a == "--verbose") verbose = true;
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    } else file = a;
  }
  const PreparedSpecimen specimen = PrepareSpecimen(LoadSpecimenYaml(file));
  const SpecimenObjective objective(specimen, "fit", rig);
  std::vector<std::string> trials;
  for (const ObjectiveTrial& t : objective.trials()) trials.push_back(t.description->name);
  const ParameterVector start(SelectParameterSet(specimen.description, "initial"), trials, {},
                              ParameterBounds{});
  std::printf("specimen %s: %d fit trial(s), %d residuals, %d unknowns, time step %g s, %d threads\n",
              specimen.description.name.c_str(), objective.num_trials(), objective.num_residuals(),
              start.num_free(), rig.time_step, threads);

  double doe_rms = NAN, ceres_rms = NAN;
  long doe_sims = 0, ceres_sims = 0;
  long ceres_sims_to_doe = -1;  // simulations until Ceres first matched the DOE's RMS
  double ceres_equivalents_to_doe = -1.0;  // the same in plain-simulation equivalents
  double doe_time = 0, ceres_time = 0;
  if (run_doe) {
    DoeOptions o = DoeOptions::Thesis(!lean);
    o.threads = threads;
    if (quick) o.max_rounds = 2;
    if (max_rounds > 0) o.max_rounds = max_rounds;
    if (std::isfinite(penalty)) o.failure_penalty = penalty;
    if (verbose)
      o.progress = [](int round, const std::string& stage, long evaluations, double best) {
        std::printf("  DOE round %d %-9s evaluations %4ld best RMS %.5f mm\n", round, stage.c_str(),
                    evaluations, best);
        std::fflush(stdout);
      };
    const DoeSummary s = RunThesisDoe(objective, start, o);
    for (const DoeRound& r : s.rounds) {
      std::printf("  round %d: %s, %d runs; CCD on", r.round, r.screening_design.c_str(),
                  r.screening_runs);
      for (int f : r.ccd_factors)
        std::printf(" %s(p=%.3g)", r.effects[f].name.c_str(), r.effects[f].p);
      std::printf(" [%s, %d runs]; surface %s%s; RMS %.5f -> %.5f mm (%.1f %%, best from %s), "
                  "%ld evaluations, %ld failed\n",
                  r.ccd_design.c_str(), r.ccd_runs, r.surface_ok ? "ok" : "FAILED",
                  r.stationary_point ? " (stationary)" : " (box)", r.rms_before, r.rms_after,
                  100.0 * r.improvement, r.best_from.c_str(), r.evaluations, r.failures);
    }
    std::printf("DOE:   %s (%s); RMS %.5f -> %.5f mm; %ld simulations (%ld evaluations, %ld failed); %.1f s\n",
                ToString(s.termination), s.message.c_str(), s.initial_rms, s.final_rms,
                s.simulations, s.evaluations, s.failures, s.wall_time);
    doe_rms = s.final_rms;
    doe_sims = s.simulations;
    doe_time = s.wall_time;
    if (verbose)
      for (const ParameterSpec& p : s.final_parameters.specs())
        std::printf("  %-34s %12.6g %s\n", p.name.c_str(), p.value, p.unit.c_str());
  }
  if (run_ceres) {
    FitOptions o;  // defaults, but the bench's step and threads
    o.rig = rig;
    o.threads = threads;
    if (!line_search.empty()) o.line_search_interpolation = line_search;
    if (quick) {
      o.max_iterations = 10;
      o.compute_covariance = false;
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (verbose)
      o.progress = [&](int s, int it, double cost, long simulations) {
        std::printf("  Ceres start %d iteration %2d cost %.6g, %ld simulations (%.1f s)\n", s, it,
                    cost, simulations,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        std::fflush(stdout);
      };
    const FitSummary s = FitSpecimen(specimen, o);
    ceres_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // cost = 1/2 sum r^2 (mm^2) over the fit trials' residuals.
    const double m = objective.num_residuals();
    ceres_rms = std::sqrt(2.0 * s.final_cost / m);
    ceres_sims = s.simulations;
    std::printf("Ceres: %s; RMS %.5f -> %.5f mm; %d iterations; %ld simulations "
                "(incl. validation%s); %.1f s\n",
                s.message.c_str(), std::sqrt(2.0 * s.initial_cost / m), ceres_rms, s.iterations,
                s.simulations, o.compute_covariance ? ", covariance and profile" : "", ceres_time);
    if (run_doe) {
      // The same count as `tessera doe`'s table: the fit's history, accepted
      // points only, every fit simulation up to the end of that iteration.
      // Tangent simulations count at their measured cost (equivalents).
      const SimulationsReached reached = SimulationsToReach(FitHistoryTsv(s), doe_rms);
      ceres_sims_to_doe = reached.simulations;
      ceres_equivalents_to_doe = reached.equivalents;
      if (ceres_sims_to_doe > 0)
        std::printf("Ceres reached the DOE's final RMS after %ld simulations, %ld with tangents, "
                    "%.0f equivalents (DOE / Ceres = %.1f)\n",
                    ceres_sims_to_doe, reached.tangent_simulations, reached.equivalents,
                    double(doe_sims) / reached.equivalents);
    }
  }
  std::printf("\n%-8s %14s %12s %10s\n", "method", "final_rms_mm", "simulations", "wall_s");
  if (run_doe) std::printf("%-8s %14.5f %12ld %10.1f\n", "DOE", doe_rms, doe_sims, doe_time);
  if (run_ceres) std::printf("%-8s %14.5f %12ld %10.1f\n", "Ceres", ceres_rms, ceres_sims, ceres_time);
  if (run_doe && run_ceres) {
    // The baseline: the simulations Ceres needs to reach the DOE's final RMS
    // (equal or lower) against the DOE's own, at most 1/5. Ceres's total
    // (it goes on to the noise floor) is printed above.
    const bool beats = ceres_sims_to_doe > 0 && ceres_equivalents_to_doe * 5 <= doe_sims;
    std::printf("Ceres needed %.0f simulation equivalents to reach the DOE's RMS, the DOE %ld: "
                "ratio %.3f; thesis baseline (<= 1/5 at <= RMS) %s\n",
                ceres_equivalents_to_doe, doe_sims,
                ceres_sims_to_doe > 0 ? ceres_equivalents_to_doe / std::max(1L, doe_sims) : NAN,
                beats ? "BEATEN" : "NOT beaten");
  }
  return 0;
}
