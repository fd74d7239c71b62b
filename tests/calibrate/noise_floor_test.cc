#include "calibrate/noise_floor.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace tessera {
namespace {

std::vector<double> WhiteNoise(int n, double sd, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sd);
  std::vector<double> x(n);
  for (double& v : x) v = g(rng);
  return x;
}

double Rms(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return std::sqrt(s / x.size());
}

// The MAD-based standard deviation of n Gaussian samples scatters by about
// 1.1 / sqrt(2 n) relative (0.6 % at n = 20000; correlated second
// differences scatter more): 3 % is several of those.
constexpr double kRelativeTolerance = 0.03;

TEST(NoiseFloorTest, WhiteNoiseWithoutFilter) {
  // No filter: third differences of white noise have variance
  // C(6, 3) sigma^2 = 20 sigma^2.
  const std::vector<double> x = WhiteNoise(20000, 2.0, 1);
  EXPECT_NEAR(DifferencedNoiseGain(FilterCoefficients{}, 3), std::sqrt(20.0), 1e-12);
  EXPECT_NEAR(DifferencedNoiseGain(FilterCoefficients{}, 2), std::sqrt(6.0), 1e-12);
  EXPECT_NEAR(EstimateNoiseFloor(x.data(), static_cast<int>(x.size()), FilterCoefficients{}), 2.0,
              kRelativeTolerance * 2.0);
}

TEST(NoiseFloorTest, FilteredNoiseUnderALargeSlowMisfit) {
  // The preprocessing's filter (2nd-order Butterworth, 10 Hz at 100 Hz,
  // zero phase) applied to white noise; the estimate must give the filtered
  // noise's standard deviation (its RMS), also under a misfit 1000 times
  // larger: a 0.2 Hz sine and a slow drift, as a fit's residual far from
  // the optimum.
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0, 2);
  const std::vector<double> e = FiltFilt(f, WhiteNoise(20000, 1.0, 2));
  const double sigma = Rms(e);
  std::vector<double> r = e;
  for (size_t i = 0; i < r.size(); ++i) {
    const double t = 0.01 * i;
    r[i] += 1000.0 * sigma * std::sin(2.0 * M_PI * 0.2 * t) + 50.0 * sigma * t / 200.0;
  }
  const int n = static_cast<int>(r.size());
  EXPECT_NEAR(EstimateNoiseFloor(e.data(), n, f), sigma, kRelativeTolerance * sigma);
  EXPECT_NEAR(EstimateNoiseFloor(r.data(), n, f), sigma, kRelativeTolerance * sigma);
  // Ignoring the filter would understate the noise (the filtered noise's
  // third differences are far smaller than white noise's).
  EXPECT_LT(EstimateNoiseFloor(r.data(), n, FilterCoefficients{}), 0.5 * sigma);
}

TEST(NoiseFloorTest, GainMatchesTheFilteredSeries) {
  // G_3 from the impulse response against the ratio of standard deviations
  // of a long filtered series and its third differences (sampling scatter
  // well under 1 % at n = 50000).
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0, 2);
  const std::vector<double> e = FiltFilt(f, WhiteNoise(50000, 1.0, 3));
  std::vector<double> d(e.size() - 3);
  for (size_t i = 0; i < d.size(); ++i) d[i] = e[i + 3] - 3.0 * e[i + 2] + 3.0 * e[i + 1] - e[i];
  const double g = DifferencedNoiseGain(f, 3);
  EXPECT_NEAR(g, Rms(d) / Rms(e), 0.02 * g);
  // The filter makes the noise smooth: its third differences are far
  // smaller than white noise's.
  EXPECT_LT(g, 0.2 * std::sqrt(20.0));
}

