#include "io/synthesize.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <set>

#include <yaml-cpp/yaml.h>

#include "engine/units.h"
#include "fixtures/load_profile.h"
#include "fixtures/vblock_rig.h"
#include "io/atomic_file.h"
#include "io/butterworth_filter.h"
#include "io/json_writer.h"
#include "io/simulation_export.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/yaml_file.h"
#include "io/trial_csv.h"
#include "io/trial_data.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// ---- Truth YAML ---------------------------------------------------------

struct Reader {
  std::string file;
  [[noreturn]] void Fail(const YAML::Node& n, const std::string& key, const std::string& what) const {
    const YAML::Mark m = n.Mark();
    const bool null = m.is_null() || m.line < 0;
    throw SpecimenYamlError(file, null ? 1 : m.line + 1, null ? 1 : m.column + 1, key, what);
  }
  // A mapping's key: a plain scalar (a key that is a list or a mapping,
  // `[x]: 1`, is an error at it, not yaml-cpp's "bad conversion").
  std::string Key(const YAML::Node& key, const std::string& path) const {
    if (!key.IsScalar()) Fail(key, path.empty() ? "(root)" : path, "wrong type: a key must be a plain name");
    return key.Scalar();
  }
  void CheckKeys(const YAML::Node& map, const std::string& path,
                 const std::set<std::string>& allowed) const {
    if (!map.IsMap()) Fail(map, path, "wrong type: expected a mapping");
    for (auto it = map.begin(); it != map.end(); ++it) {
      const std::string k = Key(it->first, path);
      if (!allowed.count(k)) Fail(it->first, path.empty() ? k : path + "." + k, "unknown key");
    }
  }
  double Number(const YAML::Node& map, const std::string& key, const std::string& path,
                double def, double lo, bool lo_open, double hi = INFINITY) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    double v;
    if (!n.IsScalar() || IsStringScalar(n) || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      Fail(n, path + key, "wrong type: expected a finite number");
    if ((lo_open ? !(v > lo) : !(v >= lo)) || !(v <= hi)) {
      char range[96];
      if (std::isfinite(hi))
        std::snprintf(range, sizeof(range), "in %s%g, %g]", lo_open ? "(" : "[", lo, hi);
      else
        std::snprintf(range, sizeof(range), "%s %g", lo_open ? ">" : ">=", lo);
      Fail(n, path + key, std::string("out of range: must be ") + range);
    }
    return v;
  }
  std::string String(const YAML::Node& map, const std::string& key, const std::string& path) const {
    const YAML::Node n = map[key];
    if (!n) Fail(map, path + key, "missing required key");
    if (!n.IsScalar() || n.Scalar().empty()) Fail(n, path + key, "wrong type: expected a string");
    return n.Scalar();
  }
};

}  // namespace

