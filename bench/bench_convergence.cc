// Benchmark: time-step convergence of the v-block trials. For each specimen,
// runs its sine trial (optimized set) at the default step h and at h/8 and
// prints the RMS and max displacement difference (mm). Criterion (issue 2):
// RMS <= 0.01 mm at the default step.
// Usage: bench_convergence [--time-step S] [SPECIMEN.yaml ...]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "engine/units.h"
#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "modelled_specimens.h"

int main(int argc, char** argv) {
  using namespace tessera;
  double h = RigOptions{}.time_step;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--time-step" && i + 1 < argc) h = std::atof(argv[++i]);
    else files.push_back(a);
  }
  if (files.empty()) files = ModelledSpecimenFiles();
  std::printf("%-20s %-18s %10s %12s %12s\n", "specimen", "trial", "h_s", "rms_mm", "max_mm");
  for (const std::string& f : files) {
    const PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(f));
    const ParameterSet opt = SelectParameterSet(p.description, "optimized");
    RigOptions coarse, fine;
    coarse.time_step = h;
    fine.time_step = h / 8.0;
    // One alignment (at the coarse step) for both runs, so only the trial's
    // integration differs.
    const AlignmentSummary aligned =
        AlignInVBlock(p.rig, SelectParameterSet(p.description, "initial").tissue, coarse);
    for (const TrialDescription& t : p.description.trials) {
      if (t.load.shape != LoadShape::kSine) continue;
      const double idisp = t.initial_displacement.value_or(opt.initial_displacement);
      const TrialResult a = RunVBlockTrial(p.rig, aligned, opt.tissue, idisp, t.load, coarse);
      const TrialResult b = RunVBlockTrial(p.rig, aligned, opt.tissue, idisp, t.load, fine);
      const CurveDifference d = DifferenceOf(a.series.displacement, b.series.displacement);
      std::printf("%-20s %-18s %10.5f %12.6f %12.6f\n", p.description.name.c_str(),
                  t.name.c_str(), h, units::MToMm(d.rms), units::MToMm(d.max));
    }
  }
  return 0;
}
