// Nightly: the effect screen (calibrate/effect_screen.h) at the scale of a
// shipped specimen. The 14L lateral narrow truth (two sines fitted, three
// ramps held out) synthesized with an effect in place of its own (the
// tester's lag, which the measured load that drives the model carries
// anyway), screened at the truth's set with the default nine candidates:
// the effect the data carry ranks first and explains them, refitted to the
// noise on the sines and on the ramps the refit never saw.
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibrate/effect_screen.h"
#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// The shipped trials' fits end at 0.93-1.37 x the surviving noise
// (FitOptions::validation_noise_ratio): hence 1.5 x for a refit with the
// effect the data carry.
constexpr double kNoiseRatio = 1.5;

std::string CandidateText(const EffectCandidateResult& c) {
  std::string t = c.candidate.name;
  for (const auto& [k, v] : c.candidate.parameters) t += " " + k + "=" + std::to_string(v);
  return t + ": " + c.verdict + " " + c.message;
}

void ExpectFoundAndExplained(const EffectEntry& effect) {
  const fs::path root = fs::temp_directory_path() /
                        ("tessera_effect_screen_twin." + effect.name + "." + std::to_string(::getpid()));
  fs::remove_all(root);
  TruthDescription truth =
      LoadTruthYaml(std::string(TESSERA_SOURCE_DIR) + "/specimens/truths/14L-lateral-narrow.truth.yaml");
  truth.effects = {effect};
  const SynthesisSummary synthesized = Synthesize(truth, (root / "out").string());
  ASSERT_TRUE(synthesized.ok) << synthesized.message;
  const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml(synthesized.specimen_yaml));
  ParameterSetFile set;
  set.source_file = truth.parameter_set;
  set.set = SelectParameterSet(prepared.description, truth.parameter_set);
  const EffectScreenSummary s = ScreenEffects(prepared, set, EffectScreenOptions{});
  std::printf("%s\n", EffectScreenToMarkdown(s).c_str());
  ASSERT_TRUE(s.ok) << s.message;
  ASSERT_FALSE(s.candidates.empty());
  const EffectCandidateResult& top = s.candidates.front();
  EXPECT_EQ(top.candidate.name, effect.name);
  EXPECT_EQ(top.candidate.parameters, effect.parameters);
  EXPECT_EQ(top.verdict, "explains") << top.message;
  ASSERT_TRUE(top.refit.done && top.refit.end.ok) << top.refit.message;
  const double noise = synthesized.surviving_displacement_noise;
  EXPECT_LT(top.refit.end.fit_rmse, kNoiseRatio * noise);
  EXPECT_LT(top.refit.end.validation_rmse, kNoiseRatio * noise);
  // No other candidate is confirmed by the held-out ramps (measured on the
  // grip-slip twin: a 10 s branch fits the sines' creep, shrink 0.78, and
  // leaves the ramps at 0.12 mm, where the control has them: "fit only").
  for (size_t i = 1; i < s.candidates.size(); ++i)
    EXPECT_NE(s.candidates[i].verdict, "explains") << CandidateText(s.candidates[i]);
  fs::remove_all(root);
}

// A Maxwell branch of 0.3 K_theta relaxing in 2 s: on 14L (K_theta 309
// N/mm) 0.095 mm RMS on the sine (docs/effects.md, bench_effects).
TEST(EffectScreenTwinTest, FourteenLWithAMaxwellBranch) {
  ExpectFoundAndExplained({"viscoelastic_relaxation", {{"relaxation_time", 2.0}, {"stiffness_ratio", 0.3}}});
}

// Grips that hold 20 N per axis: the shared v-block study's slip, 0.12 mm
// RMS on the sines (docs/effects.md).
TEST(EffectScreenTwinTest, FourteenLWithGripSlip) {
  ExpectFoundAndExplained({"grip_slip", {{"slip_force", 20.0}}});
}

}  // namespace
}  // namespace tessera
