// Benchmark: resident memory over many consecutive simulations (the thesis's
// ADAMS runs died of memory build-up, 3.4). Runs N simulations (default
// 1000) of a short ramp trial on one specimen through SpecimenObjective-like
// calls of RunVBlockTrial and prints VmRSS after the first 10 and at the end.
// Criterion (issue 4): growth <= 5 MB over 1000 simulations.
// Usage: bench_memory [N] [SPECIMEN.yaml]
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"

namespace {

long ResidentKiB() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kib;
      in >> kib;
      return kib;
    }
    std::getline(in, key);
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace tessera;
  const int n = argc > 1 ? std::atoi(argv[1]) : 1000;
  const std::string file = argc > 2 ? argv[2]
                                    : std::string(TESSERA_SOURCE_DIR) + "/specimens/base/2R-lateral-narrow.yaml";
  const PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(file));
  RigOptions options;
  const AlignmentSummary aligned =
      AlignInVBlock(p.rig, SelectParameterSet(p.description, "initial").tissue, options);
  const ParameterSet opt = SelectParameterSet(p.description, "optimized");
  LoadProfile ramp;
  ramp.shape = LoadShape::kRamp;
  ramp.rate = 40.0;
  ramp.duration = 1.0;
  long after_warmup = 0;
  for (int k = 0; k < n; ++k) {
    FieldElementParameters t = opt.tissue;
    t.k_theta *= 1.0 + 0.001 * (k % 7);  // vary the parameters as a fit does
    const TrialResult r = RunVBlockTrial(p.rig, aligned, t, opt.initial_displacement, ramp, options);
    if (!r.summary.ok()) {
      std::fprintf(stderr, "simulation %d failed: %s\n", k, r.summary.message.c_str());
      return 1;
    }
    if (k == 9) after_warmup = ResidentKiB();
  }
  const long end = ResidentKiB();
  std::printf("simulations %d (each: 1 s iDisp, %.0f s rest, 1 s ramp; %zu segments)\n", n,
              options.rest_duration, p.tissue.segments.size());
  std::printf("VmRSS after 10: %ld KiB, after %d: %ld KiB, growth %ld KiB (%.2f MB)\n", after_warmup, n,
              end, end - after_warmup, (end - after_warmup) / 1024.0);
  return 0;
}
