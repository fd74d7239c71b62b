#include "calibrate/effect_screen.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

// The CI twin (tests/testing/ci_twin.h: a 10 s sine to fit, a ramp to
// validate) synthesized with `effect` (a truth file's effects entry; empty:
// noise only) and screened at its truth, the "optimized" set, with the base
// model: the diagnosis on data whose effect the model withholds.
struct Screened {
  EffectScreenSummary summary;
  double noise = 0.0;  // m, the surviving noise
};

Screened ScreenTwin(const std::string& effect, const std::vector<EffectEntry>& candidates) {
  const fs::path root =
      fs::temp_directory_path() / ("tessera_effect_screen." + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  std::ofstream(root / "base.yaml") << testing::CiTwinBaseYaml();
  std::ofstream truth_file(root / "twin.truth.yaml");
  truth_file << "schema_version: 1\ntruth: twin\nspecimen: base.yaml\nseed: 7\n";
  if (!effect.empty()) truth_file << "effects:\n  - " << effect << "\n";
  truth_file.close();
  const SynthesisSummary synthesized =
      Synthesize(LoadTruthYaml((root / "twin.truth.yaml").string()), (root / "out").string());
  EXPECT_TRUE(synthesized.ok) << synthesized.message;
  const PreparedSpecimen prepared =
      PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string()));
  ParameterSetFile set;
  set.source_file = "optimized";
  set.set = SelectParameterSet(prepared.description, "optimized");
  EffectScreenOptions options;
  options.candidates = candidates;
  Screened out;
  out.summary = ScreenEffects(prepared, set, options);
  out.noise = synthesized.surviving_displacement_noise;
  fs::remove_all(root);
  return out;
}

// One candidate of each kind, at the magnitudes the twins below carry (the
// tester's lag at 0.1 s: these twins have none).
std::vector<EffectEntry> ThreeCandidates() {
  return {{"tester_control_error", {{"time_constant", 0.1}}},
          {"viscoelastic_relaxation", {{"stiffness_ratio", 0.3}, {"relaxation_time", 2.0}}},
          {"grip_slip", {{"slip_force", 6.0}}}};
}

// Thresholds. With the effect the data carry in the model, the refit's fit
// RMSE is the noise's: the shipped trials' fits end at 0.93-1.37 x the
// surviving noise (FitOptions::validation_noise_ratio), hence 1.5 x. The
// score is a Gauss-Newton step from the truth, where the model with the
// effect is exact: it predicts the refit's RMSE to within the refit's own
// scatter about the noise (measured 0.00170 against 0.00179 and 0.00178 mm),
// hence 20 %. Its amplitude is the fraction of the effect's change the data
// carry: 1 here, to the noise's share of it (measured 0.999 and 0.980),
// within 0.1 or kAmplitudeSigmas of its standard error, whichever is wider.
// That error is the noise's share computed from the residuals
// (EffectCandidateResult::amplitude_standard_error). On noise-only twins of
// seeds 1-5 and 7 the tester's lag came out at 0.196, -0.070, -0.038,
// 0.042, 0.115 and 0.009: a fixed 0.1 held on seed 7 by luck. On a twin
// whose segments do not chatter (session 35's trial of the nearer-surface
// contact) the errors were 0.18-0.31 (lag) and 0.11-0.17 (branch) and the
// amplitudes spread about 1.5 x them, hence 4.
constexpr double kNoiseRatio = 1.5;
constexpr double kPredictionTolerance = 0.2;
constexpr double kAmplitudeTolerance = 0.1;
constexpr double kAmplitudeSigmas = 4.0;

// Where an amplitude must lie about its expected value: kAmplitudeTolerance
// or kAmplitudeSigmas standard errors, whichever is wider.
double AmplitudeBand(const EffectCandidateResult& c) {
  EXPECT_TRUE(std::isfinite(c.amplitude_standard_error)) << c.candidate.name;
  return std::max(kAmplitudeTolerance, kAmplitudeSigmas * c.amplitude_standard_error);
}

