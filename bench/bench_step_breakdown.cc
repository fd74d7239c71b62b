// Benchmark and regression harness for the v-block trial's stepping cost.
//
// Runs alignment and every trial of the four modelled specimens, prints the
// median wall time of the trials over --repeat runs, and either saves the
// displacement curves (--save DIR) or compares them with saved ones
// (--compare DIR): max |difference| of the output curves (mm) and the
// relative change of the maximum displacement.
// Usage: bench_step_breakdown [--repeat N] [--sine-only] [--time-step S] [--fold-friction on|off]
//                             [--save DIR | --compare DIR]
//                             [SPECIMEN.yaml ...]
// (default: the four modelled specimens in specimens/base/ or specimens/).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "engine/units.h"
#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "modelled_specimens.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

bool ReadCurve(const std::string& path, std::vector<double>* t, std::vector<double>* y) {
  std::ifstream in(path);
  if (!in) return false;
  double a, b;
  while (in >> a >> b) {
    t->push_back(a);
    y->push_back(b);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace tessera;
  RigOptions options;
  std::vector<std::string> files;
  std::string save_dir, compare_dir;
  int repeat = 1;
  bool sine_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--save" && i + 1 < argc) {
      save_dir = argv[++i];
    } else if (a == "--compare" && i + 1 < argc) {
      compare_dir = argv[++i];
    } else if (a == "--sine-only") {
      sine_only = true;
    } else if (a == "--time-step" && i + 1 < argc) {
      options.time_step = std::atof(argv[++i]);
    } else if (a == "--fold-friction" && i + 1 < argc) {
      options.fold_contact_friction = std::string(argv[++i]) != "off";
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) files = ModelledSpecimenFiles();
  std::printf("%-20s %-18s %7s %9s %10s %10s %12s %10s\n", "specimen", "trial", "steps",
              "align_s", "trial_med_s", "max_mm", "max_diff_mm", "max_rel");
  bool all_ok = true;
  for (const std::string& f : files) {
    const PreparedSpecimen p = PrepareSpecimen(LoadSpecimenYaml(f));
    const auto t0 = std::chrono::steady_clock::now();
    const AlignmentSummary aligned = AlignInVBlock(
        p.rig, SelectParameterSet(p.description, "initial").tissue, options);
    const double align_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const ParameterSet opt = SelectParameterSet(p.description, "optimized");
    for (const TrialDescription& t : p.description.trials) {
      if (sine_only && t.name.find("sine") == std::string::npos) continue;
      std::vector<double> times;
      TrialResult r;
      for (int k = 0; k < repeat; ++k) {
        r = RunVBlockTrial(p.rig, aligned, opt.tissue,
                           t.initial_displacement.value_or(opt.initial_displacement), t.load,
                           options);
        times.push_back(r.summary.wall_time);
      }
      const std::string name = p.description.name + "_" + t.name + ".txt";
      double max_diff = NAN, max_rel = NAN;
      if (!save_dir.empty()) {
        std::ofstream out(save_dir + "/" + name);
        if (!out) {
          std::fprintf(stderr, "cannot write %s/%s\n", save_dir.c_str(), name.c_str());
          return 1;
        }
        out.precision(17);
        for (size_t i = 0; i < r.series.time.size(); ++i)
          out << r.series.time[i] << ' ' << r.series.displacement[i] << '\n';
      }
      if (!compare_dir.empty()) {
        std::vector<double> tr, yr;
        if (ReadCurve(compare_dir + "/" + name, &tr, &yr)) {
          max_diff = 0.0;
          const size_t n = std::min(yr.size(), r.series.displacement.size());
          if (yr.size() != r.series.displacement.size()) all_ok = false;
          double ref_max = 0.0, max_now = 0.0;
          for (size_t i = 0; i < n; ++i) {
            max_diff = std::max(max_diff, std::abs(yr[i] - r.series.displacement[i]));
            ref_max = std::max(ref_max, yr[i]);
            max_now = std::max(max_now, r.series.displacement[i]);
          }
          max_rel = ref_max > 0 ? (max_now - ref_max) / ref_max : 0.0;
          max_diff = units::MToMm(max_diff);
          if (max_diff > 0.01 || std::abs(max_rel) > 0.01) all_ok = false;
        } else {
          all_ok = false;  // a missing reference curve is no match
        }
      }
      std::printf("%-20s %-18s %7d %9.3f %10.3f %10.4f %12.3e %10.2e %s\n",
                  p.description.name.c_str(), t.name.c_str(), r.summary.steps, align_s,
                  Median(times), units::MToMm(r.summary.max_displacement), max_diff, max_rel,
                  r.summary.ok() ? "" : "FAILED");
      std::fflush(stdout);
    }
  }
  if (!compare_dir.empty()) std::printf("%s\n", all_ok ? "WITHIN TOLERANCE" : "OUT OF TOLERANCE");
  return 0;
}
