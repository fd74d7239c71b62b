// Benchmark: wall time of the v-block trials of the shipped specimens at
// default settings, split into alignment and trial, with the step count.
// Usage: bench_vblock_trial [--time-step S] [--tangents N] [SPECIMEN.yaml ...]
// --tangents N: each trial also carries forward sensitivities along the
// first N of the 11 tissue parameters and iDisp (N <= 12; the fit's
// --jacobian tangent uses all 12).
// (default: the four modelled specimens in specimens/). Prints one row per
// trial. Machine of record: 2 cores, 24 GiB (docs/benchmarks.md).
#include <array>
#include <chrono>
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
  RigOptions options;
  double contact_spacing = 0.0;  // m, 0: the rig's default
  int tangents = 0;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--time-step" && i + 1 < argc) {
      options.time_step = std::atof(argv[++i]);
    } else if (a == "--tangents" && i + 1 < argc) {
      tangents = std::atoi(argv[++i]);
      if (tangents < 0 || tangents > FieldElementParameters::kCount + 1) {
        std::fprintf(stderr, "--tangents must be in [0, 12]\n");
        return 2;
      }
    } else if (a == "--contact-spacing-mm" && i + 1 < argc) {
      contact_spacing = units::MmToM(std::atof(argv[++i]));
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) files = ModelledSpecimenFiles();
  std::printf("%-20s %-18s %8s %9s %7s %9s %9s %10s\n", "specimen", "trial", "segments",
              "samples", "steps", "align_s", "trial_s", "max_mm");
  for (const std::string& f : files) {
    PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(f));
    if (contact_spacing > 0.0) p.rig.contact_sample_spacing = contact_spacing;
    size_t samples = 0;
    for (const TissueSegment& s : p.tissue.segments) samples += s.surface.size();
    const auto t0 = std::chrono::steady_clock::now();
    const AlignmentSummary aligned = AlignInVBlock(
        p.rig, SelectParameterSet(p.description, "initial").tissue, options);
    const double align_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const ParameterSet opt = SelectParameterSet(p.description, "optimized");
    // Relative rates (d / d ln p, iDisp per mm), as the fit asks for them.
    TrialTangentRequest request;
    const std::array<double, FieldElementParameters::kCount> base = opt.tissue.ToArray();
    for (int c = 0; c < tangents; ++c) {
      std::array<double, FieldElementParameters::kCount> rate{};
      if (c < FieldElementParameters::kCount) rate[c] = base[c];
      request.tissue.push_back(FieldElementParameters::FromArray(rate));
      request.idisp.push_back(c == FieldElementParameters::kCount ? 1e-3 : 0.0);
    }
    for (const TrialDescription& t : p.description.trials) {
      const TrialResult r =
          RunVBlockTrial(p.rig, aligned, opt.tissue,
                         t.initial_displacement.value_or(opt.initial_displacement), t.load,
                         options, tangents > 0 ? &request : nullptr);
      std::printf("%-20s %-18s %8zu %9zu %7d %9.3f %9.3f %10.4f %s\n",
                  p.description.name.c_str(), t.name.c_str(), p.tissue.segments.size(),
                  samples, r.summary.steps, align_s, r.summary.wall_time,
                  units::MToMm(r.summary.max_displacement), r.summary.ok() ? "" : "FAILED");
    }
  }
  return 0;
}
