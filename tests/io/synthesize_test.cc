#include "io/synthesize.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "fixtures/vblock_rig.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/trial_data.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A coarse specimen with one short ramp: quick enough for the CI tier.
fs::path WriteTruth(const fs::path& dir, int seed) {
  fs::create_directories(dir);
  std::ofstream(dir / "base.yaml") << R"(schema_version: 1
specimen: base
knee: T
side: lateral
geometry:
  parametric: {}
segmentation:
  cell_angle_deg: 20
parameter_sets:
  optimized: {k_theta_N_per_mm: 600, damping_ratio_s: 0.225, toe_half_length_mm: 0.00675, initial_displacement_mm: 0.05}
trials:
  - name: short-ramp
    role: validate
    load: {shape: ramp, rate_N_per_s: 4, preload_N: 0.1, force_max_N: 0, duration_s: 12}
)";
  std::ofstream(dir / "t.truth.yaml") << "schema_version: 1\ntruth: twin\nspecimen: base.yaml\n"
                                      << "seed: " << seed << "\n"
                                      << "effects:\n  - tester_control_error: {time_constant_s: 0.05}\n";
  return dir / "t.truth.yaml";
}

TEST(FiltFiltNoiseGainTest, MatchesScipy) {
  // sqrt(sum h^2) for h = scipy.signal.filtfilt(*butter(2, 10/50), impulse),
  // computed once with scipy 1.17: 0.4083869646500568.
  EXPECT_NEAR(FiltFiltNoiseGain(10.0, 100.0), 0.4083869646500568, 1e-9);
}

class SynthesizeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test in its own process, possibly in parallel: one
    // folder per process.
    root_ = new fs::path(fs::temp_directory_path() /
                         ("tessera_synthesize_test." + std::to_string(::getpid())));
    fs::remove_all(*root_);
    const TruthDescription truth = LoadTruthYaml(WriteTruth(*root_ / "in", 7).string());
    summary_ = new SynthesisSummary(Synthesize(truth, (*root_ / "a").string()));
    Synthesize(truth, (*root_ / "b").string());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete summary_;
    delete root_;
  }
  static fs::path* root_;
  static SynthesisSummary* summary_;
};
fs::path* SynthesizeTest::root_ = nullptr;
SynthesisSummary* SynthesizeTest::summary_ = nullptr;

TEST_F(SynthesizeTest, RerunsWithTheSameSeedAreByteIdentical) {
  ASSERT_TRUE(summary_->ok) << summary_->message;
  for (const char* f : {"twin.yaml", "data/short-ramp.csv", "manifests/twin.manifest.json"})
    EXPECT_EQ(ReadAll(*root_ / "a" / f), ReadAll(*root_ / "b" / f)) << f;
}

TEST_F(SynthesizeTest, TheManifestHoldsEachTrialsNoiseSeedInAllItsDigits) {
  // The truth's seed 7, its only trial index 0: the trial's seed is
  // SplitMix64's output for 7 + 0x9E3779B97F4A7C15 (io/synthesize.cc,
  // TrialSeed), a 64-bit integer no double holds.
  std::uint64_t z = 7 + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const std::string manifest = ReadAll(*root_ / "a" / "manifests" / "twin.manifest.json");
  EXPECT_NE(manifest.find("\"seed\": 7,"), std::string::npos) << manifest;
  EXPECT_NE(manifest.find("\"seed\": " + std::to_string(z)), std::string::npos) << z << " in " << manifest;
}

TEST_F(SynthesizeTest, DataAreLabelledAndHoldNoTruth) {
  const std::string csv = ReadAll(*root_ / "a" / "data" / "short-ramp.csv");
  EXPECT_EQ(csv.rfind("# synthetic: true\n", 0), 0u);
  const std::string yaml = ReadAll(*root_ / "a" / "twin.yaml");
  EXPECT_NE(yaml.find("synthetic: true"), std::string::npos);
  // The effect's parameters live only in the manifest.
  EXPECT_EQ(yaml.find("tester_control_error"), std::string::npos);
  EXPECT_EQ(csv.find("tester_control_error"), std::string::npos);
  EXPECT_NE(ReadAll(*root_ / "a" / "manifests" / "twin.manifest.json").find("tester_control_error"),
            std::string::npos);
}