// The screen's top candidate is `effect`, explains the data and, refitted,
// reaches the noise on the sine and on the held-out ramp, as the score
// predicted, with the effect's change wanted whole; no other explains.
void ExpectTheEffectFoundAndExplained(const Screened& s, const std::string& effect) {
  const EffectScreenSummary& sum = s.summary;
  ASSERT_TRUE(sum.ok) << sum.message;
  ASSERT_FALSE(sum.candidates.empty());
  const EffectCandidateResult& top = sum.candidates.front();
  EXPECT_EQ(top.candidate.name, effect);
  EXPECT_EQ(top.verdict, "explains") << top.message;
  ASSERT_TRUE(top.refit.done && top.refit.end.ok) << top.refit.message;
  EXPECT_LT(top.refit.end.fit_rmse, kNoiseRatio * s.noise);
  EXPECT_LT(top.refit.end.validation_rmse, kNoiseRatio * s.noise);
  EXPECT_NEAR(top.amplitude, 1.0, AmplitudeBand(top));
  EXPECT_NEAR(top.predicted_rmse, top.refit.end.fit_rmse, kPredictionTolerance * top.refit.end.fit_rmse);
  for (size_t i = 1; i < sum.candidates.size(); ++i)
    EXPECT_NE(sum.candidates[i].verdict, "explains") << sum.candidates[i].candidate.name;
}

// Horns slipping in their vises beyond 6 N per axis (the twin's sine pulls
// 4-40 N): the base model misses by 0.38 mm (the residual signature's
// drift, calibrate/residual_signature_test.cc). The screen ranks grip slip
// first, its refit reaches the noise on the sine and on the ramp it never
// saw, where the control (the base model refitted the same way) cannot
// (measured 0.049 / 0.037 mm against 0.0018 / 0.0022 mm).
TEST(EffectScreenTest, GripSlipInTheDataIsFoundExplainedAndConfirmedOnTheRamp) {
  const Screened s = ScreenTwin("grip_slip: {slip_force_N: 6}", ThreeCandidates());
  ExpectTheEffectFoundAndExplained(s, "grip_slip");
  const EffectScreenSummary& sum = s.summary;
  ASSERT_FALSE(sum.candidates.empty());
  const EffectCandidateResult& top = sum.candidates.front();
  EXPECT_GT(sum.control.end.fit_rmse, 10.0 * s.noise);  // the base model cannot
  EXPECT_GT(top.fit_shrink, 0.9);
  EXPECT_GT(top.validation_shrink, 0.9);
  // The base at the truth misses by the effect's whole change.
  EXPECT_NEAR(sum.base.fit_rmse, top.change_rms, 0.05 * top.change_rms);
  const std::string json = EffectScreenToJson(sum).Dump();
  EXPECT_NE(json.find("\"verdict\": \"explains\""), std::string::npos);
  EXPECT_NE(json.find("\"slip_force_N\": 6"), std::string::npos);
  EXPECT_NE(json.find("\"amplitude_standard_error\": "), std::string::npos);
  EXPECT_NE(EffectScreenToMarkdown(sum).find("| 1 | grip_slip:slip_force_N=6 | explains |"), std::string::npos);
}

// A Maxwell branch (k = 0.3 K_theta, tau = 2 s) stiffens the response; at
// the truth the base model misses by 0.0076 mm (about 4 x the noise). The
// screen ranks the branch first and its refit reaches the noise on both
// trials, where the control stays above it on the ramp (measured 0.0031 /
// 0.0061 mm against 0.0018 / 0.0022; under session 37's one-way law at the
// lip 0.0032 / 0.0065 against 0.0018 / 0.0021, the amplitude 1.00 +- 0.06).
// (Under the laws of sessions 35 and 36, whose twin peaked 4 % higher, the
// tissue mimicked the branch on the sine to within the noise and nothing
// gained; under the one-way law the twin peaks where the face rule's did.)
TEST(EffectScreenTest, ViscoelasticRelaxationInTheDataIsFoundAndExplained) {
  const Screened s =
      ScreenTwin("viscoelastic_relaxation: {stiffness_ratio: 0.3, relaxation_time_s: 2}", ThreeCandidates());
  ExpectTheEffectFoundAndExplained(s, "viscoelastic_relaxation");
  ASSERT_FALSE(s.summary.candidates.empty());
  EXPECT_GT(s.summary.candidates.front().validation_shrink, 0.3);
}

