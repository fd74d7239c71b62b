#include "calibrate/residual_signature.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "calibrate/specimen_objective.h"
#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
// The shipped sines: 0.2 Hz sampled at 100 Hz over 20 s, whole cycles.
constexpr double kFrequency = 0.2;           // Hz
constexpr double kOmega = 2.0 * kPi * kFrequency;  // rad/s
constexpr double kStep = 0.01;               // s
constexpr int kSamples = 2000;               // 20 s: four whole cycles
constexpr double kAmplitude = 1e-3;          // m
constexpr double kMean = 2e-3;               // m

std::vector<double> Times() {
  std::vector<double> t(kSamples);
  for (int i = 0; i < kSamples; ++i) t[i] = i * kStep;
  return t;
}

std::vector<double> Sine(const std::vector<double>& t, double delay) {
  std::vector<double> s(t.size());
  for (size_t i = 0; i < t.size(); ++i) s[i] = kMean + kAmplitude * std::sin(kOmega * (t[i] - delay));
  return s;
}

// Data that follow a sine model `tau` later, y(t) = s(t - tau):
//   r = s(t) - s(t - tau) = A [sin(w t) (1 - cos(w tau)) + cos(w t) sin(w tau)],
// exactly in the span of the gain regressor s - s_mean = A sin(w t) and of
// ds/dt. Interior central differences of a sampled sine are exactly
// A w cos(w t) sin(w h) / (w h), so over whole cycles (where the sampled sin,
// cos and their product sum to zero, and t - t_mean is orthogonal to cos and
// uncorrelated with the fit once sin is in it) the least squares give
//   gain = 1 - cos(w tau),  lag = sin(w tau) / w * (w h) / sin(w h),
// offset = drift = 0. The two one-sided end derivatives differ from the
// interior form by about h s''/2 (0.6 % of ds/dt's amplitude here) at 2 of
// 2000 samples: a relative change of the coefficients below 1e-5, so
// kClosedForm = 1e-4 relative.
TEST(ResidualSignatureTest, ATimeShiftedSineGivesItsLagAndGainInClosedForm) {
  constexpr double kClosedForm = 1e-4;
  const double tau = 0.1;  // s
  const std::vector<double> t = Times();
  const ResidualSignature sig = ComputeResidualSignature(t, Sine(t, 0.0), Sine(t, tau));
  ASSERT_TRUE(sig.ok) << sig.message;
  ASSERT_TRUE(sig.terms_separable) << sig.terms_message;
  const double wh = kOmega * kStep;
  const double lag = std::sin(kOmega * tau) / kOmega * wh / std::sin(wh);
  const double gain = 1.0 - std::cos(kOmega * tau);
  EXPECT_NEAR(sig.Term("lag")->coefficient, lag, kClosedForm * lag);
  EXPECT_NEAR(sig.Term("gain")->coefficient, gain, kClosedForm * gain);
  // The offset and drift parts are of the end effect's size, far below
  // the lag part (A sin(w tau) / sqrt 2 = 89 um).
  EXPECT_LT(sig.Term("offset")->rms, kClosedForm * sig.Term("lag")->rms);
  EXPECT_LT(sig.Term("drift")->rms, kClosedForm * sig.Term("lag")->rms);
  EXPECT_NEAR(sig.Term("lag")->rms, kAmplitude * std::sin(kOmega * tau) / std::sqrt(2.0),
              kClosedForm * sig.Term("lag")->rms);
  EXPECT_EQ(sig.largest_term, "lag");
  EXPECT_LT(sig.remainder_rms, kClosedForm * sig.rms);
  EXPECT_GT(sig.explained_fraction, 1.0 - kClosedForm);
  // Max variance inflation of four near-orthogonal regressors over whole
  // cycles: t - t_mean and sin(w t) correlate (sum t sin(w t) != 0), the rest
  // do not; the bound is far below the limit.
  EXPECT_LT(sig.max_variance_inflation, 2.0);
}

