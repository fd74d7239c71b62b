#pragma once
// Synthetic experiments with a known truth (issue 3).
//
// `tessera synthesize TRUTH.yaml --out DIR` reads a truth description (a base
// specimen YAML, the parameter set taken as truth, a seed, the recording, the
// noise and the effects of fixtures/effects.h), simulates each trial with the
// truth, and writes, in DIR:
//   <name>.yaml                 the specimen, `synthetic: true`, whose trials
//                               reference their data files (what a consumer
//                               reads; it holds no truth beyond the base file);
//   data/<trial>.csv            raw recordings as a tester export would give:
//                               100 Hz, rest before and after the profile, the
//                               start-up transient, noise and quantization;
//   manifests/<name>.manifest.json  the truth: parameters, seed, noise, effects,
//                               and the noise that survives the preprocessing.
// The truth never appears in the data or the specimen file. Reruns with the
// same seed give byte-identical files.
//
// The recording of one trial (times from 0 at the first sample):
//   [0, pre)                 at rest under the profile's initial force;
//   [pre, pre + takeup_time) the start-up transient seen at the beginning of
//                            every trial (3.3): a raised-cosine excursion of
//                            the displacement reading of height `takeup`,
//                            fast enough (about 70 mm/s after the 10 Hz
//                            filter for 4 mm in 0.1 s) to fire the 50 mm/s
//                            trigger of the thesis's trimming; the load is
//                            unchanged (a tester artefact, not the specimen's);
//   [pre + takeup_time, ...) the profile: displacement d(t) of the truth's
//                            simulation, load = the force actually applied
//                            (the command through the tester's control error);
//   then post seconds holding the load it reached: the tester holds the
//                            force applied at the profile's end (its command
//                            column holds that force too, so the lag acts
//                            up to the profile's end only), while the
//                            specimen keeps creeping under it.
// Noise: Gaussian (seeded, Box-Muller on mt19937_64, portable) added to every
// displacement and load sample, then quantization to the stated quanta.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fixtures/effects.h"
#include "fixtures/vblock_rig.h"

namespace tessera {

struct RecordingOptions {
  double sample_rate = 100.0;      // Hz
  double pre = 2.0;                // s at rest before the transient
  double post = 1.0;               // s after the profile
  double takeup = 4.0e-3;          // m, height of the start-up transient
  double takeup_time = 0.1;        // s, its duration
};

struct NoiseOptions {
  double displacement_sd = 5e-6;        // m (LVDT)
  double displacement_quantum = 0.1e-6; // m
  double load_sd = 0.01;                // N (load cell)
  double load_quantum = 0.001;          // N
};

struct TruthDescription {
  std::string source_file;
  std::string name;                // the synthesized specimen's name
  std::string specimen_file;       // base specimen YAML (absolute)
  std::string parameter_set = "optimized";
  std::uint64_t seed = 1;
  // s, engine step of the truth's simulation: the default step of every
  // fit (RigOptions::time_step), so a noise-only twin's model is its truth's.
  double time_step = RigOptions{}.time_step;
  // s, the truth's rest at the initial force after iDisp (RigOptions::
  // rest_duration): the specimen is at rest when the recording starts.
  double rest = RigOptions{}.rest_duration;
  std::vector<std::string> trials; // empty: all of the base specimen's trials
  RecordingOptions recording;
  NoiseOptions noise;
  // `effects:` of the truth YAML, a list of `name: {key: value}` with keys
  // carrying units (EffectSet::ParameterKey: time_constant_s, dead_time_s,
  // stiffness_ratio, relaxation_time_s, slip_force_N,
  // slip_damping_N_s_per_m). The tester's control error acts on
  // the applied load; the others inside the truth's model (RigOptions::
  // effects).
  std::vector<EffectEntry> effects;
  // Error measures skip this long after the trigger (written into the
  // synthesized specimen's preprocessing): the transient's tail.
  double skip_after_trigger = 0.25; // s
  // Written into the ramp trials' preprocessing (ELF-3200: 0.9502, 4.1.1).
  std::optional<double> ramp_stop_fraction;
  // What drives the synthesized specimen's models (its trials' data.drive;
  // `drive:` measured_load, command or recorded_command). A tester's control
  // error in the truth is missing from a model only when a command drives
  // it: recorded_command, the data's command column in the data's own time
  // base, is the one that lines up with the recorded load.
  TrialDataDescription::Drive drive = TrialDataDescription::Drive::kMeasuredLoad;
};

// @throws SpecimenYamlError (file, line, key) for bad input.
TruthDescription LoadTruthYaml(const std::string& path);

struct SynthesisSummary {
  std::string specimen_yaml;
  std::string manifest;
  std::vector<std::string> data_files;
  // Standard deviation of the displacement noise left after the thesis's
  // filter: sd_out = sqrt(sum_k h_k^2) * sqrt(sd^2 + q^2/12), h the impulse
  // response of the zero-phase filter (FiltFilt of a unit impulse).
  double surviving_displacement_noise = 0.0;  // m
  bool ok = true;
  std::string message;
};

SynthesisSummary Synthesize(const TruthDescription& truth, const std::string& out_dir);

// The files Synthesize(truth, out_dir) writes, relative to out_dir:
// <truth>.yaml, manifests/<truth>.manifest.json and data/<trial>.csv per
// synthesized trial. @throws as LoadSpecimenYaml for the truth's base.
std::vector<std::string> SynthesisOutputs(const TruthDescription& truth);

// sqrt(sum h^2) of FiltFilt's impulse response for the 2nd-order Butterworth
// at cutoff/sample rate (0.40839 at 10 Hz / 100 Hz).
double FiltFiltNoiseGain(double cutoff_hz, double sample_rate_hz);

}  // namespace tessera
