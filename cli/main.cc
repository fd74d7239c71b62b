// tessera: command-line front end. It parses arguments and calls the library.
// Exit status: 0 success, 2 bad input (arguments, YAML, data files),
// 1 a run that failed (an unstable or failed simulation).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <unistd.h>
#include <exception>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibrate/calibration_batch.h"
#include "calibrate/ceres_logging.h"
#include "calibrate/doe_batch.h"
#include "calibrate/effect_screen.h"
#include "calibrate/fit_options_json.h"
#include "calibrate/indentation_fit.h"
#include "calibrate/trial_export.h"
#include "engine/units.h"
#include "io/atomic_file.h"
#include "fixtures/indentation_rig.h"
#include "fixtures/load_profile.h"
#include "fixtures/vblock_rig.h"
#include "io/indentation_export.h"
#include "io/indentation_yaml.h"
#include "io/results_report.h"
#include "io/simulation_export.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "io/trial_csv.h"
#include "io/trial_data.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailedRun = 1;
constexpr int kExitBadInput = 2;

class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// --effect SPEC (repeatable): one more effect switched on in the model.
// @throws UsageError for a bad specification or a repeated effect.
void AddEffect(const std::string& spec, std::vector<tessera::EffectEntry>* entries,
               tessera::EffectSet* set) {
  try {
    entries->push_back(tessera::ParseEffectSpec(spec));
    *set = tessera::EffectSet::FromEntries(*entries);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--effect: ") + e.what());
  }
}

// The value after option argv[*i]; advances *i. @throws UsageError at the end.
// An empty value ("--trial ''") is an error too: no option takes one.
std::string OptionValue(int argc, char** argv, int* i) {
  if (*i + 1 >= argc) throw UsageError(std::string(argv[*i]) + " needs a value");
  const std::string flag = argv[*i];
  const std::string v = argv[++*i];
  if (v.empty()) throw UsageError(flag + " needs a non-empty value");
  return v;
}

// What a command will read and write, checked before it runs: an output
// that is one of the inputs (--out given as the data folder) or another
// output (two trials or truths of one name) is bad input. Paths are
// compared as the file system resolves them (symlinks, "..", "."); they need
// not exist.
class OutputPlan {
 public:
  explicit OutputPlan(std::string out_dir) : out_dir_(std::move(out_dir)) {}
  void Input(const std::string& path) { inputs_[Canonical(path)] = path; }
  // `relative` under the output folder, written for `owner`.
  // @throws std::invalid_argument.
  void Output(const std::string& relative, const std::string& owner) {
    const std::string path = Canonical(out_dir_ + "/" + relative);
    if (const auto in = inputs_.find(path); in != inputs_.end())
      throw std::invalid_argument(owner + ": its " + relative + " in --out " + out_dir_ +
                                  " would overwrite the input " + in->second + " (give another --out)");
    const auto [it, fresh] = outputs_.emplace(path, owner);
    if (!fresh)
      throw std::invalid_argument(owner + ": its " + relative + " would overwrite that of " + it->second +
                                  ": their outputs in " + out_dir_ +
                                  " would overwrite each other (give them separate --out folders)");
  }

 private:
  static std::string Canonical(const std::string& path) {
    return std::filesystem::weakly_canonical(std::filesystem::absolute(path)).string();
  }
  std::string out_dir_;
  std::map<std::string, std::string> inputs_, outputs_;  // canonical path -> as given / its owner
};

// --out DIR: a folder, or a path not there yet (created); an existing file is bad input.
void CheckOutputFolder(const std::string& command, const std::string& out) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec) && !std::filesystem::is_directory(out, ec))
    throw UsageError(command + ": --out " + out + " exists and is not a folder");
}