// Any residual that is exactly a combination of the four regressors (on a
// curve that is not a sine, so nothing is orthogonal) is recovered to
// rounding: the regressors are built here as the header defines them.
TEST(ResidualSignatureTest, AResidualInTheRegressorsSpanIsRecoveredToRounding) {
  constexpr double kRounding = 1e-9;  // relative; the normal matrix's condition is about 1e3
  const std::vector<double> t = Times();
  std::vector<double> s(kSamples);
  for (int i = 0; i < kSamples; ++i)
    s[i] = kMean + kAmplitude * (std::sin(kOmega * t[i]) + 0.3 * std::sin(3.1 * kOmega * t[i]) + 0.02 * t[i] * t[i]);
  std::vector<double> ds(kSamples);
  ds[0] = (s[1] - s[0]) / kStep;
  ds[kSamples - 1] = (s[kSamples - 1] - s[kSamples - 2]) / kStep;
  for (int i = 1; i + 1 < kSamples; ++i) ds[i] = (s[i + 1] - s[i - 1]) / (2.0 * kStep);
  double t_mean = 0.0, s_mean = 0.0;
  for (int i = 0; i < kSamples; ++i) t_mean += t[i] / kSamples, s_mean += s[i] / kSamples;
  const double offset = 3e-5, drift = -2e-6, gain = 0.07, lag = 0.15;
  std::vector<double> y(kSamples);
  for (int i = 0; i < kSamples; ++i)
    y[i] = s[i] - (offset + drift * (t[i] - t_mean) + gain * (s[i] - s_mean) + lag * ds[i]);
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok && sig.terms_separable) << sig.message << sig.terms_message;
  EXPECT_NEAR(sig.Term("offset")->coefficient, offset, kRounding * std::abs(offset));
  EXPECT_NEAR(sig.Term("drift")->coefficient, drift, kRounding * std::abs(drift));
  EXPECT_NEAR(sig.Term("gain")->coefficient, gain, kRounding * gain);
  EXPECT_NEAR(sig.Term("lag")->coefficient, lag, kRounding * lag);
  EXPECT_LT(sig.remainder_rms, kRounding * sig.rms);
}

// Data climbing away from the model at v (a horn slipping in its vise):
// r = -v (t - t0) = -v (t - t_mean) - v (t_mean - t0), so drift = -v and
// offset = -v (t_mean - t0) exactly, gain = lag = 0; the residual's RMS
// grows from the first third of the window to the last.
TEST(ResidualSignatureTest, DataClimbingAwayFromTheModelAreADrift) {
  constexpr double kRounding = 1e-9;
  const std::vector<double> t = Times();
  const std::vector<double> s = Sine(t, 0.0);
  const double v = 2e-5;  // m/s
  std::vector<double> y(kSamples);
  for (int i = 0; i < kSamples; ++i) y[i] = s[i] + v * t[i];
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok && sig.terms_separable);
  EXPECT_NEAR(sig.Term("drift")->coefficient, -v, kRounding * v);
  const double t_mean = 0.5 * (kSamples - 1) * kStep;
  EXPECT_NEAR(sig.Term("offset")->coefficient, -v * t_mean, kRounding * v * t_mean);
  EXPECT_LT(std::abs(sig.Term("gain")->coefficient), kRounding);
  EXPECT_LT(std::abs(sig.Term("lag")->coefficient), kRounding);
  EXPECT_LT(sig.thirds_rms[0], sig.thirds_rms[1]);
  EXPECT_LT(sig.thirds_rms[1], sig.thirds_rms[2]);
  // The thirds' RMS of v t over [0, T/3], [T/3, 2T/3], [2T/3, T]:
  // v T sqrt(k^2 - k + 1/3) / 3 for k = 1, 2, 3 (to the sampling's h / T).
  const double T = kSamples * kStep;
  for (int k = 1; k <= 3; ++k)
    EXPECT_NEAR(sig.thirds_rms[k - 1], v * T * std::sqrt(k * k - k + 1.0 / 3.0) / 3.0, 2e-3 * v * T);
}