TruthDescription LoadTruthYaml(const std::string& path) {
  Reader r{path};
  YAML::Node root = LoadYamlFile(path);
  r.CheckKeys(root, "", {"schema_version", "truth", "specimen", "parameter_set", "seed",
                         "time_step_s", "rest_s", "trials", "recording", "noise", "effects",
                         "skip_after_trigger_s", "ramp_stop_fraction", "drive"});
  if (r.Number(root, "schema_version", "", 0, 0, false) != 1.0)
    r.Fail(root["schema_version"] ? root["schema_version"] : root, "schema_version",
           "must be 1");
  TruthDescription t;
  t.source_file = path;
  t.name = r.String(root, "truth", "");
  // It names the synthesized specimen and its files (as a specimen's name,
  // io/specimen_yaml.cc): nothing may land outside the output folder.
  if (!IsPortableFileName(t.name))
    r.Fail(root["truth"], "truth", "out of range: '" + t.name + "': " + kPortableFileNameRule);
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  t.specimen_file = (base / r.String(root, "specimen", "")).lexically_normal().string();
  if (!fs::exists(t.specimen_file)) r.Fail(root["specimen"], "specimen", "no such file: " + t.specimen_file);
  if (root["parameter_set"]) t.parameter_set = r.String(root, "parameter_set", "");
  // The base specimen's own errors name its file; what this file asks of it
  // (a parameter set, trials) is checked at this file's keys below.
  const SpecimenDescription base_specimen = LoadSpecimenYaml(t.specimen_file);
  if (root["parameter_set"]) {
    try {
      SelectParameterSet(base_specimen, t.parameter_set);
    } catch (const std::invalid_argument& ex) {
      r.Fail(root["parameter_set"], "parameter_set", std::string("out of range: ") + ex.what());
    }
  }
  if (root["seed"]) {
    const YAML::Node n = root["seed"];
    unsigned long long v = 0;
    if (!DecodeDecimalInteger(n, &v)) r.Fail(n, "seed", "wrong type: expected a non-negative integer");
    t.seed = v;
  }
  t.time_step = r.Number(root, "time_step_s", "", t.time_step, RigOptions::kMinTimeStep, false,
                         RigOptions::kMaxTimeStep);
  t.rest = r.Number(root, "rest_s", "", t.rest, 0.0, false, RigOptions::kMaxRestDuration);
  t.skip_after_trigger = r.Number(root, "skip_after_trigger_s", "", t.skip_after_trigger, 0.0, false, 60.0);
  if (root["ramp_stop_fraction"]) {
    t.ramp_stop_fraction = r.Number(root, "ramp_stop_fraction", "", 1.0, 0.0, true, 1.0);
  }
  if (root["drive"]) {
    const std::string v = r.String(root, "drive", "");
    const std::vector<std::string>& names = DriveNames();
    const auto it = std::find(names.begin(), names.end(), v);
    if (it == names.end()) {
      std::string choices;
      for (size_t k = 0; k < names.size(); ++k)
        choices += (k == 0 ? "" : k + 1 == names.size() ? " or " : ", ") + names[k];
      r.Fail(root["drive"], "drive", "out of range: '" + v + "' (" + choices + ")");
    }
    t.drive = static_cast<TrialDataDescription::Drive>(it - names.begin());
  }
  if (const YAML::Node n = root["trials"]) {
    if (!n.IsSequence()) r.Fail(n, "trials", "wrong type: expected a list of trial names");
    for (size_t i = 0; i < n.size(); ++i) {
      const YAML::Node item = n[i];
      if (!item.IsScalar() || item.Scalar().empty())
        r.Fail(item, "trials[" + std::to_string(i) + "]", "wrong type: expected a trial name");
      bool known = false;
      std::string names;
      for (const TrialDescription& bt : base_specimen.trials) {
        known = known || bt.name == item.Scalar();
        names += (names.empty() ? "" : ", ") + bt.name;
      }
      if (!known)
        r.Fail(item, "trials[" + std::to_string(i) + "]",
               "out of range: the base specimen has no trial '" + item.Scalar() + "' (it has: " + names + ")");
      t.trials.push_back(item.Scalar());
    }
  }
  if (const YAML::Node n = root["recording"]) {
    r.CheckKeys(n, "recording", {"sample_rate_Hz", "pre_s", "post_s", "takeup_mm", "takeup_s"});
    RecordingOptions& o = t.recording;
    // A recording above twice the data's 10 Hz low-pass cutoff (its
    // preprocessing filters it) and at most 10 kHz, and at most an hour on
    // either side of the trial.
    o.sample_rate = r.Number(n, "sample_rate_Hz", "recording.", o.sample_rate, 20.0, true, 1e4);
    o.pre = r.Number(n, "pre_s", "recording.", o.pre, 0.0, false, 3600.0);
    o.post = r.Number(n, "post_s", "recording.", o.post, 0.0, false, 3600.0);
    o.takeup = units::MmToM(r.Number(n, "takeup_mm", "recording.", units::MToMm(o.takeup), 0.0, false, 100.0));
    o.takeup_time = r.Number(n, "takeup_s", "recording.", o.takeup_time, 0.0, true, 60.0);
  }
  if (const YAML::Node n = root["noise"]) {
    r.CheckKeys(n, "noise", {"displacement_sd_mm", "displacement_quantum_mm", "load_sd_N", "load_quantum_N"});
    NoiseOptions& o = t.noise;
    // Noise far above any tester's (its displacements are a few mm, its
    // loads tens of N) is a mistake, not an experiment.
    o.displacement_sd = units::MmToM(r.Number(n, "displacement_sd_mm", "noise.", units::MToMm(o.displacement_sd), 0, false, 10.0));
    o.displacement_quantum = units::MmToM(r.Number(n, "displacement_quantum_mm", "noise.", units::MToMm(o.displacement_quantum), 0, false, 1.0));
    o.load_sd = r.Number(n, "load_sd_N", "noise.", o.load_sd, 0, false, 100.0);
    o.load_quantum = r.Number(n, "load_quantum_N", "noise.", o.load_quantum, 0, false, 10.0);
  }
  if (const YAML::Node n = root["effects"]) {
    // effects: [{tester_control_error: {time_constant_s: 0.45, dead_time_s: 0}},
    //           {viscoelastic_relaxation: {stiffness_ratio: 0.3, relaxation_time_s: 2}}]
    if (!n.IsSequence()) r.Fail(n, "effects", "wrong type: expected a list of named effects");
    for (size_t i = 0; i < n.size(); ++i) {
      const YAML::Node item = n[i];
      const std::string p = "effects[" + std::to_string(i) + "]";
      if (!item.IsMap() || item.size() != 1) r.Fail(item, p, "expected one mapping 'name: {parameters}'");
      EffectEntry e;
      e.name = r.Key(item.begin()->first, p);
      const YAML::Node params = item.begin()->second;
      if (!params.IsNull()) {
        if (!params.IsMap()) r.Fail(params, p + "." + e.name, "wrong type: expected a mapping");
        for (auto it = params.begin(); it != params.end(); ++it) {
          std::string key = r.Key(it->first, p + "." + e.name);
          double v;
          if (!it->second.IsScalar() || IsStringScalar(it->second) || !YAML::convert<double>::decode(it->second, v))
            r.Fail(it->second, p + "." + e.name + "." + key, "wrong type: expected a number");
          // Keys carry units (time_constant_s; dimensionless ones bare,
          // stiffness_ratio), all SI already: the catalogue's key table.
          const std::string name = EffectSet::ParameterFromKey(e.name, key);
          if (name.empty()) {
            const std::vector<std::string> keys = EffectSet::ParameterKeys(e.name);
            if (keys.empty()) break;  // an unknown effect: reported below
            std::string known;
            for (const std::string& k : keys) known += (known.empty() ? "" : ", ") + k;
            r.Fail(it->first, p + "." + e.name + "." + key,
                   "unknown key (parameters carry units; known: " + known + ")");
          }
          e.parameters[name] = v;
        }
      }
      try {
        CheckEffectChangesSomething(e);  // ranges, and an entry that does nothing
      } catch (const std::invalid_argument& ex) {
        r.Fail(item, p, ex.what());
      }
      t.effects.push_back(e);
    }
    try {
      EffectSet::FromEntries(t.effects);
    } catch (const std::invalid_argument& ex) {
      r.Fail(n, "effects", ex.what());
    }
  }
  return t;
}