const char kUsage[] =
    "usage: tessera <command> [options]\n"
    "\n"
    "commands:\n"
    "  simulate SPECIMEN.yaml [SPECIMEN.yaml ...] --out DIR\n"
    "           [--trial NAME] [--params initial|optimized|nominal_mean|...|FILE]\n"
    "           (default: optimized where the specimen has it, else\n"
    "           nominal_average, else initial; FILE: a parameter-set file,\n"
    "           e.g. calibrate's DIR/<specimen>/optimized_set.yaml)\n"
    "           [--time-step S] [--rest S] [--fold-friction on|off] [--friction-disk on|off]\n"
    "           [--poses] [--effect SPEC]\n"
    "      Aligns each specimen in its v-block (initial parameters, thesis 3.3)\n"
    "      and runs its trials; writes DIR/<trial>.csv and DIR/<trial>.json.\n"
    "  synthesize TRUTH.yaml [TRUTH.yaml ...] --out DIR\n"
    "      Simulates the truth's trials and writes synthetic tester recordings\n"
    "      (DIR/data/*.csv), a specimen YAML referencing them and, apart, the\n"
    "      truth's manifest (DIR/manifests/).\n"
    "  calibrate SPECIMEN.yaml [...] --out DIR [--jobs N] [--force] [--shard K/N]\n"
    "           (--shard: one task of a cluster's array job fits the K-th of every N\n"
    "           specimens and, for N > 1, writes no tables; rerun without it to\n"
    "           tabulate: docs/cluster.md)\n"
    "           [--freeze NAME,NAME] [--start SET] [--multistart N] [--seed S] [--fit-ramps]\n"
    "           [--extra-starts N] [--extra-start-ratio R] [--validation-ratio R]\n"
    "           [--confirming-starts N] [--linearity-factor F]\n"
    "           [--max-iterations N] [--threads N] [--time-step S] [--rest S] [--fold-friction on|off]\n"
    "           [--friction-disk on|off]\n"
    "           [--fd-step U] [--covariance-step U] [--function-tolerance F]\n"
    "           [--tolerance-window N] [--tolerance-variance K]\n"
    "           [--tolerance-autocorrelation on|off] (once a pass's RMSE is within the\n"
    "           --extra-start-ratio x the noise floor, K in effective variances, rho s^2,\n"
    "           rho the residuals' autocorrelation factor; default on)\n"
    "           [--line-search cubic|quadratic|bisection] [--line-search-steps N]\n"
    "           [--restarts N] [--restart-at-noise] [--multistart-from initial|best]\n"
    "           [--multistart-spread U] (later starts drawn uniformly within +-U of the\n"
    "           start in the scaled unknowns: x/ e^U for a stiffness; default 2)\n"
    "           [--options-from FIT.json] (the options a fit ran with, from its fit.json's\n"
    "           \"options\"; the other options given change them)\n"
    "           [--jacobian finite_differences|secant|tangent] [--secant-columns N]\n"
    "           [--tangent-handover R] (tangent: finite differences once the RMSE is\n"
    "           within R x the noise floor; default 10, 0: at the tangent pass's end)\n"
    "           [--coarse-factor N] (first pass at N x the time step; default 1: none)\n"
    "           [--offset-pass N] (each start first fits its iDisps alone, N iterations)\n"
    "           [--project-idisps on|off] (Ceres fits the tissue alone, each trial at\n"
    "           its best iDisp: calibrate/idisp_projection.h)\n"
    "           [--freeze-bounds on|off] (an unknown on a bound its gradient pushes\n"
    "           through is held there: calibrate/bound_active_set.h; default off)\n"
    "           [--line-search-gradient directional|full] [--monotonic-steps]\n"
    "           [--effect SPEC]\n"
    "      Fits K, DR, x_l and iDisp per specimen with Ceres on its sine (fit)\n"
    "      trials, validates on its ramps (--fit-ramps: fits them too, holds\n"
    "      none out); DIR/<specimen>/fit.json and\n"
    "      DIR/summary.{csv,md}. Resumes: finished specimens are skipped.\n"
    "  doe SPECIMEN.yaml [...] --out DIR [--threads N] [--time-step S] [--fold-friction on|off]\n"
    "           [--friction-disk on|off] [--max-rounds N]\n"
    "           [--rest S] [--variant thesis|lean] [--effect SPEC]\n"
    "      The thesis's design of experiments (3.4) from the initial set: 2-level\n"
    "      resolution IV screening, a 155-run CCD on the 9 stiffnesses and DR\n"
    "      (--variant lean: skipped), central composite designs on the significant\n"
    "      factors, until the RMS improves by < 5 %; DIR/<specimen>/doe.json and\n"
    "      DIR/doe_vs_ceres.md beside a calibrate run in the same DIR.\n"
    "  diagnose SPECIMEN.yaml [...] --out DIR [--params SET|FILE] [--candidate SPEC ...]\n"
    "           [--refits N] [--refit-iterations N] [--min-shrink F] [--score-trials fit|all]\n"
    "           [--threads N]\n"
    "           [--time-step S] [--rest S] [--fold-friction on|off] [--friction-disk on|off] [--effect SPEC]\n"
    "      Which unmodelled effect would remove the misfit (calibrate/effect_screen.h,\n"
    "      docs/effects.md): each candidate effect (--candidate SPEC as for --effect;\n"
    "      default: the catalogue at three magnitudes each) scored by a linearized\n"
    "      fit at the set on the fit trials (--score-trials all: on every trial\n"
    "      with data) (--params as for simulate, e.g. calibrate's\n"
    "      DIR/<specimen>/optimized_set.yaml), the best --refits (default 2) refitted\n"
    "      with it (--refit-iterations, default 10) beside the base model refitted\n"
    "      the same way, and validated on the trials the refit did not see.\n"
    "      DIR/<specimen>/diagnosis.{json,md}.\n"
    "  indent SITE.yaml [SITE.yaml ...] --out DIR [--trial NAME] [--time-step S]\n"
    "         [--fit-stiffness]\n"
    "      The cartilage indentation test (thesis 3.1.3; docs/indentation.md): the\n"
    "      site's spherical indenter in force control on its grid of cartilage\n"
    "      pieces (specimens/cartilage/); DIR/<site>/<trial>.csv (depth over time)\n"
    "      and .json (summary; Hertz and Waters moduli of the run's end and of\n"
    "      the thesis's depth). --time-step: default 0.001. --fit-stiffness: each\n"
    "      trial with the thesis's depth first fits the contact law's stiffness\n"
    "      to it (calibrate/indentation_fit.h) and runs at that (at the site's\n"
    "      own when the fit fails); the JSON gets\n"
    "      \"stiffness_fit\" and DIR/stiffness_fit.md lists every site's (a run\n"
    "      without --fit-stiffness removes an earlier DIR/stiffness_fit.md).\n"
    "  report DIR [--out REPORT]\n"
    "      A report of what calibrate, simulate or indent wrote to DIR, simulating\n"
    "      nothing (io/results_report.h): REPORT/index.html (default\n"
    "      DIR/report) with each fit's table (termination, cost, simulations,\n"
    "      seed, parameters with units and intervals, identifiability) and SVG\n"
    "      figures: every trial's force, displacement (measured and model) and\n"
    "      residual over time, each fit's cost over its simulations and its\n"
    "      K_theta-T_z profile; an indentation run's load over depth.\n"
    "  --time-step S (simulate, calibrate, doe, diagnose): the engine's step (default\n"
    "      0.02; docs/benchmarks.md: 0.0015-0.0032 mm RMS from h / 8).\n"
    "  --fold-friction on|off (simulate, calibrate, doe, diagnose): the contact friction\n"
    "      rows folded into the banded step while they stick (default off; on:\n"
    "      the same curves to 4e-8 mm, about 14 % faster, but fits take other\n"
    "      paths than the golden results': docs/benchmarks.md, Session 21).\n"
    "  --friction-disk on|off (simulate, calibrate, doe, diagnose): the contact\n"
    "      friction kept within the Coulomb disk mu F_n in every step (default\n"
    "      off: a step can carry up to sqrt(2) mu F_n, reported in each trial's\n"
    "      JSON; on: within the disk, the curves more sensitive to the inputs'\n"
    "      detail: docs/integration.md, docs/benchmarks.md, Session 34).\n"
    "  --rest S (simulate, calibrate, doe, diagnose): seconds the block rests at the\n"
    "      profile's initial force after iDisp, before the profile (default 8;\n"
    "      0: the thesis's sequence, the profile right after iDisp).\n"
    "  --effect SPEC (simulate, calibrate, doe, diagnose; repeatable): an unmodelled effect\n"
    "      switched on in the model (docs/effects.md), SPEC =\n"
    "      NAME:KEY=VALUE,... with the keys of a truth file, units in the key:\n"
    "      viscoelastic_relaxation:stiffness_ratio=0.3,relaxation_time_s=2,\n"
    "      grip_slip:slip_force_N=20,slip_damping_N_s_per_m=1e5,\n"
    "      tester_control_error:time_constant_s=0.45,dead_time_s=0. Keys not\n"
    "      given take their defaults; a SPEC that leaves the effect doing nothing\n"
    "      (no stiffness_ratio, no time_constant_s or dead_time_s, no\n"
    "      slip_force_N) is bad input.\n"
    "  help     this text (also: tessera <command> --help)\n";