// Where in the cycle: a residual on the rising half only is all loading.
TEST(ResidualSignatureTest, SplitsTheResidualByLoadingAndByLevel) {
  const std::vector<double> t = Times();
  const std::vector<double> s = Sine(t, 0.0);
  std::vector<double> y = s;
  const double e = 1e-5;
  for (int i = 0; i < kSamples; ++i)
    if (std::cos(kOmega * t[i]) > 0.0) y[i] -= e;  // rising: ds/dt > 0
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok);
  EXPECT_NEAR(sig.loading_rms, e, 1e-12);
  EXPECT_EQ(sig.unloading_rms, 0.0);
  // Peaks (top quarter of the range) lie about the maxima, half rising
  // and half falling: RMS e / sqrt(2), to the sampling (the peaks' samples
  // split 50:50 within one sample per cycle side: 4 of about 460, so
  // kHalves = 0.01 e).
  constexpr double kHalves = 0.01;
  EXPECT_NEAR(sig.peak_rms, e / std::sqrt(2.0), kHalves * e);
  EXPECT_NEAR(sig.trough_rms, e / std::sqrt(2.0), kHalves * e);
  // A residual at the top quarter only: all peak, no trough.
  std::vector<double> top = s;
  for (int i = 0; i < kSamples; ++i)
    if (s[i] >= kMean + 0.5 * kAmplitude) top[i] -= e;  // the top quarter of [mean - A, mean + A]
  const ResidualSignature at_peaks = ComputeResidualSignature(t, s, top);
  EXPECT_NEAR(at_peaks.peak_rms, e, 1e-12);
  EXPECT_EQ(at_peaks.trough_rms, 0.0);
}

// Noise alone: four regressors explain about 4 / m of white noise's sum of
// squares (each a chi-square with one degree of freedom over m); 0.02
// (40 / m) is 12 standard deviations of that sum above its mean.
TEST(ResidualSignatureTest, NoiseAloneIsLeftInTheRemainder) {
  const std::vector<double> t = Times();
  const std::vector<double> s = Sine(t, 0.0);
  std::mt19937_64 rng(20261224);
  std::normal_distribution<double> noise(0.0, 2e-6);
  std::vector<double> y(kSamples);
  for (int i = 0; i < kSamples; ++i) y[i] = s[i] + noise(rng);
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok && sig.terms_separable);
  EXPECT_LT(sig.explained_fraction, 0.02);
  EXPECT_GT(sig.explained_fraction, 0.0);  // the terms fitted something, if only noise
  EXPECT_GT(sig.remainder_rms, 0.99 * sig.rms);
  EXPECT_LT(sig.remainder_rms, sig.rms);
}

// A ramp that is a straight line: ds/dt is a constant (the offset's shape)
// and s - s_mean is t - t_mean scaled (the drift's): the terms cannot be
// told apart (exactly: the regressors are dependent), the parts of the trial
// still can.
TEST(ResidualSignatureTest, AStraightRampDoesNotSeparateTheTerms) {
  const std::vector<double> t = Times();
  std::vector<double> s(kSamples), y(kSamples);
  for (int i = 0; i < kSamples; ++i) s[i] = 1e-4 * t[i], y[i] = s[i] + 1e-6 * std::sin(t[i]);
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok);
  EXPECT_FALSE(sig.terms_separable);
  EXPECT_NE(sig.terms_message.find("not separable"), std::string::npos) << sig.terms_message;
  EXPECT_TRUE(std::isnan(sig.Term("lag")->coefficient));
  EXPECT_EQ(sig.remainder_rms, sig.rms);
  EXPECT_EQ(sig.largest_term, "");
  EXPECT_TRUE(std::isnan(sig.unloading_rms));  // it never falls
  EXPECT_GT(sig.thirds_rms[0], 0.0);
  const std::string json = ResidualSignatureToJson(sig).Dump();
  EXPECT_NE(json.find("\"terms_message\""), std::string::npos);
  EXPECT_EQ(json.find("\"lag_s\""), std::string::npos);
}