// A simulated curve stepped every `samples_per_step` samples of 10 ms and
// resampled linearly to the 100 Hz samples, as the v-block rig does: the
// samples between steps lie on chords. Returns {residual estimate,
// two-curve estimate, estimate from the noise alone, the noise's RMS}.
struct ChordCase {
  double from_residual, two_curve, from_noise_alone, sigma;
};
ChordCase EstimatesWithChords(int samples_per_step) {
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0, 2);
  const int n = 20000;
  const std::vector<double> e = FiltFilt(f, WhiteNoise(n, 1.0, 1));
  const double sigma = Rms(e);
  const double w = 2.0 * M_PI * 0.2, amplitude = 500.0 * sigma;
  auto curve = [&](double t) { return amplitude * std::sin(w * t); };
  std::vector<double> truth(n), simulated(n), measured(n), residual(n);
  for (int i = 0; i < n; ++i) {
    const double t = 0.01 * i;
    truth[i] = curve(t);
    // Steps at multiples of samples_per_step; the samples between on the
    // chord from the step before to the step after.
    const int j = i % samples_per_step;
    const double u = static_cast<double>(j) / samples_per_step;
    simulated[i] = j == 0 ? truth[i]
                          : (1.0 - u) * curve(t - 0.01 * j) +
                                u * curve(t + 0.01 * (samples_per_step - j));
  }
  // The data: the smooth truth plus white noise, filtered as the
  // preprocessing does (FiltFilt is linear: F(truth) + the filtered noise).
  const std::vector<double> filtered_truth = FiltFilt(f, truth);
  for (int i = 0; i < n; ++i) measured[i] = filtered_truth[i] + e[i];
  for (int i = 0; i < n; ++i) residual[i] = simulated[i] - measured[i];
  // Without a filter the two-curve form is the residual's.
  EXPECT_EQ(EstimateNoiseFloor(simulated.data(), measured.data(), n, FilterCoefficients{}),
            EstimateNoiseFloor(residual.data(), n, FilterCoefficients{}));
  return {EstimateNoiseFloor(residual.data(), n, f),
          EstimateNoiseFloor(simulated.data(), measured.data(), n, f),
          EstimateNoiseFloor(e.data(), n, f), sigma};
}

TEST(NoiseFloorTest, ASimulatedCurveResampledFromCoarserStepsIsFilteredFirst) {
  // At the rig's default h = 20 ms (2 samples per step) every other simulated sample lies on
  // a chord, off the smooth curve by about a h^2 / 8 (a = A w^2 the
  // acceleration of A sin(w t)), an alternating error of amplitude
  // a h^2 / 16 whose third differences (8 times it) the residual's D^3 sees
  // beside the noise's. With A = 500 sigma (about a 1 mm sine over 0.002 mm
  // of noise, the shipped trials' proportions) that error's D^3 is about
  // 0.16 sigma, the filtered noise's G_3 sigma = 0.13 sigma: the residual
  // alone overstates the noise by far more than the estimator's scatter.
  // Through the data's filter the chord error is gone (an alternating
  // series is at 50 Hz, the Nyquist frequency, where the filter's gain is
  // 0), the 0.2 Hz curve stays (gain 1 - 2e-7), and the estimate is the
  // noise's within kTraceTolerance.
  constexpr double kTraceTolerance = 1e-3;  // relative; measured 1e-5
  const ChordCase c = EstimatesWithChords(2);
  EXPECT_GT(c.from_residual, (1.0 + 4.0 * kRelativeTolerance) * c.sigma);
  EXPECT_NEAR(c.from_noise_alone, c.sigma, kRelativeTolerance * c.sigma);
  EXPECT_NEAR(c.two_curve, c.from_noise_alone, kTraceTolerance * c.sigma);
}

TEST(NoiseFloorTest, ChordsOfFortyMillisecondStepsAreFilteredToo) {
  // At h = 40 ms (--time-step 0.04; 4 samples per step) the chord error
  // a h^2 u (1 - u) / 2 at u = 0, 1/4, 1/2, 3/4 of a step (0, 3/32, 1/8,
  // 3/32 of a h^2 = 500 w^2 h^2 sigma = 1.26 sigma at the sine's peaks)
  // has a 25 Hz fundamental of amplitude 2 x 0.125 / 4 x 1.26 = 0.079 sigma
  // there and a 50 Hz harmonic of 0.02 sigma. The residual alone sees it
  // (its D^3, (2 sin(pi/4))^3 = 2.8 times the 25 Hz amplitude and 8 times
  // the 50 Hz one, is of the noise's G_3 sigma = 0.13 sigma). The filter
  // passes 1 / (1 + 2.5^4) = 0.025 of the 25 Hz part (0.002 sigma at the
  // peaks, D^3 RMS about 0.0028 sigma over the sine) and none of the 50 Hz
  // one; added in quadrature to 0.13 sigma that is a relative excess of
  // (0.0028 / 0.13)^2 / 2 = 2e-4, within kTraceTolerance.
  constexpr double kTraceTolerance = 2e-3;  // relative
  const ChordCase c = EstimatesWithChords(4);
  EXPECT_GT(c.from_residual, (1.0 + 4.0 * kRelativeTolerance) * c.sigma);
  EXPECT_NEAR(c.from_noise_alone, c.sigma, kRelativeTolerance * c.sigma);
  EXPECT_NEAR(c.two_curve, c.from_noise_alone, kTraceTolerance * c.sigma);
}