double FiltFiltNoiseGain(double cutoff_hz, double sample_rate_hz) {
  const FilterCoefficients f = DesignButterworthLowPass(cutoff_hz, sample_rate_hz, 2);
  // The impulse response of the zero-phase filter decays within ~1 s at
  // these rates; 20 s of zeros either side leaves no truncation.
  const size_t half = static_cast<size_t>(std::ceil(20.0 * sample_rate_hz));
  std::vector<double> x(2 * half + 1, 0.0);
  x[half] = 1.0;
  const std::vector<double> h = FiltFilt(f, x);
  double s = 0.0;
  for (double v : h) s += v * v;
  return std::sqrt(s);
}

namespace {

// Standard normal deviates from mt19937_64 by Box-Muller: the same sequence
// on every platform (std::normal_distribution is implementation-defined).
class Gaussian {
 public:
  explicit Gaussian(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (static_cast<double>(rng_() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    const double u2 = static_cast<double>(rng_() >> 11) * 0x1.0p-53;          // [0, 1)
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * units::kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * units::kPi * u2);
  }

 private:
  std::mt19937_64 rng_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

double Quantize(double v, double q) { return q > 0.0 ? q * std::round(v / q) : v; }

// SplitMix64: independent per-trial seeds from the truth's seed.
std::uint64_t TrialSeed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Interpolate(const std::vector<double>& t, const std::vector<double>& y, double x) {
  if (x <= t.front()) return y.front();
  if (x >= t.back()) return y.back();
  const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), x) - t.begin());
  const double u = (x - t[k - 1]) / (t[k] - t[k - 1]);
  return y[k - 1] + u * (y[k] - y[k - 1]);
}

}  // namespace