struct SimulateArgs {
  std::vector<std::string> specimens;
  std::string out;
  std::string trial;
  std::string params;  // empty: optimized, else nominal_average, else initial
  double time_step = tessera::RigOptions{}.time_step;
  double rest = tessera::RigOptions{}.rest_duration;
  bool poses = false;
  bool fold_friction = tessera::RigOptions{}.fold_contact_friction;
  bool friction_disk = tessera::RigOptions{}.contact_friction_disk;
  std::vector<tessera::EffectEntry> effect_entries;
  tessera::EffectSet effects;
};

bool ParseOnOff(const std::string& flag, const std::string& v) {
  if (v != "on" && v != "off") throw UsageError(flag + " must be on or off, got '" + v + "'");
  return v == "on";
}

// A whole number in [lo, hi] (no fraction, no exponent: "--jobs 1.5" is an error).
long long ParseInteger(const std::string& flag, const std::string& v, long long lo, long long hi) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  // strtoll would skip leading blanks and take a sign: only digits, or '-' then digits.
  const bool digits_first = !v.empty() && (std::isdigit(static_cast<unsigned char>(v[0])) ||
                                           (v[0] == '-' && v.size() > 1 && std::isdigit(static_cast<unsigned char>(v[1]))));
  if (!digits_first || end == v.c_str() || *end != '\0' || errno == ERANGE || x < lo || x > hi)
    throw UsageError(flag + " must be a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], got '" + v + "'");
  return x;
}

// A seed: any 64-bit unsigned integer (the manifests' noise seeds too).
std::uint64_t ParseSeed(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
  if (v.empty() || !std::isdigit(static_cast<unsigned char>(v[0])) || end == v.c_str() || *end != '\0' ||
      errno == ERANGE)
    throw UsageError(flag + " must be a whole number in [0, 18446744073709551615], got '" + v + "'");
  return static_cast<std::uint64_t>(x);
}

double ParseNumber(const std::string& flag, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(x >= lo && x <= hi))
    throw UsageError(flag + " must be a number in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got '" + v + "'");
  return x;
}

SimulateArgs ParseSimulate(int argc, char** argv) {
  SimulateArgs a;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char*) { return OptionValue(argc, argv, &i); };
    if (arg == "--out") {
      a.out = value("--out");
    } else if (arg == "--trial") {
      a.trial = value("--trial");
    } else if (arg == "--params") {
      a.params = value("--params");
    } else if (arg == "--time-step") {
      a.time_step = ParseNumber(arg, value("--time-step"), tessera::RigOptions::kMinTimeStep,
                                tessera::RigOptions::kMaxTimeStep);
    } else if (arg == "--rest") {
      a.rest = ParseNumber(arg, value("--rest"), 0, tessera::RigOptions::kMaxRestDuration);
    } else if (arg == "--fold-friction") {
      a.fold_friction = ParseOnOff(arg, value("--fold-friction"));
    } else if (arg == "--friction-disk") {
      a.friction_disk = ParseOnOff(arg, value("--friction-disk"));
    } else if (arg == "--poses") {
      a.poses = true;
    } else if (arg == "--effect") {
      AddEffect(value("--effect"), &a.effect_entries, &a.effects);
    } else if (!arg.empty() && arg[0] == '-') {
      throw UsageError("unknown option '" + arg + "'");
    } else {
      a.specimens.push_back(arg);
    }
  }
  if (a.specimens.empty()) throw UsageError("simulate: no specimen file given");
  if (a.out.empty()) throw UsageError("simulate: --out DIR is required");
  CheckOutputFolder("simulate", a.out);
  return a;
}

// The set --params names, or the default: optimized, nominal_average, initial.
std::string ParameterSetName(const tessera::SpecimenDescription& d, const std::string& requested) {
  if (!requested.empty()) return requested;
  for (const char* name : {"optimized", "nominal_average"})
    if (d.parameter_sets.count(name)) return name;
  return "initial";
}

// What --params selects for a specimen: one of its sets, or (a value that
// names none of them but an existing file) a parameter-set file such as
// calibrate's <specimen>/optimized_set.yaml, with its iDisp per trial.
// Throws (bad input) for an unknown set or a bad file.
tessera::ParameterSetFile ChooseParameterSet(const tessera::SpecimenDescription& d,
                                             const std::string& requested) {
  namespace fs = std::filesystem;
  const std::string name = ParameterSetName(d, requested);
  std::error_code ec;
  if (!d.parameter_sets.count(name) && fs::is_regular_file(name, ec))
    return tessera::LoadParameterSetYaml(name, d);
  tessera::ParameterSetFile chosen;
  chosen.source_file = name;
  chosen.set = tessera::SelectParameterSet(d, name);
  return chosen;
}