// A ramp that stiffens (s ~ sqrt(t), as the v-block's toe and contacts
// make it): every regressor is kept and independent, but ds/dt is close to
// a constant and s close to a line, so the variance inflation exceeds 10
// (measured on the shipped ramps: 80-800) and the message names the worst.
TEST(ResidualSignatureTest, AStiffeningRampIsNearlyCollinear) {
  const std::vector<double> t = Times();
  std::vector<double> s(kSamples), y(kSamples);
  for (int i = 0; i < kSamples; ++i) s[i] = 1e-4 * std::sqrt(1.0 + t[i]), y[i] = s[i] - 1e-6;
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok);
  EXPECT_FALSE(sig.terms_separable);
  EXPECT_TRUE(std::isfinite(sig.max_variance_inflation));
  EXPECT_GT(sig.max_variance_inflation, kMaxVarianceInflation);
  EXPECT_NE(sig.terms_message.find("regressor is nearly a combination of the others"), std::string::npos)
      << sig.terms_message;
}

// A model curve that never moves has no gain or lag: those regressors are
// left out (NaN coefficient, no part), offset and drift are still fitted.
TEST(ResidualSignatureTest, AStillCurveLeavesOutGainAndLag) {
  const std::vector<double> t = Times();
  const std::vector<double> s(kSamples, kMean);
  std::vector<double> y(kSamples);
  for (int i = 0; i < kSamples; ++i) y[i] = kMean - 1e-5 - 1e-6 * t[i];
  const ResidualSignature sig = ComputeResidualSignature(t, s, y);
  ASSERT_TRUE(sig.ok && sig.terms_separable) << sig.terms_message;
  EXPECT_TRUE(std::isnan(sig.Term("gain")->coefficient));
  EXPECT_TRUE(std::isnan(sig.Term("lag")->coefficient));
  EXPECT_EQ(sig.Term("lag")->rms, 0.0);
  EXPECT_NEAR(sig.Term("drift")->coefficient, 1e-6, 1e-15);
  EXPECT_LT(sig.remainder_rms, 1e-9 * sig.rms);
  // Still to rounding: one-ulp jitter is no curve to fit a gain or lag on.
  std::vector<double> jitter = s;
  for (int i = 1; i < kSamples; i += 2) jitter[i] = std::nextafter(kMean, 1.0);
  const ResidualSignature jittered = ComputeResidualSignature(t, jitter, y);
  ASSERT_TRUE(jittered.ok && jittered.terms_separable);
  EXPECT_TRUE(std::isnan(jittered.Term("gain")->coefficient));
  EXPECT_TRUE(std::isnan(jittered.Term("lag")->coefficient));
  // No residual: no term is the largest.
  EXPECT_EQ(ComputeResidualSignature(t, Sine(t, 0.0), Sine(t, 0.0)).largest_term, "");
}

// From a comparison: r = simulated - measured, so a model above its data
// has a positive offset.
TEST(ResidualSignatureTest, FromErrorMeasuresTheResidualIsSimulatedLessMeasured) {
  ErrorMeasures e;
  e.time = Times();
  e.simulated = Sine(e.time, 0.0);
  e.measured = e.simulated;
  for (double& v : e.measured) v -= 3e-6;
  const ResidualSignature sig = ComputeResidualSignature(e);
  ASSERT_TRUE(sig.ok && sig.terms_separable);
  EXPECT_NEAR(sig.Term("offset")->coefficient, 3e-6, 1e-15);
}