TEST_F(SynthesizeTest, TruthParametersReproduceTheDataToTheSurvivingNoise) {
  // Simulating the synthesized trial with the truth's own parameters leaves
  // only the noise that survives the preprocessing: RMSE within 10 % of
  // sd * sqrt(sum h^2) (the manifest's figure). Statistics: the filtered
  // noise is correlated over about 5 samples at 10 Hz / 100 Hz, so 1200
  // samples hold about 240 independent ones and the RMSE estimate scatters
  // by about 1/sqrt(2 * 240) = 4.6 %: 10 % is a two-sigma bound.
  const SpecimenDescription d = LoadSpecimenYaml((*root_ / "a" / "twin.yaml").string());
  const PreparedSpecimen p = PrepareSpecimen(d);
  const RigOptions options;
  const AlignmentSummary aligned =
      AlignInVBlock(p.rig, SelectParameterSet(d, "initial").tissue, options);
  const ParameterSet truth = SelectParameterSet(d, "optimized");
  ASSERT_EQ(d.trials.size(), 1u);
  ASSERT_TRUE(d.trials[0].data);
  const MeasuredTrial m = LoadMeasuredTrial(*d.trials[0].data);
  ASSERT_TRUE(m.trial.summary.ok()) << m.trial.summary.message;
  const TrialResult r = RunVBlockTrial(p.rig, aligned, truth.tissue, truth.initial_displacement,
                                       MeasuredLoadProfile(m), options);
  ASSERT_TRUE(r.summary.ok());
  const ErrorMeasures e = CompareWithMeasured(r.series, m);
  EXPECT_GT(e.samples, 200);
  EXPECT_NEAR(e.rmse / summary_->surviving_displacement_noise, 1.0, 0.10)
      << "rmse " << e.rmse << " m, noise " << summary_->surviving_displacement_noise << " m";
}

// Data synthesized with an effect in the truth's model, simulated back with
// the truth's parameters: with the effect in the model the residual is the
// surviving noise (within 10 %, as above); with the effect withheld the
// model misfits the ramp by far more. The diagnosis's premise, per effect.
struct WithheldEffectCase {
  const char* name;
  const char* effect_yaml;  // the truth's effects: entry
  const char* manifest_key;  // a parameter key the manifest must carry
};

class SynthesizeEffectTest : public ::testing::TestWithParam<WithheldEffectCase> {};

TEST_P(SynthesizeEffectTest, DataAreFittedAtTheNoiseOnlyByAModelWithTheEffect) {
  const WithheldEffectCase& c = GetParam();
  const fs::path dir = fs::temp_directory_path() /
                       ("tessera_synthesize_" + std::string(c.name) + "." + std::to_string(::getpid()));
  fs::remove_all(dir);
  WriteTruth(dir / "in", 3);
  std::ofstream(dir / "in" / "fx.truth.yaml")
      << "schema_version: 1\ntruth: fx\nspecimen: base.yaml\nseed: 3\n"
      << "effects:\n  - " << c.effect_yaml << "\n";
  const TruthDescription truth = LoadTruthYaml((dir / "in" / "fx.truth.yaml").string());
  const SynthesisSummary summary = Synthesize(truth, (dir / "out").string());
  ASSERT_TRUE(summary.ok) << summary.message;
  const std::string manifest = ReadAll(dir / "out" / "manifests" / "fx.manifest.json");
  EXPECT_NE(manifest.find("\"" + std::string(c.manifest_key) + "\""), std::string::npos) << manifest;

  const SpecimenDescription d = LoadSpecimenYaml((dir / "out" / "fx.yaml").string());
  const PreparedSpecimen p = PrepareSpecimen(d);
  const AlignmentSummary aligned =
      AlignInVBlock(p.rig, SelectParameterSet(d, "initial").tissue, RigOptions{});
  const ParameterSet set = SelectParameterSet(d, "optimized");
  const MeasuredTrial m = LoadMeasuredTrial(*d.trials.at(0).data);
  ASSERT_TRUE(m.trial.summary.ok()) << m.trial.summary.message;
  auto rmse = [&](const RigOptions& o) {
    const TrialResult r = RunVBlockTrial(p.rig, aligned, set.tissue, set.initial_displacement,
                                         MeasuredLoadProfile(m), o);
    EXPECT_TRUE(r.summary.ok()) << r.summary.message;
    return CompareWithMeasured(r.series, m).rmse;
  };
  RigOptions with;
  with.effects = EffectSet::FromEntries(truth.effects);
  const double noise = summary.surviving_displacement_noise;
  const double fit_with = rmse(with), fit_without = rmse(RigOptions{});
  std::printf("%s: RMSE / surviving noise %.3f with the effect, %.3f without\n", c.name,
              fit_with / noise, fit_without / noise);
  EXPECT_NEAR(fit_with / noise, 1.0, 0.10);
  EXPECT_GT(fit_without / noise, 3.0);
  fs::remove_all(dir);
}