int RunSimulate(const SimulateArgs& args) {
  using namespace tessera;
  // Load and check every input (YAML, parameter sets, trial data) before
  // running anything: bad input is exit 2 and nothing is half written.
  std::vector<SpecimenDescription> descriptions;
  for (const std::string& path : args.specimens) descriptions.push_back(LoadSpecimenYaml(path));
  std::map<const TrialDescription*, MeasuredTrial> measured_trials;
  // The geometry too (segmentation, v-block): a specimen it rejects is bad
  // input before any other specimen's outputs are written.
  std::vector<PreparedSpecimen> prepared_specimens;
  prepared_specimens.reserve(descriptions.size());
  bool any_found = args.trial.empty();
  for (const SpecimenDescription& d : descriptions) {
    ChooseParameterSet(d, args.params);
    prepared_specimens.push_back(PrepareSpecimen(d));
    bool found = args.trial.empty();
    for (const TrialDescription& t : d.trials) {
      if (!args.trial.empty() && t.name != args.trial) continue;
      found = true;
      if (!t.data) continue;
      MeasuredTrial m = LoadMeasuredTrial(*t.data);
      if (!m.trial.summary.ok())
        throw std::invalid_argument(t.data->file + ": " + m.trial.summary.message);
      tessera::DriveProfile(t, &m);  // throws what the run would
      measured_trials.emplace(&t, std::move(m));
    }
    if (!found && descriptions.size() == 1)
      throw std::invalid_argument(d.source_file + ": no trial '" + args.trial + "'");
    any_found = any_found || found;
  }
  if (!any_found) throw std::invalid_argument("simulate: no specimen has a trial '" + args.trial + "'");
  // Every trial writes DIR/<trial>.csv, .json (and .poses.json).
  {
    OutputPlan plan(args.out);
    for (const SpecimenDescription& d : descriptions) {
      plan.Input(d.source_file);
      for (const TrialDescription& t : d.trials)
        if (t.data) plan.Input(t.data->file);
    }
    std::error_code ec;
    if (!args.params.empty() && std::filesystem::is_regular_file(args.params, ec)) plan.Input(args.params);
    for (const SpecimenDescription& d : descriptions)
      for (const TrialDescription& t : d.trials)
        if (args.trial.empty() || t.name == args.trial)
          for (const char* ext : {".csv", ".json", ".poses.json"})
            plan.Output(t.name + ext, d.source_file + " (trial '" + t.name + "')");
  }
  RigOptions options;
  options.time_step = args.time_step;
  options.rest_duration = args.rest;
  options.record_poses = args.poses;
  options.fold_contact_friction = args.fold_friction;
  options.contact_friction_disk = args.friction_disk;
  options.effects = args.effects;
  int failures = 0, runs = 0;
  for (size_t k = 0; k < descriptions.size(); ++k) {
    const SpecimenDescription& d = descriptions[k];
    const PreparedSpecimen& prepared = prepared_specimens[k];
    const ParameterSet initial = SelectParameterSet(d, "initial");
    const ParameterSetFile chosen = ChooseParameterSet(d, args.params);
    const AlignmentSummary aligned = AlignInVBlock(prepared.rig, initial.tissue, options);
    if (!aligned.ok) {
      std::fprintf(stderr, "tessera: %s: %s\n", d.name.c_str(), aligned.message.c_str());
      ++failures;
      continue;
    }
    for (const TrialDescription& t : d.trials) {
      if (!args.trial.empty() && t.name != args.trial) continue;
      const auto m = measured_trials.find(&t);
      const TrialExport e = SimulateTrialExport(
          prepared, t, m == measured_trials.end() ? nullptr : &m->second, aligned, chosen, options);
      WriteTrialExport(args.out, e, args.poses);
      ++runs;
      const TrialSummary& s = e.result.summary;
      std::string rmse = "";
      if (e.errors) {
        char buf[64];
        std::snprintf(buf, sizeof(buf), "  rmse %.4f mm", units::MToMm(e.errors->rmse));
        rmse = buf;
      }
      std::printf("%-22s %-18s %-6s max %.4f mm%s  steps %d  wall %.3f s  eq.err %.2e\n",
                  d.name.c_str(), t.name.c_str(), s.ok() ? "ok" : "FAILED",
                  units::MToMm(s.max_displacement), rmse.c_str(), s.steps, s.wall_time,
                  s.max_equilibrium_error);
      if (!s.ok()) {
        std::fprintf(stderr, "tessera: %s/%s: %s\n", d.name.c_str(), t.name.c_str(),
                     s.message.c_str());
        ++failures;
      }
    }
  }
  std::printf("%d trial(s) written to %s, %d failed\n", runs, args.out.c_str(), failures);
  return failures ? kExitFailedRun : kExitOk;
}