TEST(ResidualSignatureTest, BadSamplesAreAStatusAndMismatchedSizesThrow) {
  std::vector<double> t = Times();
  const std::vector<double> s = Sine(t, 0.0);
  EXPECT_THROW(ComputeResidualSignature(t, s, std::vector<double>(3)), std::invalid_argument);
  const std::vector<double> few(kMinResidualSignatureSamples - 1, 0.0);
  const ResidualSignature short_one = ComputeResidualSignature(few, few, few);
  EXPECT_FALSE(short_one.ok);
  EXPECT_NE(short_one.message.find("fewer than"), std::string::npos);
  std::vector<double> bad = t;
  bad[5] = bad[4];
  EXPECT_NE(ComputeResidualSignature(bad, s, s).message.find("do not increase"), std::string::npos);
  std::vector<double> nan_measured = s;
  nan_measured[7] = NAN;
  const ResidualSignature with_nan = ComputeResidualSignature(t, s, nan_measured);
  EXPECT_FALSE(with_nan.ok);
  EXPECT_EQ(ResidualSignatureToJson(with_nan).Dump(),
            "{\n  \"ok\": false,\n  \"message\": \"a compared sample is not finite\"\n}\n");
}

// The JSON in mm and s: a 0.1 s shift of a 1 mm sine.
TEST(ResidualSignatureTest, TheJsonIsInMillimetresAndSeconds) {
  const std::vector<double> t = Times();
  const ResidualSignature sig = ComputeResidualSignature(t, Sine(t, 0.0), Sine(t, 0.1));
  const std::string json = ResidualSignatureToJson(sig).Dump();
  char lag[64], rms[64];
  std::snprintf(lag, sizeof(lag), "\"lag_s\": %.10g", sig.Term("lag")->coefficient);
  std::snprintf(rms, sizeof(rms), "\"rms_mm\": %.10g", units::MToMm(sig.rms));
  EXPECT_NE(json.find(lag), std::string::npos) << json;
  EXPECT_NE(json.find(rms), std::string::npos) << json;
  EXPECT_NE(json.find("\"largest_term\": \"lag\""), std::string::npos);
  // A drift of 2e-5 m/s is 0.02 mm/s; its part's RMS in mm too.
  std::vector<double> climbing = Sine(t, 0.0);
  for (int i = 0; i < kSamples; ++i) climbing[i] += 2e-5 * t[i];
  const ResidualSignature drift = ComputeResidualSignature(t, Sine(t, 0.0), climbing);
  const std::string drift_json = ResidualSignatureToJson(drift).Dump();
  char rate[64], part[64];
  std::snprintf(rate, sizeof(rate), "\"drift_mm_per_s\": %.10g", -0.02);
  std::snprintf(part, sizeof(part), "\"drift_rms_mm\": %.10g", units::MToMm(drift.Term("drift")->rms));
  EXPECT_NE(drift_json.find(rate), std::string::npos) << drift_json;
  EXPECT_NE(drift_json.find(part), std::string::npos) << drift_json;
  EXPECT_GT(drift.Term("drift")->rms, 1e-5);  // m: 2e-5 m/s over +-10 s
}

// The diagnosis on data whose effect the model leaves out: the CI twin
// synthesized with an effect of the catalogue, the base model simulated at
// the truth's own parameters. Its residual carries the effect's signature,
// and with the effect switched on in the model only the noise is left.
class ResidualSignatureOfAnEffectTest : public ::testing::Test {
 protected:
  struct SineAtTruth {
    ResidualSignature without;  // the base model
    ResidualSignature with;     // the effect switched on in the model
    double noise = 0.0;         // m, the surviving noise
  };
  // Synthesizes the twin once with `effect` (a truth file's entry) and
  // returns the signatures of its sine at the truth, the model without and
  // with the effect.
  static SineAtTruth Simulate(const std::string& effect) {
    const fs::path root = fs::temp_directory_path() /
                          ("tessera_residual_signature." + std::to_string(::getpid()));
    fs::remove_all(root);
    fs::create_directories(root);
    std::ofstream(root / "base.yaml") << testing::CiTwinBaseYaml();
    std::ofstream(root / "twin.truth.yaml") << "schema_version: 1\ntruth: twin\nspecimen: base.yaml\nseed: 7\n"
                                            << "effects:\n  - " << effect << "\n";
    const TruthDescription truth = LoadTruthYaml((root / "twin.truth.yaml").string());
    const SynthesisSummary synthesized = Synthesize(truth, (root / "out").string());
    EXPECT_TRUE(synthesized.ok) << synthesized.message;
    SineAtTruth out;
    out.noise = synthesized.surviving_displacement_noise;
    const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string()));
    const ParameterSet set = SelectParameterSet(prepared.description, "optimized");
    for (const bool effect_in_model : {false, true}) {
      RigOptions options;
      if (effect_in_model) options.effects = EffectSet::FromEntries(truth.effects);
      const SpecimenObjective objective(prepared, "fit", options);
      std::vector<double> r(objective.trials()[0].residual_count);
      TrialEvaluation ev;
      EXPECT_TRUE(objective.EvaluateTrial(0, set.tissue, set.initial_displacement, nullptr, r.data(),
                                          nullptr, &ev))
          << ev.message;
      (effect_in_model ? out.with : out.without) = ComputeResidualSignature(ev.errors);
    }
    fs::remove_all(root);
    return out;
  }
};

