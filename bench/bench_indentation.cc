// Benchmark: the cartilage indentation test of thesis 3.1.3 on the engine
// (fixtures/indentation_rig.h): the 1 mm and 2 mm indenters with their
// commands (5 s ramps to 2.36 N and 9.45 N, held 1 s) on a 0.5 mm grid of
// pieces fixed to the bone or bonded to it by field elements. Prints, per
// case, the pieces, the most pieces in contact, the final depth, the steps
// and the wall time (median of --repeat runs, default 5).
// Usage: bench_indentation [--repeat N] [--stiffness-n-per-mm-e K]
// (K: the contact law's stiffness in N/mm^2.25; default 30, which puts the
// depths in Table 11's range; Table 1's is 5000).
// Machine of record: 2 cores, 24 GiB (docs/benchmarks.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "fixtures/indentation_rig.h"

int main(int argc, char** argv) {
  using namespace tessera;
  int repeat = 5;
  double stiffness_mm = 30.0;  // N/mm^e
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--stiffness-n-per-mm-e" && i + 1 < argc) {
      stiffness_mm = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_indentation [--repeat N] [--stiffness-n-per-mm-e K]\n");
      return 2;
    }
  }
  std::printf("%-8s %-7s %7s %9s %9s %7s %10s\n", "R_mm", "bond", "pieces", "contacts",
              "depth_mm", "steps", "wall_s");
  for (const double radius_mm : {1.0, 2.0}) {
    for (const bool bonded : {false, true}) {
      IndentationRig rig;
      rig.indenter_radius = radius_mm * 1e-3;
      rig.contact.stiffness = stiffness_mm * std::pow(1e3, rig.contact.exponent);
      if (bonded) {
        FieldElementParameters bond;  // the element's defaults, linear
        bond.toe_half_length = 0.0;
        rig.bond = bond;
      }
      LoadProfile load;
      load.shape = LoadShape::kRamp;
      load.preload = 0.01;
      load.force_max = radius_mm == 1.0 ? 2.36 : 9.45;
      load.rate = load.force_max / 5.0;
      load.duration = 6.0;
      std::vector<double> walls;
      IndentationResult r;
      for (int k = 0; k < repeat; ++k) {
        r = RunIndentationTrial(rig, load, IndentationOptions());
        walls.push_back(r.summary.wall_time);
      }
      std::sort(walls.begin(), walls.end());
      std::printf("%-8.0f %-7s %7d %9d %9.4f %7d %10.4f%s\n", radius_mm, bonded ? "bonded" : "fixed",
                  r.summary.pieces, r.summary.max_contacts, r.summary.end_depth * 1e3,
                  r.summary.steps, walls[walls.size() / 2],
                  r.summary.ok() ? "" : ("  " + r.summary.message).c_str());
    }
  }
  return 0;
}