int RunCalibrate(int argc, char** argv) {
  using namespace tessera;
  std::vector<std::string> files;
  BatchOptions o;
  o.fit.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int threads = 0;
  std::vector<EffectEntry> effect_entries;
  // --options-from FIT.json first, wherever it stands: the options given
  // beside it change its values (a --freeze or --effect adds to its lists).
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::string(argv[i]) != "--options-from") continue;
    o.fit = ReadFitOptionsJson(argv[i + 1], o.fit);
    effect_entries = o.fit.rig.effects.ToEntries();
  }
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&] { return OptionValue(argc, argv, &i); };
    if (arg == "--out") o.out_dir = value();
    else if (arg == "--options-from") value();  // read above
    else if (arg == "--jobs") o.jobs = static_cast<int>(ParseInteger(arg, value(), 1, 64));
    else if (arg == "--force") o.force = true;
    else if (arg == "--shard") {
      const std::string v = value();
      const size_t slash = v.find('/');
      if (slash == std::string::npos) throw UsageError("--shard must be K/N, got '" + v + "'");
      const long long count = ParseInteger(arg + " N", v.substr(slash + 1), 1, 1000000);
      const long long index = ParseInteger(arg + " K", v.substr(0, slash), 1, count);
      o.shard_index = static_cast<int>(index - 1);
      o.shard_count = static_cast<int>(count);
    }
    else if (arg == "--start") o.fit.start_set = value();
    else if (arg == "--multistart") o.fit.multistart = static_cast<int>(ParseInteger(arg, value(), 1, 100));
    else if (arg == "--extra-starts") o.fit.extra_starts = static_cast<int>(ParseInteger(arg, value(), 0, 100));
    else if (arg == "--extra-start-ratio") o.fit.extra_start_noise_ratio = ParseNumber(arg, value(), 1, 1e6);
    else if (arg == "--validation-ratio") o.fit.validation_noise_ratio = ParseNumber(arg, value(), 1, 1e6);
    else if (arg == "--seed") o.fit.seed = ParseSeed(arg, value());
    else if (arg == "--max-iterations") o.fit.max_iterations = static_cast<int>(ParseInteger(arg, value(), 1, 1000));
    else if (arg == "--threads") threads = static_cast<int>(ParseInteger(arg, value(), 1, 64));
    else if (arg == "--time-step") o.fit.rig.time_step = ParseNumber(arg, value(), tessera::RigOptions::kMinTimeStep, tessera::RigOptions::kMaxTimeStep);
    else if (arg == "--rest") o.fit.rig.rest_duration = ParseNumber(arg, value(), 0, tessera::RigOptions::kMaxRestDuration);
    else if (arg == "--fold-friction") o.fit.rig.fold_contact_friction = ParseOnOff(arg, value());
    else if (arg == "--friction-disk") o.fit.rig.contact_friction_disk = ParseOnOff(arg, value());
    else if (arg == "--fd-step") o.fit.finite_difference_step = ParseNumber(arg, value(), 1e-8, 0.5);
    else if (arg == "--covariance-step") o.fit.covariance_step = ParseNumber(arg, value(), 0, 1);
    else if (arg == "--function-tolerance")
      o.fit.function_tolerance = ParseNumber(arg, value(), 1e-12, 0.1);
    else if (arg == "--tolerance-variance")
      o.fit.function_tolerance_variance = ParseNumber(arg, value(), 0, 1e6);
    else if (arg == "--tolerance-autocorrelation")
      o.fit.function_tolerance_autocorrelation = ParseOnOff(arg, value());
    else if (arg == "--tolerance-window")
      o.fit.function_tolerance_window = static_cast<int>(ParseInteger(arg, value(), 0, 100));
    else if (arg == "--line-search-steps")
      o.fit.bounds_line_search_steps = static_cast<int>(ParseInteger(arg, value(), 0, 100));
    else if (arg == "--multistart-spread") o.fit.multistart_spread = ParseNumber(arg, value(), 0, 10);
    else if (arg == "--multistart-from") {
      o.fit.multistart_from = value();
    } else if (arg == "--restarts") o.fit.restarts = static_cast<int>(ParseInteger(arg, value(), 0, 100));
    else if (arg == "--restart-at-noise") o.fit.restart_only_above_noise = false;
    else if (arg == "--fit-ramps") o.fit.fit_validation_trials = true;
    else if (arg == "--confirming-starts")
      o.fit.confirming_starts = static_cast<int>(ParseInteger(arg, value(), 1, 100));
    else if (arg == "--linearity-factor")
      o.fit.linearity_factor = ParseNumber(arg, value(), 0, 1e6);
    else if (arg == "--tangent-handover")
      o.fit.tangent_handover_ratio = ParseNumber(arg, value(), 0, 1e6);
    else if (arg == "--jacobian") {
      o.fit.jacobian = value();
    } else if (arg == "--project-idisps") {
      const std::string v = value();
      o.fit.project_idisps = ParseOnOff(arg, v);
    } else if (arg == "--freeze-bounds") {
      o.fit.freeze_bound_columns = ParseOnOff(arg, value());
    } else if (arg == "--offset-pass")
      o.fit.offset_pass_iterations = static_cast<int>(ParseInteger(arg, value(), 0, 1000));
    else if (arg == "--coarse-factor")
      o.fit.coarse_step_factor = static_cast<int>(ParseInteger(arg, value(), 1, 16));
    else if (arg == "--secant-columns")
      o.fit.secant_columns = static_cast<int>(ParseInteger(arg, value(), 0, 100));
    else if (arg == "--line-search") {
      o.fit.line_search_interpolation = value();
    } else if (arg == "--monotonic-steps") {
      o.fit.nonmonotonic_steps = false;
    } else if (arg == "--line-search-gradient") {
      o.fit.line_search_gradient = value();
    } else if (arg == "--effect") {
      AddEffect(value(), &effect_entries, &o.fit.rig.effects);
    } else if (arg == "--freeze") {
      std::stringstream ss(value());
      std::string name;
      while (std::getline(ss, name, ','))
        if (!name.empty()) o.fit.frozen.push_back(name);
    } else if (!arg.empty() && arg[0] == '-') throw UsageError("unknown option '" + arg + "'");
    else files.push_back(arg);
  }
  if (files.empty()) throw UsageError("calibrate: no specimen file given");
  if (o.out_dir.empty()) throw UsageError("calibrate: --out DIR is required");
  CheckOutputFolder("calibrate", o.out_dir);
  // The machine's cores are shared between parallel specimens.
  o.fit.threads = threads > 0 ? threads : std::max(1, o.fit.threads / o.jobs);
  if (std::string error; !o.fit.IsValid(&error)) throw UsageError(error);
  const bool tty = ::isatty(2) != 0;
  o.log = [tty](const std::string& line, bool transient) {
    if (tty && transient) {
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
    } else {
      std::fprintf(stderr, tty ? "\r\033[K%s\n" : "%s\n", line.c_str());
    }
    std::fflush(stderr);
  };
  const BatchSummary s = RunCalibrationBatch(files, o);
  if (tty) std::fprintf(stderr, "\r\033[K");
  std::error_code ec;
  if (o.shard_count > 1) {
    std::printf("calibrate: shard %d/%d: %d fitted, %d skipped, %d failed, %d left to the other shards; "
                "the tables: rerun without --shard once every shard is done\n",
                o.shard_index + 1, o.shard_count, s.fitted, s.skipped, s.failed, s.other_shards);
    for (const std::string& f : s.failed_specimens) std::printf("  failed: %s\n", f.c_str());
    return s.failed ? kExitFailedRun : kExitOk;
  }
  const bool tables = std::filesystem::exists(std::filesystem::path(o.out_dir) / "summary.md", ec);
  std::printf("calibrate: %d fitted, %d skipped, %d failed; %s\n", s.fitted, s.skipped, s.failed,
              tables     ? ("results in " + o.out_dir + " (summary.md)").c_str()
              : s.failed ? "no fit to tabulate"
                         : "nothing to tabulate (no specimen with a sine trial and data)");
  for (const std::string& f : s.failed_specimens) std::printf("  failed: %s\n", f.c_str());
  return s.failed ? kExitFailedRun : kExitOk;
}

int RunDoe(int argc, char** argv) {
  using namespace tessera;
  std::vector<std::string> files;
  DoeBatchOptions o;
  std::vector<EffectEntry> effect_entries;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&] { return OptionValue(argc, argv, &i); };
    if (arg == "--out") o.out_dir = value();
    else if (arg == "--threads") o.doe.threads = static_cast<int>(ParseInteger(arg, value(), 1, 64));
    else if (arg == "--time-step") o.rig.time_step = ParseNumber(arg, value(), tessera::RigOptions::kMinTimeStep, tessera::RigOptions::kMaxTimeStep);
    else if (arg == "--rest") o.rig.rest_duration = ParseNumber(arg, value(), 0, tessera::RigOptions::kMaxRestDuration);
    else if (arg == "--fold-friction") o.rig.fold_contact_friction = ParseOnOff(arg, value());
    else if (arg == "--friction-disk") o.rig.contact_friction_disk = ParseOnOff(arg, value());
    else if (arg == "--effect") AddEffect(value(), &effect_entries, &o.rig.effects);
    else if (arg == "--max-rounds") o.doe.max_rounds = static_cast<int>(ParseInteger(arg, value(), 1, 100));
    else if (arg == "--variant") {
      const std::string v = value();
      if (v != "thesis" && v != "lean")
        throw UsageError("--variant must be thesis or lean, got '" + v + "'");
      const DoeOptions d = DoeOptions::Thesis(v == "thesis");
      o.doe.first_ccd_factors = d.first_ccd_factors;
    } else if (!arg.empty() && arg[0] == '-') throw UsageError("unknown option '" + arg + "'");
    else files.push_back(arg);
  }
  if (files.empty()) throw UsageError("doe: no specimen file given");
  if (o.out_dir.empty()) throw UsageError("doe: --out DIR is required");
  CheckOutputFolder("doe", o.out_dir);
  o.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  const DoeBatchSummary s = RunDoeBatch(files, o);
  std::printf("doe: %d done, %d skipped, %d failed; %s/doe_vs_ceres.md\n", s.done, s.skipped, s.failed,
              o.out_dir.c_str());
  return s.failed ? kExitFailedRun : kExitOk;
}

