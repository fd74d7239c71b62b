// Benchmark: how much the segments chatter in the V during a trial
// (fixtures/segment_chatter.h; docs/benchmarks.md, "Session 35"). Prints per
// trial the segment with the largest period-2 RMS of its angular velocity,
// that RMS (rad/s), its rate's RMS and the share of its steps that reverse;
// poses are recorded at every step (RigOptions::record_poses with the output
// period at most h).
// Usage: bench_chatter [--time-step S] [--friction-disk] [--sine-only] [SPECIMEN.yaml ...]
// (default: the four modelled specimens). Machine of record: 2 cores,
// 24 GiB (docs/benchmarks.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "engine/units.h"
#include "fixtures/segment_chatter.h"
#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "modelled_specimens.h"

int main(int argc, char** argv) {
  using namespace tessera;
  RigOptions options;
  bool sine_only = false;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--time-step" && i + 1 < argc) {
      options.time_step = std::atof(argv[++i]);
    } else if (a == "--friction-disk") {
      options.contact_friction_disk = true;
    } else if (a == "--sine-only") {
      sine_only = true;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) files = ModelledSpecimenFiles();
  options.record_poses = true;
  options.output_period = std::min(options.output_period, options.time_step);
  std::printf("%-20s %-18s %8s %12s %12s %10s %10s\n", "specimen", "trial", "segment",
              "period2_rms", "rate_rms", "reversals", "max_mm");
  for (const std::string& f : files) {
    PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(f));
    const AlignmentSummary aligned =
        AlignInVBlock(p.rig, SelectParameterSet(p.description, "initial").tissue, options);
    const ParameterSet opt = SelectParameterSet(p.description, "optimized");
    for (const TrialDescription& t : p.description.trials) {
      if (sine_only && t.name.find("sine") == std::string::npos) continue;
      const TrialResult r =
          RunVBlockTrial(p.rig, aligned, opt.tissue,
                         t.initial_displacement.value_or(opt.initial_displacement), t.load, options);
      // MeasureSegmentChatter assumes a pose at every step.
      for (size_t k = 1; k < r.series.pose_time.size(); ++k)
        if (std::abs(r.series.pose_time[k] - r.series.pose_time[k - 1] - options.time_step) > 1e-9) {
          std::fprintf(stderr, "%s: poses %zu and %zu are not one step apart\n", t.name.c_str(), k - 1, k);
          return 1;
        }
      const SegmentChatter c = MeasureSegmentChatter(r.series.poses, options.time_step);
      std::printf("%-20s %-18s %8d %12.5f %12.5f %10.3f %10.4f %s\n", p.description.name.c_str(),
                  t.name.c_str(), c.segment, c.period2_rms, c.rate_rms, c.reversals,
                  units::MToMm(r.summary.max_displacement), r.summary.ok() ? "" : "FAILED");
    }
  }
  return 0;
}