// Thresholds: noise alone puts sigma / sqrt(m) (0.03 sigma for the twin's
// 1085 samples) into each term and 4 / m of its sum of squares into them
// all; with the effect in the model the data are the model plus noise, which
// the shipped trials have at 0.93-1.37 x the surviving noise
// (FitOptions::validation_noise_ratio): hence 1.5 x.
//
// Horns that slip in their vises beyond 6 N per axis (the twin's sine pulls
// 4-40 N): each cycle starts higher, so the data climb away from the rigid
// vises' model: a drift, and the offset of a climb that starts with the
// trial. Measured: drift -0.057 mm/s (0.18 mm RMS against 0.002 mm of
// noise), offset -0.32 mm (the largest term), the thirds' RMS 0.14, 0.31,
// 0.56 mm, 99.9 % of r in the terms; with the grips in the model 0.0018 mm,
// the noise.
TEST_F(ResidualSignatureOfAnEffectTest, GripSlipIsADriftThatTheGripsInTheModelRemove) {
  const SineAtTruth sine = Simulate("grip_slip: {slip_force_N: 6}");
  const ResidualSignature& without = sine.without;
  const double noise = sine.noise;
  ASSERT_TRUE(without.ok && without.terms_separable) << without.message << without.terms_message;
  EXPECT_LT(without.Term("drift")->coefficient, 0.0);
  EXPECT_GT(without.Term("drift")->rms, 10.0 * noise);
  EXPECT_LT(without.thirds_rms[0], without.thirds_rms[1]);
  EXPECT_LT(without.thirds_rms[1], without.thirds_rms[2]);
  EXPECT_LT(without.Term("offset")->coefficient, 0.0);
  EXPECT_EQ(without.largest_term, "offset");
  EXPECT_GT(without.explained_fraction, 0.99);
  ASSERT_TRUE(sine.with.ok);
  EXPECT_LT(sine.with.rms, 1.5 * noise);
}

// A Maxwell branch (k = 0.3 K_theta, tau = 2 s) stiffens the response to the
// 0.2 Hz sine (w tau = 2.5: the branch mostly elastic), so the model without
// it is too compliant: a positive gain, the largest term. Measured: gain
// 0.041 (0.0060 mm RMS against 0.0021 mm of noise, where noise alone would
// give 0.03 x that); with the branch in the model 0.0018 mm.
TEST_F(ResidualSignatureOfAnEffectTest, ViscoelasticRelaxationIsAGainThatTheBranchInTheModelRemoves) {
  const SineAtTruth sine = Simulate("viscoelastic_relaxation: {stiffness_ratio: 0.3, relaxation_time_s: 2}");
  const ResidualSignature& without = sine.without;
  const double noise = sine.noise;
  ASSERT_TRUE(without.ok && without.terms_separable) << without.message << without.terms_message;
  EXPECT_GT(without.Term("gain")->coefficient, 0.0);
  EXPECT_EQ(without.largest_term, "gain");
  EXPECT_GT(without.Term("gain")->rms, 2.0 * noise);
  ASSERT_TRUE(sine.with.ok);
  EXPECT_LT(sine.with.rms, 1.5 * noise);
}

}  // namespace
}  // namespace tessera