int RunDiagnose(int argc, char** argv) {
  using namespace tessera;
  std::vector<std::string> files;
  std::string out, params;
  EffectScreenOptions o;
  o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<EffectEntry> effect_entries, candidates;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&] { return OptionValue(argc, argv, &i); };
    if (arg == "--out") out = value();
    else if (arg == "--params") params = value();
    else if (arg == "--threads") o.threads = static_cast<int>(ParseInteger(arg, value(), 1, 64));
    else if (arg == "--refits") o.refits = static_cast<int>(ParseInteger(arg, value(), 0, 1000));
    else if (arg == "--refit-iterations") o.refit_iterations = static_cast<int>(ParseInteger(arg, value(), 1, 10000));
    else if (arg == "--min-shrink") o.min_shrink = ParseNumber(arg, value(), 0, 0.999);
    else if (arg == "--score-trials") {
      o.score_trials = value();
      if (o.score_trials != "fit" && o.score_trials != "all")
        throw UsageError("--score-trials must be fit or all, got '" + o.score_trials + "'");
    }
    else if (arg == "--time-step") o.rig.time_step = ParseNumber(arg, value(), tessera::RigOptions::kMinTimeStep, tessera::RigOptions::kMaxTimeStep);
    else if (arg == "--rest") o.rig.rest_duration = ParseNumber(arg, value(), 0, tessera::RigOptions::kMaxRestDuration);
    else if (arg == "--fold-friction") o.rig.fold_contact_friction = ParseOnOff(arg, value());
    else if (arg == "--friction-disk") o.rig.contact_friction_disk = ParseOnOff(arg, value());
    else if (arg == "--effect") AddEffect(value(), &effect_entries, &o.rig.effects);
    else if (arg == "--candidate") {
      try {
        candidates.push_back(ParseEffectSpec(value()));
        EffectSet::FromEntries({candidates.back()});  // its ranges
      } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--candidate: ") + e.what());
      }
    } else if (!arg.empty() && arg[0] == '-') throw UsageError("unknown option '" + arg + "'");
    else files.push_back(arg);
  }
  if (files.empty()) throw UsageError("diagnose: no specimen file given");
  if (out.empty()) throw UsageError("diagnose: --out DIR is required");
  CheckOutputFolder("diagnose", out);
  // Given candidates as given (one the base model has is bad input); the
  // defaults without the base model's effects.
  o.candidates = candidates.empty() ? DefaultEffectCandidates(o.rig.effects) : candidates;
  // Every input checked before anything runs: the YAML, the set, the data,
  // the geometry (each specimen prepared).
  std::vector<SpecimenDescription> descriptions;
  std::vector<ParameterSetFile> sets;
  std::vector<std::unique_ptr<PreparedSpecimen>> prepared;
  {
    OutputPlan plan(out);
    std::error_code ec;
    if (!params.empty() && std::filesystem::is_regular_file(params, ec)) plan.Input(params);
    for (const std::string& f : files) {
      descriptions.push_back(LoadSpecimenYaml(f));
      const SpecimenDescription& d = descriptions.back();
      sets.push_back(ChooseParameterSet(d, params));
      plan.Input(d.source_file);
      for (const TrialDescription& t : d.trials) {
        if (!t.data) continue;
        plan.Input(t.data->file);
        const MeasuredTrial m = LoadMeasuredTrial(*t.data);
        if (!m.trial.summary.ok()) throw std::invalid_argument(t.data->file + ": " + m.trial.summary.message);
      }
      CheckEffectScreenInputs(d, sets.back(), o);
      prepared.push_back(std::make_unique<PreparedSpecimen>(PrepareSpecimen(d)));
      for (const char* name : {"/diagnosis.json", "/diagnosis.md"}) plan.Output(d.name + name, d.source_file);
    }
  }
  int failures = 0;
  for (size_t k = 0; k < descriptions.size(); ++k) {
    const SpecimenDescription& d = descriptions[k];
    const EffectScreenSummary s = ScreenEffects(*prepared[k], sets[k], o);
    const std::string dir = out + "/" + d.name;
    MakeDirectories(dir);
    JsonValue j = EffectScreenToJson(s);
    j.Set("synthetic", d.synthetic);
    j.Set("model_effects", EffectSetToJson(o.rig.effects));
    j.Set("time_step_s", o.rig.time_step);
    WriteFileAtomically(dir + "/diagnosis.json", j.Dump() + "\n");
    const std::string md = EffectScreenToMarkdown(s);
    WriteFileAtomically(dir + "/diagnosis.md", md);
    std::printf("%s\n", md.c_str());
    if (!s.ok) {
      std::fprintf(stderr, "tessera: %s: %s\n", d.name.c_str(), s.message.c_str());
      ++failures;
    }
  }
  std::printf("diagnose: %zu specimen(s) screened, %d failed; %s/<specimen>/diagnosis.{json,md}\n",
              descriptions.size(), failures, out.c_str());
  return failures ? kExitFailedRun : kExitOk;
}

int RunReport(int argc, char** argv) {
  tessera::ReportOptions o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out") {
      o.out_dir = OptionValue(argc, argv, &i);
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("report: unknown option '" + a + "'");
    } else if (o.results_dir.empty()) {
      o.results_dir = a;
    } else {
      throw UsageError("report: one results folder only ('" + a + "' is a second)");
    }
  }
  if (o.results_dir.empty()) throw UsageError("report: no results folder given");
  if (!o.out_dir.empty()) CheckOutputFolder("report", o.out_dir);
  const tessera::ReportSummary s = tessera::WriteResultsReport(o);
  for (const std::string& w : s.warnings) std::fprintf(stderr, "tessera: report: %s\n", w.c_str());
  std::printf("report: %d fit(s), %d trial figure(s); %s\n", s.fits, s.trial_figures,
              s.index_file.c_str());
  return kExitOk;
}