TEST(NoiseFloorTest, TooFewSamplesIsNan) {
  const double r[9] = {0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0};
  EXPECT_TRUE(std::isnan(EstimateNoiseFloor(r, 9, FilterCoefficients{})));
  EXPECT_TRUE(std::isnan(EstimateNoiseFloor(r, r, 9, FilterCoefficients{})));
}

// Pooled over the samples: 100 samples at 2 and 300 at 4 give
// sqrt((100 * 4 + 300 * 16) / 400) = sqrt(13); a trial without an estimate
// (NAN) counts for nothing; none at all is NAN.
TEST(PoolNoiseFloorsTest, WeighsEachTrialsVarianceByItsSamples) {
  EXPECT_DOUBLE_EQ(PoolNoiseFloors({100, 300, 50}, {2.0, 4.0, NAN}), std::sqrt(13.0));
  EXPECT_TRUE(std::isnan(PoolNoiseFloors({100}, {NAN})));
  EXPECT_TRUE(std::isnan(PoolNoiseFloors({}, {})));
}

}  // namespace
}  // namespace tessera

namespace tessera {
namespace {

// The autocorrelation factor 1 + 2 sum_{k=1..20} (1 - k/21) rho_k of a
// moving average x_i = e_i + e_(i-1) of white e: rho_1 = 1/2 and rho_k = 0
// beyond, so 1 + 2 (20/21) / 2 = 41/21; of white noise, 1 (never below).
// The estimates' error: each rho_k has a standard error of about
// sqrt((1 + 2 rho_1^2) / n) = 0.0027 at n = 2e5, and the factor sums
// 2 w_k rho_k with sum (2 w_k)^2 = 26, so about 5.1 x 0.0027 = 0.014; the
// tolerance is 4 of it. Two series with opposite offsets (+-5 on unit
// noise) are demeaned each on its own: white within each, so 1 again;
// pooled without demeaning the offsets would make every rho_k about
// 25/26 and the factor 1 + 2 (25/26) sum w_k = 20.2 (sum w_k = 10).
TEST(ResidualAutocorrelationFactorTest, MatchesClosedFormsAndDemeansEachSeries) {
  constexpr int n = 200000;
  constexpr double kEstimateTolerance = 0.056;
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> e(n + 1), ma(n), white(n);
  for (double& v : e) v = g(rng);
  for (int i = 0; i < n; ++i) {
    ma[i] = e[i + 1] + e[i];
    white[i] = g(rng);
  }
  EXPECT_NEAR(ResidualAutocorrelationFactor(ma.data(), {0}, {n}), 41.0 / 21.0, kEstimateTolerance);
  const double f_white = ResidualAutocorrelationFactor(white.data(), {0}, {n});
  EXPECT_GE(f_white, 1.0);
  EXPECT_LT(f_white, 1.0 + kEstimateTolerance);
  std::vector<double> offset = white;
  for (int i = 0; i < n; ++i) offset[i] += i < n / 2 ? 5.0 : -5.0;
  const double f_two = ResidualAutocorrelationFactor(offset.data(), {0, n / 2}, {n / 2, n / 2});
  EXPECT_LT(f_two, 1.0 + kEstimateTolerance);
  EXPECT_NEAR(ResidualAutocorrelationFactor(offset.data(), {0}, {n}), 1.0 + 2.0 * (25.0 / 26.0) * 10.0, 0.5);
  EXPECT_THROW(ResidualAutocorrelationFactor(white.data(), {0, 10}, {10}), std::invalid_argument);
  EXPECT_THROW(ResidualAutocorrelationFactor(white.data(), {-1}, {10}), std::invalid_argument);
  EXPECT_THROW(ResidualAutocorrelationFactor(white.data(), {0}, {-10}), std::invalid_argument);
}

TEST(ResidualAutocorrelationFactorTest, ResidualsThatAreNotFiniteHaveNoFactor) {
  // A NaN or an infinite residual (a failed simulation's) gives NaN, not
  // a plausible-looking 1 that would scale a covariance.
  std::vector<double> r(100, 0.0);
  for (int i = 0; i < 100; ++i) r[i] = std::sin(0.7 * i);
  for (double bad : {NAN, INFINITY}) {
    std::vector<double> x = r;
    x[40] = bad;
    EXPECT_TRUE(std::isnan(ResidualAutocorrelationFactor(x.data(), {0}, {100}))) << bad;
  }
  EXPECT_TRUE(std::isfinite(ResidualAutocorrelationFactor(r.data(), {0}, {100})));
}

}  // namespace
}  // namespace tessera
