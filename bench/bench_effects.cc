// Benchmark: how much each modelled effect (fixtures/effects.h) shows in the
// v-block trials, the figures the sim-to-real diagnosis compares a misfit
// with (docs/effects.md; the shared v-block study's sizes). For each
// specimen's first sine trial (optimized set, the trial's load profile; a
// specimen's sines share the nominal profile), runs
// the model without effects and with each effect setting, and prints the
// RMS and max displacement difference and the change of the maximum (mm).
// Usage: bench_effects [--ratio R --tau S ...] [--grip F ...] [SPECIMEN.yaml ...]
//   --ratio R --tau S: one viscoelastic_relaxation setting (repeatable in
//   pairs); --grip F: one grip_slip setting (slip force F N, the default
//   slip damping). Default: viscoelastic ratio 0.1 / 0.3 / 1 x tau 0.5 / 2
//   / 8 s, and grips of 15 and 20 N.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "engine/units.h"
#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "modelled_specimens.h"

int main(int argc, char** argv) {
  using namespace tessera;
  std::vector<std::pair<double, double>> settings;  // (ratio, tau)
  std::vector<double> ratios, taus, grips;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--ratio" && i + 1 < argc) ratios.push_back(std::atof(argv[++i]));
    else if (a == "--tau" && i + 1 < argc) taus.push_back(std::atof(argv[++i]));
    else if (a == "--grip" && i + 1 < argc) grips.push_back(std::atof(argv[++i]));
    else files.push_back(a);
  }
  if (ratios.size() != taus.size()) {
    std::fprintf(stderr, "bench_effects: give --ratio and --tau in pairs\n");
    return 2;
  }
  for (size_t k = 0; k < ratios.size(); ++k) settings.emplace_back(ratios[k], taus[k]);
  if (settings.empty() && grips.empty()) {
    for (double r : {0.1, 0.3, 1.0})
      for (double tau : {0.5, 2.0, 8.0}) settings.emplace_back(r, tau);
    grips = {15.0, 20.0};
  }
  // Every setting as (label, effect set).
  std::vector<std::pair<std::string, EffectSet>> effects;
  for (const auto& [ratio, tau] : settings) {
    char name[64];
    std::snprintf(name, sizeof name, "viscoelastic ratio %.2g tau %.2g s", ratio, tau);
    EffectSet e;
    e.viscoelastic_relaxation = ViscoelasticRelaxation{ratio, tau};
    effects.emplace_back(name, e);
  }
  for (double f : grips) {
    char name[64];
    std::snprintf(name, sizeof name, "grip slip %.3g N", f);
    EffectSet e;
    e.grip_slip = GripSlip{f, GripSlip{}.slip_damping};
    effects.emplace_back(name, e);
  }
  if (files.empty()) files = ModelledSpecimenFiles();
  std::printf("%-20s %-18s %-34s %10s %10s %12s\n", "specimen", "trial", "effect", "rms_mm",
              "max_mm", "d_peak_mm");
  for (const std::string& f : files) {
    const PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(f));
    const ParameterSet opt = SelectParameterSet(p.description, "optimized");
    const RigOptions plain;
    const AlignmentSummary aligned =
        AlignInVBlock(p.rig, SelectParameterSet(p.description, "initial").tissue, plain);
    for (const TrialDescription& t : p.description.trials) {
      if (t.load.shape != LoadShape::kSine) continue;
      const double idisp = t.initial_displacement.value_or(opt.initial_displacement);
      const TrialResult base = RunVBlockTrial(p.rig, aligned, opt.tissue, idisp, t.load, plain);
      if (!base.summary.ok()) {
        std::printf("%-20s %-18s failed: %s\n", p.description.name.c_str(), t.name.c_str(),
                    base.summary.message.c_str());
        continue;
      }
      for (const auto& [label, effect] : effects) {
        RigOptions o;
        o.effects = effect;
        const TrialResult r = RunVBlockTrial(p.rig, aligned, opt.tissue, idisp, t.load, o);
        const char* name = label.c_str();
        if (!r.summary.ok()) {
          std::printf("%-20s %-18s %-34s failed: %s\n", p.description.name.c_str(),
                      t.name.c_str(), name, r.summary.message.c_str());
          continue;
        }
        const CurveDifference d = DifferenceOf(r.series.displacement, base.series.displacement);
        std::printf("%-20s %-18s %-34s %10.4f %10.4f %12.4f\n", p.description.name.c_str(),
                    t.name.c_str(), name, units::MToMm(d.rms), units::MToMm(d.max),
                    units::MToMm(r.summary.max_displacement - base.summary.max_displacement));
      }
      break;  // the first sine
    }
  }
  return 0;
}