// Noise only: the base model at the truth is at the noise, so no candidate
// scores a shrink and nothing is refitted (no false alarm); grips at 1 kN,
// far above the load, change nothing the data could show.
TEST(EffectScreenTest, OnNoiseOnlyDataNothingExplainsAndFarGripsChangeNothing) {
  std::vector<EffectEntry> candidates = ThreeCandidates();
  candidates.back().parameters["slip_force"] = 1e3;
  const Screened s = ScreenTwin("", candidates);
  const EffectScreenSummary& sum = s.summary;
  ASSERT_TRUE(sum.ok) << sum.message;
  EXPECT_LT(sum.base.fit_rmse, kNoiseRatio * s.noise);
  EXPECT_FALSE(sum.control.done);
  ASSERT_EQ(sum.candidates.size(), 3u);
  for (const EffectCandidateResult& c : sum.candidates) {
    EXPECT_FALSE(c.refit.done) << c.candidate.name;
    if (c.candidate.name == "grip_slip") {
      EXPECT_EQ(c.verdict, "no change");
      EXPECT_EQ(&c, &sum.candidates.back());  // ranked after the scored ones
    } else {
      EXPECT_EQ(c.verdict, "no gain") << c.candidate.name;
      // The data want none of it: |a| at the noise's share.
      EXPECT_LT(std::abs(c.amplitude), kAmplitudeSigmas * c.amplitude_standard_error) << c.candidate.name;
      EXPECT_GT(c.amplitude_standard_error, 0.0) << c.candidate.name;
    }
  }
  // J + 1 base simulation of the sine, 1 of the ramp, and one sine per
  // candidate: 1 + 12 + 1 + 3 (no probe of an unchanged trial is skipped:
  // the twin has one fit trial).
  EXPECT_EQ(sum.simulations, 1 + sum.free_unknowns + 1 + 3);
}

// Scored on every trial with data (score_trials "all": the ramp with its
// own iDisp unknown): on noise-only data the same verdicts, nothing
// refitted, and the linearized base at the noise over both trials.
TEST(EffectScreenTest, ScoringEveryTrialOnNoiseOnlyDataFindsNothingEither) {
  const fs::path root = fs::temp_directory_path() / ("tessera_effect_screen_all." + std::to_string(::getpid()));
  const SynthesisSummary synthesized = testing::SynthesizeCiTwin(root, 7);
  ASSERT_TRUE(synthesized.ok) << synthesized.message;
  const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string()));
  ParameterSetFile set;
  set.source_file = "optimized";
  set.set = SelectParameterSet(prepared.description, "optimized");
  EffectScreenOptions o;
  o.candidates = ThreeCandidates();
  o.score_trials = "all";
  const EffectScreenSummary s = ScreenEffects(prepared, set, o);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(s.score_trials, "all");
  EXPECT_EQ(s.free_unknowns, 11 + 2);  // the tissue, the sine's and the ramp's iDisps
  EXPECT_LT(s.predicted_base_rmse, kNoiseRatio * synthesized.surviving_displacement_noise);
  EXPECT_FALSE(s.control.done);
  for (const EffectCandidateResult& c : s.candidates) {
    EXPECT_EQ(c.verdict, "no gain") << c.candidate.name << ": " << c.message;
    EXPECT_FALSE(c.refit.done);
  }
  EXPECT_NE(EffectScreenToJson(s).Dump().find("\"score_trials\": \"all\""), std::string::npos);
  fs::remove_all(root);
}

TEST(EffectScreenTest, RejectsACandidateTheBaseModelHasAndBadOptions) {
  const fs::path root = fs::temp_directory_path() / ("tessera_effect_screen_bad." + std::to_string(::getpid()));
  ASSERT_TRUE(testing::SynthesizeCiTwin(root, 7).ok);
  const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string()));
  ParameterSetFile set;
  set.source_file = "optimized";
  set.set = SelectParameterSet(prepared.description, "optimized");
  EffectScreenOptions o;
  o.rig.effects = EffectSet::FromEntries({{"grip_slip", {{"slip_force", 6.0}}}});
  o.candidates = {{"grip_slip", {{"slip_force", 10.0}}}};
  try {
    ScreenEffects(prepared, set, o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("already has grip_slip"), std::string::npos) << e.what();
  }
  // The defaults without the base model's effect: the other two, three each.
  const std::vector<EffectEntry> defaults = DefaultEffectCandidates(o.rig.effects);
  EXPECT_EQ(defaults.size(), 6u);
  for (const EffectEntry& e : defaults) EXPECT_NE(e.name, "grip_slip");
  // A start outside the bounds (iDisp 5 mm, beyond +-2) is named.
  ParameterSetFile far = set;
  far.trial_initial_displacement["twin-sine"] = 5e-3;
  EXPECT_THROW(CheckEffectScreenInputs(prepared.description, far, EffectScreenOptions{}), std::invalid_argument);
  EffectScreenOptions bad;
  bad.refit_iterations = 0;
  EXPECT_THROW(ScreenEffects(prepared, set, bad), std::invalid_argument);
  bad = EffectScreenOptions{};
  bad.candidates = {{"grip_slip", {{"slip_force", -1.0}}}};  // the catalogue's range
  EXPECT_THROW(ScreenEffects(prepared, set, bad), std::invalid_argument);
  bad = EffectScreenOptions{};
  bad.candidates.clear();
  EXPECT_THROW(ScreenEffects(prepared, set, bad), std::invalid_argument);
  fs::remove_all(root);
}

}  // namespace
}  // namespace tessera