int RunIndent(int argc, char** argv) {
  using namespace tessera;
  std::vector<std::string> files;
  std::string out, trial;
  IndentationOptions options;
  bool fit_stiffness = false;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out") {
      out = OptionValue(argc, argv, &i);
    } else if (arg == "--trial") {
      trial = OptionValue(argc, argv, &i);
    } else if (arg == "--time-step") {
      // IndentationOptions's range: 1e-5 to 0.01 s (the default 1 ms is
      // first order, below 1 um from h / 8: docs/indentation.md).
      options.time_step = ParseNumber(arg, OptionValue(argc, argv, &i), 1e-5, 1e-2);
    } else if (arg == "--fit-stiffness") {
      fit_stiffness = true;
    } else if (!arg.empty() && arg[0] == '-') {
      throw UsageError("unknown option '" + arg + "'");
    } else {
      files.push_back(arg);
    }
  }
  if (files.empty()) throw UsageError("indent: no site file given");
  if (out.empty()) throw UsageError("indent: --out DIR is required");
  CheckOutputFolder("indent", out);
  // Every site is read and checked before anything runs.
  std::vector<IndentationSiteDescription> sites;
  for (const std::string& f : files) sites.push_back(LoadIndentationSiteYaml(f));
  {
    OutputPlan plan(out);
    for (const IndentationSiteDescription& s : sites) plan.Input(s.source_file);
    bool found = trial.empty();
    for (const IndentationSiteDescription& s : sites)
      for (const IndentationTrialDescription& t : s.trials) {
        if (!trial.empty() && t.name != trial) continue;
        found = true;
        for (const char* ext : {".csv", ".json"})
          plan.Output(s.name + "/" + t.name + ext, s.source_file + " (trial '" + t.name + "')");
      }
    if (!found) throw std::invalid_argument("indent: no site has a trial '" + trial + "'");
    if (fit_stiffness) plan.Output("stiffness_fit.md", "--fit-stiffness");
  }
  // Everything each run would reject, before the first one.
  bool any_depth = false;
  for (const IndentationSiteDescription& s : sites) {
    if (fit_stiffness && s.name == "stiffness_fit.md")
      throw std::invalid_argument(s.source_file +
                                  ": a site named stiffness_fit.md would collide with --fit-stiffness's table");
    for (const IndentationTrialDescription& t : s.trials) {
      if (!trial.empty() && t.name != trial) continue;
      ValidateIndentationTrial(s.rig, t.load, options);
      any_depth = any_depth || t.thesis_depth.has_value();
      if (fit_stiffness && t.thesis_depth && !(CommandedForce(t.load, t.load.duration) > 0.0))
        throw std::invalid_argument(s.source_file + ": trial '" + t.name +
                                    "': --fit-stiffness needs a load > 0 at the profile's end");
    }
  }
  if (fit_stiffness && !any_depth)
    throw std::invalid_argument("indent: --fit-stiffness needs a trial with thesis_depth_mm");
  // DIR/stiffness_fit.md is the table of the last indent run in DIR: each
  // run removes an earlier one before its first trial (written again at
  // the end with --fit-stiffness), so a run without the fit, or one
  // stopped midway, leaves no table that contradicts the trials' JSONs
  // (docs/indentation.md). A site folder of that name is not a table.
  {
    const std::filesystem::path table = std::filesystem::path(out) / "stiffness_fit.md";
    const std::filesystem::file_status st = std::filesystem::symlink_status(table);
    if (std::filesystem::is_regular_file(st) || std::filesystem::is_symlink(st))
      std::filesystem::remove(table);  // @throws std::filesystem::filesystem_error: exit 1
  }
  int runs = 0, failures = 0;
  // --fit-stiffness: one row per fitted trial for DIR/stiffness_fit.md.
  struct FitRow {
    std::string site, trial;
    double radius_mm, thickness_mm, depth_mm, k_mm;
    IndentationFitSummary fit;
  };
  std::vector<FitRow> fit_rows;
  for (const IndentationSiteDescription& s : sites) {
    for (const IndentationTrialDescription& t : s.trials) {
      if (!trial.empty() && t.name != trial) continue;
      IndentationRig rig = s.rig;
      bool trial_failed = false;
      std::vector<std::pair<std::string, JsonValue>> extra;
      if (fit_stiffness && t.thesis_depth) {
        IndentationFitOptions fo;
        fo.simulation = options;
        const IndentationFitSummary fit = FitContactStiffnessToDepth(rig, t.load, *t.thesis_depth, fo);
        const double k_mm = units::ContactStiffnessToNPerMmPow(fit.stiffness, fit.exponent);
        JsonValue j = JsonValue::Object();
        j.Set("status", IndentationFitTerminationName(fit.termination));
        j.Set("message", fit.message);
        j.Set("start_stiffness_N_per_mm_pow",
              units::ContactStiffnessToNPerMmPow(fit.start_stiffness, fit.exponent));
        // The answer, or (not converged) the best run found; the trial then
        // runs at the site's own stiffness.
        j.Set("stiffness_N_per_mm_pow", k_mm);
        j.Set("exponent", fit.exponent);
        j.Set("measured_depth_mm", units::MToMm(fit.measured_depth));
        j.Set("final_depth_mm", units::MToMm(fit.final_depth));  // null: no run completed
        j.Set("simulations", fit.simulations);
        j.Set("wall_time_s", fit.wall_time);
        extra.emplace_back("stiffness_fit", j);
        fit_rows.push_back({s.name, t.name, units::MToMm(rig.indenter_radius),
                            units::MToMm(rig.grid.thickness), units::MToMm(*t.thesis_depth), k_mm, fit});
        std::printf("%-26s %-12s stiffness fit %-14s k %.4g N/mm^%g  %d simulations  %.2f s\n",
                    s.name.c_str(), t.name.c_str(), IndentationFitTerminationName(fit.termination),
                    k_mm, fit.exponent, fit.simulations, fit.wall_time);
        if (fit.ok()) {
          rig.contact.stiffness = fit.stiffness;
        } else {
          std::fprintf(stderr, "tessera: %s/%s: stiffness fit: %s\n", s.name.c_str(), t.name.c_str(),
                       fit.message.c_str());
          trial_failed = true;
        }
      }
      IndentationSiteDescription run_site = s;
      run_site.rig = rig;
      const IndentationResult r = RunIndentationTrial(rig, t.load, options);
      WriteIndentationExport(out + "/" + s.name, run_site, t, options, r, extra);
      ++runs;
      const IndentationSummary& sum = r.summary;
      std::printf("%-26s %-12s %-8s depth %.4f mm  contacts %d  steps %d  wall %.3f s\n",
                  s.name.c_str(), t.name.c_str(), IndentationTerminationName(sum.termination),
                  units::MToMm(sum.end_depth),
                  sum.max_contacts, sum.steps, sum.wall_time);
      if (!sum.ok()) {
        std::fprintf(stderr, "tessera: %s/%s: %s\n", s.name.c_str(), t.name.c_str(),
                     sum.message.c_str());
        trial_failed = true;
      }
      if (trial_failed) ++failures;
    }
  }
  if (fit_stiffness) {
    // The contact stiffness per site, and its mean and median over the
    // fits that converged: the thesis's "baseline values for the contact
    // parameters" (3.3). k is in N/mm^e, so only fits with the same
    // exponent e share a unit: the mean and median are per exponent.
    std::string md = "# Contact stiffness fitted to the measured depth (tessera indent --fit-stiffness)\n\n"
                     "Eq. 4's k, the exponent as given, fitted so that each trial ends at the depth\n"
                     "the site gives (calibrate/indentation_fit.h); a fit that did not converge\n"
                     "lists its best run.\n\n"
                     "| site | trial | R (mm) | h (mm) | measured depth (mm) | k (N/mm^e) | e | status | simulations |\n"
                     "|---|---|---|---|---|---|---|---|---|\n";
    std::map<double, std::vector<double>> ks_by_exponent;  // converged k (N/mm^e) per e
    char line[512];
    for (const FitRow& f : fit_rows) {
      std::snprintf(line, sizeof(line), "| %s | %s | %g | %g | %g | %.4g | %g | %s | %d |\n", f.site.c_str(),
                    f.trial.c_str(), f.radius_mm, f.thickness_mm, f.depth_mm, f.k_mm, f.fit.exponent,
                    IndentationFitTerminationName(f.fit.termination), f.fit.simulations);
      md += line;
      if (f.fit.ok()) ks_by_exponent[f.fit.exponent].push_back(f.k_mm);
    }
    if (!ks_by_exponent.empty()) {
      md += "\nThe mean and median of k over the converged fits (one per trial), for each\n"
            "contact exponent e apart: k is in N/mm^e, so fits with different exponents\n"
            "have different units and are not averaged together.\n\n"
            "| e | converged fits | mean k (N/mm^e) | median k (N/mm^e) |\n"
            "|---|---|---|---|\n";
    }
    for (const auto& [e, ks] : ks_by_exponent) {
      double mean = 0.0;
      for (double k : ks) mean += k / ks.size();
      std::vector<double> sorted = ks;
      std::sort(sorted.begin(), sorted.end());
      const size_t n = sorted.size();
      const double median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
      std::snprintf(line, sizeof(line), "| %g | %zu | %.4g | %.4g |\n", e, n, mean, median);
      md += line;
      std::printf("stiffness over %zu fit(s) with e = %g: mean %.4g, median %.4g N/mm^%g\n", n, e, mean,
                  median, e);
    }
    WriteFileAtomically(out + "/stiffness_fit.md", md);
  }
  std::printf("%d trial(s) written to %s/<site>/, %d failed\n", runs, out.c_str(), failures);
  return failures ? kExitFailedRun : kExitOk;
}