// Measured: viscoelastic 1.02 with, 5.8 without (the branch stiffens the
// loading); grip slip 1.02 with, 149 without (an 8 N grip slides all the
// way up the ramp to 48 N, and the slip stays).
INSTANTIATE_TEST_SUITE_P(
    Effects, SynthesizeEffectTest,
    ::testing::Values(
        WithheldEffectCase{"viscoelastic",
                           "viscoelastic_relaxation: {stiffness_ratio: 0.5, relaxation_time_s: 1}",
                           "relaxation_time_s"},
        WithheldEffectCase{"grip", "grip_slip: {slip_force_N: 8, slip_damping_N_s_per_m: 1e5}",
                           "slip_force_N"}),
    [](const ::testing::TestParamInfo<WithheldEffectCase>& i) { return std::string(i.param.name); });

TEST(TruthYamlTest, EffectParameterKeysCarryTheirUnits) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_keys_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  std::ofstream(dir / "bad.truth.yaml")
      << "schema_version: 1\ntruth: x\nspecimen: base.yaml\neffects:\n"
      << "  - viscoelastic_relaxation: {stiffness_ratio: 0.3,\n      relaxation_time: 2}\n";
  try {
    LoadTruthYaml((dir / "bad.truth.yaml").string());
    FAIL() << "no exception";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 6);
    EXPECT_NE(std::string(e.what()).find("relaxation_time_s"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(TruthYamlTest, BadEffectNamesFileLineAndKey) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_yaml_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\n"
                                        << "effects:\n  - grip_slipp: {slip_s: 1}\n";
  try {
    LoadTruthYaml((dir / "bad.truth.yaml").string());
    FAIL() << "no exception";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 5);
    EXPECT_NE(std::string(e.what()).find("grip_slipp"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// Keys that are no names, list items that are no trial names and quoted
// numbers: errors at their line and key (they escaped as yaml-cpp's "bad
// conversion" without the file, or were read as numbers).
TEST(TruthYamlTest, MalformedKeysTrialsAndQuotedNumbersNameTheLineAndKey) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_types_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  struct Case {
    const char* text;
    int line;
    const char* key;
  };
  for (const Case& c : {Case{"[x]: 1\n", 4, "(root)"}, Case{"trials: [{a: 1}]\n", 4, "trials[0]"},
                        Case{"seed: \"1000\"\n", 4, "seed"}, Case{"seed: 0x10\n", 4, "seed"},
                        Case{"effects:\n  - tester_control_error: {time_constant_s: \"0.02\"}\n", 5,
                             "effects[0].tester_control_error.time_constant_s"},
                        Case{"effects:\n  - {[a]: 1}\n", 5, "effects[0]"}}) {
    std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\n" << c.text;
    try {
      LoadTruthYaml((dir / "bad.truth.yaml").string());
      ADD_FAILURE() << "no exception for " << c.text;
    } catch (const SpecimenYamlError& e) {
      EXPECT_EQ(e.line(), c.line) << c.text << e.what();
      EXPECT_EQ(e.key(), c.key) << c.text << e.what();
    }
  }
  // A seed with leading zeros is decimal (YAML 1.2), not octal.
  std::ofstream(dir / "ok.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\nseed: 0100\n";
  EXPECT_EQ(LoadTruthYaml((dir / "ok.truth.yaml").string()).seed, 100u);
  fs::remove_all(dir);
}

// Values the synthesis could not run (a 1e-12 s step had crashed it) or
// would write as null (a noise of 1e300 mm), and a truth name that would
// write outside the output folder: each an error at its line and key.
TEST(TruthYamlTest, OutOfRangeValuesAndUnsafeNamesNameTheLineAndKey) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_range_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  struct Case {
    const char* text;
    int line;
    const char* key;
  };
  for (const Case& c : {Case{"time_step_s: 1e-12\n", 4, "time_step_s"}, Case{"time_step_s: 0.5\n", 4, "time_step_s"},
                        Case{"rest_s: 1e9\n", 4, "rest_s"},
                        Case{"noise:\n  displacement_sd_mm: 1e300\n", 5, "noise.displacement_sd_mm"},
                        Case{"recording:\n  post_s: 1e300\n", 5, "recording.post_s"}}) {
    std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\n" << c.text;
    try {
      LoadTruthYaml((dir / "bad.truth.yaml").string());
      ADD_FAILURE() << "no exception for " << c.text;
    } catch (const SpecimenYamlError& e) {
      EXPECT_EQ(e.line(), c.line) << c.text;
      EXPECT_EQ(e.key(), c.key) << c.text;
      EXPECT_NE(std::string(e.what()).find("out of range: must be in"), std::string::npos) << e.what();
    }
  }
  // A string (here tagged !!str) where a number belongs.
  std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\nrest_s: !!str 2\n";
  try {
    LoadTruthYaml((dir / "bad.truth.yaml").string());
    ADD_FAILURE() << "no exception for rest_s: !!str 2";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 4);
    EXPECT_EQ(e.key(), "rest_s");
  }
  // An unknown drive names the choices, all of them (from DriveNames()).
  std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\ndrive: load\n";
  try {
    LoadTruthYaml((dir / "bad.truth.yaml").string());
    ADD_FAILURE() << "no exception for drive: load";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 4);
    EXPECT_EQ(e.key(), "drive");
    EXPECT_NE(std::string(e.what()).find("'load' (measured_load, command or recorded_command)"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: ../x\nspecimen: base.yaml\n";
  try {
    LoadTruthYaml((dir / "bad.truth.yaml").string());
    ADD_FAILURE() << "no exception for truth: ../x";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.key(), "truth");
    EXPECT_NE(std::string(e.what()).find("names output files"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// What a truth asks of its base specimen (a trial, a parameter set) and
// effects that would do nothing or cannot be integrated (times beyond an
// hour): errors at this file's line and key before anything is
// synthesized (a trial name was found only during the synthesis, after
// other truths' outputs were written, without line or key).
TEST(TruthYamlTest, WhatTheTruthAsksOfItsBaseAndIdleEffectsNameTheLineAndKey) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_base_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  struct Case {
    const char* text;
    int line;
    const char* key;
    const char* what;
  };
  for (const Case& c :
       {Case{"trials: [short-ramp, nope]\n", 4, "trials[1]", "no trial 'nope' (it has: short-ramp)"},
        Case{"parameter_set: bogus\n", 4, "parameter_set", "no parameter set 'bogus'"},
        Case{"effects:\n  - tester_control_error: {}\n", 5, "effects[0]", "changes nothing"},
        Case{"effects:\n  - viscoelastic_relaxation: {relaxation_time_s: 2}\n", 5, "effects[0]",
             "changes nothing"},
        Case{"effects:\n  - tester_control_error: {time_constant_s: 1e15}\n", 5, "effects[0]",
             "must be at most 3600"}}) {
    std::ofstream(dir / "bad.truth.yaml") << "schema_version: 1\ntruth: x\nspecimen: base.yaml\n" << c.text;
    try {
      LoadTruthYaml((dir / "bad.truth.yaml").string());
      ADD_FAILURE() << "no exception for " << c.text;
    } catch (const SpecimenYamlError& e) {
      EXPECT_EQ(e.line(), c.line) << c.text << e.what();
      EXPECT_EQ(e.key(), c.key) << c.text << e.what();
      EXPECT_NE(std::string(e.what()).find(c.what), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

// A recording without a post period (post_s: 0, in range) synthesizes: the
// hold point after the profile repeated its last time, and the run
// stopped on "recorded times must increase".
TEST(TruthYamlTest, ARecordingWithoutAPostPeriodSynthesizes) {
  const fs::path dir =
      fs::temp_directory_path() / ("tessera_truth_post_test." + std::to_string(::getpid()));
  WriteTruth(dir, 1);
  std::ofstream(dir / "p.truth.yaml") << "schema_version: 1\ntruth: p\nspecimen: base.yaml\nseed: 2\n"
                                      << "recording:\n  post_s: 0\n";
  const SynthesisSummary s = Synthesize(LoadTruthYaml((dir / "p.truth.yaml").string()), (dir / "out").string());
  EXPECT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(fs::exists(dir / "out" / "data" / "short-ramp.csv"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tessera