std::vector<std::string> SynthesisOutputs(const TruthDescription& truth) {
  std::vector<std::string> out = {truth.name + ".yaml", "manifests/" + truth.name + ".manifest.json"};
  for (const TrialDescription& t : LoadSpecimenYaml(truth.specimen_file).trials)
    if (truth.trials.empty() || std::count(truth.trials.begin(), truth.trials.end(), t.name))
      out.push_back("data/" + t.name + ".csv");
  return out;
}

SynthesisSummary Synthesize(const TruthDescription& truth, const std::string& out_dir) {
  SynthesisSummary summary;
  const SpecimenDescription base = LoadSpecimenYaml(truth.specimen_file);
  const ParameterSet params = SelectParameterSet(base, truth.parameter_set);
  const EffectSet effects = EffectSet::FromEntries(truth.effects);
  std::vector<const TrialDescription*> trials;
  for (const TrialDescription& t : base.trials)
    if (truth.trials.empty() || std::count(truth.trials.begin(), truth.trials.end(), t.name))
      trials.push_back(&t);
  for (const std::string& n : truth.trials) {
    bool found = false;
    for (const TrialDescription& t : base.trials) found = found || t.name == n;
    if (!found)
      throw std::invalid_argument(truth.source_file + ": base specimen has no trial '" + n + "'");
  }
  const PreparedSpecimen prepared = PrepareSpecimen(base);
  RigOptions options;
  options.time_step = truth.time_step;
  options.rest_duration = truth.rest;
  options.output_period = 1.0 / truth.recording.sample_rate;
  // The effects inside the model (the tester's control error acts on the
  // load below, with the recording's post period).
  options.effects = effects;
  options.effects.tester_control_error.reset();
  const AlignmentSummary aligned =
      AlignInVBlock(prepared.rig, SelectParameterSet(base, "initial").tissue, options);
  if (!aligned.ok) {
    summary.ok = false;
    summary.message = aligned.message;
    return summary;
  }
  MakeDirectories(out_dir + "/data");
  MakeDirectories(out_dir + "/manifests");
  for (const char* sub : {"", "/data", "/manifests"}) RemoveOrphanedTemporaries(out_dir + sub);
  const std::string manifest_rel = "manifests/" + truth.name + ".manifest.json";
  const RecordingOptions& rec = truth.recording;
  const NoiseOptions& noise = truth.noise;
  const double dt = 1.0 / rec.sample_rate;

  JsonValue manifest = JsonValue::Object();
  manifest.Set("synthetic", true);
  manifest.Set("truth", truth.name);
  manifest.Set("truth_file", fs::path(truth.source_file).filename().string());
  manifest.Set("base_specimen", fs::path(truth.specimen_file).filename().string());
  manifest.Set("parameter_set", truth.parameter_set);
  manifest.Set("parameters", ParameterSetToJson(params));
  manifest.Set("seed", JsonValue::Unsigned(truth.seed));
  manifest.Set("time_step_s", truth.time_step);
  manifest.Set("rest_s", truth.rest);
  manifest.Set("effects", EffectSetToJson(effects));
  JsonValue nj = JsonValue::Object();
  nj.Set("displacement_sd_mm", units::MToMm(noise.displacement_sd));
  nj.Set("displacement_quantum_mm", units::MToMm(noise.displacement_quantum));
  nj.Set("load_sd_N", noise.load_sd);
  nj.Set("load_quantum_N", noise.load_quantum);
  const double gain = FiltFiltNoiseGain(10.0, rec.sample_rate);
  summary.surviving_displacement_noise =
      gain * std::sqrt(noise.displacement_sd * noise.displacement_sd +
                       noise.displacement_quantum * noise.displacement_quantum / 12.0);
  nj.Set("filter_noise_gain", gain);
  nj.Set("surviving_displacement_noise_mm", units::MToMm(summary.surviving_displacement_noise));
  nj.Set("surviving_noise_method",
         "sd * sqrt(sum h^2), h = impulse response of the 10 Hz 2nd-order Butterworth "
         "filtfilt at the sample rate; quantization as uniform noise of variance q^2/12");
  manifest.Set("noise", nj);
  JsonValue trial_json = JsonValue::Array();

  // The specimen file: the base YAML with synthetic, manifest and data added.
  YAML::Node doc = YAML::LoadFile(truth.specimen_file);
  doc["specimen"] = truth.name;
  doc["synthetic"] = true;
  doc["manifest"] = manifest_rel;
  const fs::path base_dir = fs::path(truth.specimen_file).parent_path();
  if (doc["geometry"] && doc["geometry"]["stl"] && doc["geometry"]["stl"]["file"]) {
    const fs::path stl = (base_dir / doc["geometry"]["stl"]["file"].as<std::string>()).lexically_normal();
    doc["geometry"]["stl"]["file"] =
        fs::relative(stl, fs::absolute(out_dir)).string();
  }
  YAML::Node kept(YAML::NodeType::Sequence);

  for (size_t ti = 0; ti < trials.size(); ++ti) {
    const TrialDescription& t = *trials[ti];
    // The force actually applied: the command through the tester's control
    // error, then held at its last value for the recording's post period
    // (the specimen keeps creeping under it).
    LoadProfile actual = ApplyTesterControlError(
        t.load, effects.tester_control_error.value_or(TesterControlError{}), truth.time_step);
    if (rec.post > 0.0) {  // (a post period of 0 adds no sample: times must increase)
      actual.times.push_back(actual.times.back() + rec.post);
      actual.forces.push_back(actual.forces.back());
    }
    actual.duration = actual.times.back();
    const double idisp = t.initial_displacement.value_or(params.initial_displacement);
    const TrialResult r =
        RunVBlockTrial(prepared.rig, aligned, params.tissue, idisp, actual, options);
    if (!r.summary.ok()) {
      summary.ok = false;
      summary.message = t.name + ": truth simulation " + r.summary.message;
      return summary;
    }
    const TrialSeries& s = r.series;
    const double t_start = rec.pre, t_load = rec.pre + rec.takeup_time;
    const double t_end = t_load + s.time.back();
    const size_t n = static_cast<size_t>(std::floor(t_end / dt + 1e-9)) + 1;
    RawTrial raw;
    Gaussian gauss(TrialSeed(truth.seed, ti));
    for (size_t k = 0; k < n; ++k) {
      const double tk = k * dt;
      double d, f, c;
      if (tk < t_load) {
        // At rest under the initial force, with the start-up transient: a
        // raised-cosine excursion of the displacement reading.
        const double u = std::clamp((tk - t_start) / rec.takeup_time, 0.0, 1.0);
        d = s.displacement.front() + rec.takeup * (0.5 - 0.5 * std::cos(2.0 * units::kPi * u));
        f = s.force.front();
        c = CommandedForce(t.load, 0.0);
      } else {
        const double tau = tk - t_load;
        d = Interpolate(s.time, s.displacement, tau);
        f = Interpolate(s.time, s.force, tau);
        // After the profile the tester holds the force it reached: that is
        // its command then (a model driven by this column with the lag in
        // it holds that force too, as the truth did; with a dead time d it
        // follows the profile d longer).
        c = tau <= t.load.duration ? CommandedForce(t.load, tau) : actual.forces.back();
      }
      raw.time_s.push_back(tk);
      raw.displacement_m.push_back(Quantize(d + noise.displacement_sd * gauss(), noise.displacement_quantum));
      raw.load_N.push_back(Quantize(f + noise.load_sd * gauss(), noise.load_quantum));
      raw.command.push_back(c);
    }
    TrialColumns cols;
    cols.displacement = "displacement_mm";
    cols.displacement_unit = "mm";
    cols.command = "command_N";
    cols.command_unit = "N";
    const std::string rel = "data/" + t.name + ".csv";
    const std::string file = out_dir + "/" + rel;
    WriteTrialCsv(file, raw,
                  {"synthetic: true", "written by tessera synthesize; specimen " + truth.name +
                                          ", trial " + t.name,
                   "manifest: " + manifest_rel, "seed: " + std::to_string(truth.seed)},
                  cols);
    summary.data_files.push_back(file);
    JsonValue tj = JsonValue::Object();
    tj.Set("trial", t.name);
    tj.Set("seed", JsonValue::Unsigned(TrialSeed(truth.seed, ti)));
    tj.Set("initial_displacement_mm", units::MToMm(idisp));
    tj.Set("profile_start_s", t_load);
    tj.Set("truth_max_displacement_mm", units::MToMm(r.summary.max_displacement));
    trial_json.Append(tj);

    // The trial's entry in the specimen file, with its data.
    for (const YAML::Node& item : doc["trials"]) {
      if (item["name"].as<std::string>() != t.name) continue;
      YAML::Node entry = YAML::Clone(item);
      YAML::Node data;
      data["file"] = rel;
      data["columns"]["time"] = "time_s";
      data["columns"]["time_unit"] = "s";
      data["columns"]["displacement"] = "displacement_mm";
      data["columns"]["displacement_unit"] = "mm";
      data["columns"]["load"] = "load_N";
      data["columns"]["load_unit"] = "N";
      data["columns"]["command"] = "command_N";
      data["columns"]["command_unit"] = "N";
      data["preprocessing"]["skip_after_trigger_s"] = truth.skip_after_trigger;
      if (truth.ramp_stop_fraction && t.load.shape == LoadShape::kRamp)
        data["preprocessing"]["ramp_stop_fraction"] = *truth.ramp_stop_fraction;
      if (truth.drive != TrialDataDescription::Drive::kMeasuredLoad) data["drive"] = DriveName(truth.drive);
      entry["data"] = data;
      kept.push_back(entry);
    }
  }
  doc["trials"] = kept;
  manifest.Set("trials", trial_json);
  summary.manifest = out_dir + "/" + manifest_rel;
  WriteFileAtomically(summary.manifest, manifest.Dump());
  YAML::Emitter emitter;
  emitter << doc;
  summary.specimen_yaml = out_dir + "/" + truth.name + ".yaml";
  WriteFileAtomically(summary.specimen_yaml,
                      "# SYNTHETIC specimen: written by `tessera synthesize " +
                          fs::path(truth.source_file).filename().string() +
                          "`; the experiments are simulated, not measured.\n"
                          "# The truth behind them is in the manifest, not here. Regenerate, "
                          "do not edit.\n" +
                          std::string(emitter.c_str()) + "\n");
  return summary;
}

}  // namespace tessera