int RunSynthesize(int argc, char** argv) {
  std::vector<std::string> truths;
  std::string out;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out") {
      out = OptionValue(argc, argv, &i);
    } else if (!arg.empty() && arg[0] == '-') {
      throw UsageError("unknown option '" + arg + "'");
    } else {
      truths.push_back(arg);
    }
  }
  if (truths.empty()) throw UsageError("synthesize: no truth file given");
  if (out.empty()) throw UsageError("synthesize: --out DIR is required");
  CheckOutputFolder("synthesize", out);
  std::vector<tessera::TruthDescription> loaded;
  for (const std::string& t : truths) loaded.push_back(tessera::LoadTruthYaml(t));
  // Inputs: each truth, its base specimen and the base's recordings.
  {
    OutputPlan plan(out);
    for (const tessera::TruthDescription& t : loaded) {
      plan.Input(t.source_file);
      plan.Input(t.specimen_file);
      for (const tessera::TrialDescription& trial : tessera::LoadSpecimenYaml(t.specimen_file).trials)
        if (trial.data) plan.Input(trial.data->file);
    }
    for (const tessera::TruthDescription& t : loaded)
      for (const std::string& rel : tessera::SynthesisOutputs(t)) plan.Output(rel, t.source_file);
  }
  int failures = 0;
  for (const tessera::TruthDescription& t : loaded) {
    const tessera::SynthesisSummary s = tessera::Synthesize(t, out);
    if (!s.ok) {
      std::fprintf(stderr, "tessera: %s: %s\n", t.name.c_str(), s.message.c_str());
      ++failures;
      continue;
    }
    std::printf("%s: %zu trial file(s), specimen %s, surviving noise %.5f mm\n", t.name.c_str(),
                s.data_files.size(), s.specimen_yaml.c_str(),
                tessera::units::MToMm(s.surviving_displacement_noise));
  }
  return failures ? kExitFailedRun : kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return kExitBadInput;
  }
  // `tessera help`, or --help / -h anywhere (after a command too).
  bool help = std::strcmp(argv[1], "help") == 0;
  for (int i = 1; i < argc && !help; ++i)
    help = std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0;
  if (help) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const std::string command = argv[1];
  // Every solve's end is in the summaries; Ceres's glog lines are not
  // wanted among the progress lines (calibrate/ceres_logging.h).
  tessera::SetCeresLogging(false);
  try {
    if (command == "simulate") return RunSimulate(ParseSimulate(argc, argv));
    if (command == "synthesize") return RunSynthesize(argc, argv);
    if (command == "calibrate") return RunCalibrate(argc, argv);
    if (command == "doe") return RunDoe(argc, argv);
    if (command == "diagnose") return RunDiagnose(argc, argv);
    if (command == "indent") return RunIndent(argc, argv);
    if (command == "report") return RunReport(argc, argv);
    throw UsageError("unknown command '" + command + "'");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "tessera: %s\n\n%s", e.what(), kUsage);
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "tessera: %s\n", e.what());
    return kExitBadInput;
  } catch (const tessera::TrialFileError& e) {
    std::fprintf(stderr, "tessera: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tessera: %s\n", e.what());
    return kExitFailedRun;
  }
}
