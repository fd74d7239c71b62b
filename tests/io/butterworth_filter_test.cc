// Tests for io/butterworth_filter.h against scipy 1.17.1 (the values below and
// tests/data/filtfilt_reference.csv come from tools/make_filter_reference.py).
#include "io/butterworth_filter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/units.h"

namespace tessera {
namespace {

constexpr double kPi = units::kPi;

// Coefficients: scipy computes them with the same sequence of operations
// (buttap -> lp2lp -> bilinear -> poly), so they agree to a few ulps of O(1)
// numbers; 1e-12 leaves four orders of magnitude of margin.
constexpr double kCoefficientTol = 1e-12;
// Frequency-response identities (|H(fc)|^2 = 1/2, DC gain 1) evaluated from
// O(1) coefficients: rounding is ~1e-16 per term, sums of ~6 terms.
constexpr double kResponseTol = 1e-13;
// Time-domain comparison with scipy: the signal is O(1) and both run the same
// recursion, so differences are ~1e-15; the reference file stores 13
// significant digits (5e-14 relative). 1e-9 is the brief's tolerance.
constexpr double kReferenceTol = 1e-9;
// Steady-state sine amplitude measured on a filtfilt output far (>= 100
// samples) from the ends: the poles have |z| = sqrt(a2) = 0.64, so edge
// transients have decayed by 0.64^100 ~ 1e-19; what is left is rounding.
constexpr double kSteadyStateTol = 1e-10;

struct Case {
  double fc_hz, fs_hz;
  std::vector<double> b, a;
};

// scipy.signal.butter(2, fc / (fs / 2)), printed with %.17g.
const std::vector<Case>& ScipyCases() {
  static const std::vector<Case> cases = {
      {10.0, 100.0,
       {0.067455273889071896, 0.13491054777814379, 0.067455273889071896},
       {1, -1.1429805025399011, 0.41280159809618877}},
      {1.0, 1000.0,
       {9.8259168204820344e-06, 1.9651833640964069e-05, 9.8259168204820344e-06},
       {1, -1.9911142922016536, 0.99115359586893548}},
      {45.0, 100.0,
       {0.80059240346457028, 1.6011848069291406, 0.80059240346457028},
       {1, 1.5610180758007179, 0.64135153805756295}},
      {3.0, 50.0,
       {0.027859766117136021, 0.055719532234272041, 0.027859766117136021},
       {1, -1.4754804435926461, 0.5869195080611902}},
  };
  return cases;
}

std::complex<double> Response(const FilterCoefficients& f, double freq_hz, double fs_hz) {
  const std::complex<double> z_inv = std::exp(std::complex<double>(0.0, -2.0 * kPi * freq_hz / fs_hz));
  std::complex<double> num(0.0), den(0.0), p(1.0);
  for (std::size_t k = 0; k < std::max(f.b.size(), f.a.size()); ++k) {
    if (k < f.b.size()) num += f.b[k] * p;
    if (k < f.a.size()) den += f.a[k] * p;
    p *= z_inv;
  }
  return num / den;
}

TEST(ButterworthFilter, CoefficientsMatchScipy) {
  for (const Case& c : ScipyCases()) {
    SCOPED_TRACE("fc=" + std::to_string(c.fc_hz) + " fs=" + std::to_string(c.fs_hz));
    const FilterCoefficients f = DesignButterworthLowPass(c.fc_hz, c.fs_hz);
    ASSERT_EQ(f.b.size(), 3u);
    ASSERT_EQ(f.a.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(f.b[k], c.b[k], kCoefficientTol) << "b[" << k << "]";
      EXPECT_NEAR(f.a[k], c.a[k], kCoefficientTol) << "a[" << k << "]";
    }
  }
}

TEST(ButterworthFilter, SecondOrderClosedForm) {
  // Textbook bilinear 2nd-order Butterworth with K = tan(pi fc / fs):
  // b = K^2 [1 2 1] / D, a = [1, 2(K^2 - 1)/D, (1 - sqrt2 K + K^2)/D],
  // D = 1 + sqrt2 K + K^2. Same filter, different arithmetic path.
  const double k = std::tan(kPi * 10.0 / 100.0);
  const double d = 1.0 + std::sqrt(2.0) * k + k * k;
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0);
  EXPECT_NEAR(f.b[0], k * k / d, kCoefficientTol);
  EXPECT_NEAR(f.b[1], 2.0 * k * k / d, kCoefficientTol);
  EXPECT_NEAR(f.b[2], k * k / d, kCoefficientTol);
  EXPECT_NEAR(f.a[1], 2.0 * (k * k - 1.0) / d, kCoefficientTol);
  EXPECT_NEAR(f.a[2], (1.0 - std::sqrt(2.0) * k + k * k) / d, kCoefficientTol);
}

TEST(ButterworthFilter, MagnitudeAtCutoffIsHalfPowerAndDcGainIsOne) {
  for (const Case& c : ScipyCases()) {
    const FilterCoefficients f = DesignButterworthLowPass(c.fc_hz, c.fs_hz);
    // Prewarping maps the analogue -3 dB point exactly onto fc: |H(fc)| = 1/sqrt(2),
    // so the forward-backward filter has gain |H|^2 = 0.5 there.
    EXPECT_NEAR(std::abs(Response(f, c.fc_hz, c.fs_hz)), 1.0 / std::sqrt(2.0), kResponseTol);
    EXPECT_NEAR(std::norm(Response(f, c.fc_hz, c.fs_hz)), 0.5, kResponseTol);
    // Butterworth low-pass: H(z = 1) = sum(b) / sum(a) = 1. For fc << fs the
    // sum of a cancels (fc = 1 Hz, fs = 1000 Hz: 1 - 1.99 + 0.99 = 3.9e-5), so
    // rounding of ~eps * sum|a| is amplified by sum|a| / |sum a|.
    double sum_a = 0.0, sum_abs_a = 0.0;
    for (double v : f.a) {
      sum_a += v;
      sum_abs_a += std::abs(v);
    }
    const double dc_tol = kResponseTol * sum_abs_a / std::abs(sum_a);
    EXPECT_NEAR(std::abs(Response(f, 0.0, c.fs_hz)), 1.0, dc_tol);
    // Zero at Nyquist (all zeros at z = -1).
    EXPECT_NEAR(std::abs(Response(f, 0.5 * c.fs_hz, c.fs_hz)), 0.0, kResponseTol);
  }
}

TEST(ButterworthFilter, HigherOrdersKeepHalfPowerAtCutoff) {
  for (int order = 1; order <= 8; ++order) {
    const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0, order);
    EXPECT_EQ(f.b.size(), static_cast<std::size_t>(order + 1));
    // Rounding grows with order through the polynomial expansion; 1e-10 is loose.
    EXPECT_NEAR(std::abs(Response(f, 10.0, 100.0)), 1.0 / std::sqrt(2.0), 1e-10) << order;
    EXPECT_NEAR(std::abs(Response(f, 0.0, 100.0)), 1.0, 1e-10) << order;
  }
}

TEST(ButterworthFilter, RejectsBadCutoffsAndRates) {
  EXPECT_THROW(DesignButterworthLowPass(0.0, 100.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(-1.0, 100.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(50.0, 100.0), std::invalid_argument);  // = Nyquist
  // The rate a median of decimal 0.01 s steps gives (1 / 0.009999999999999995
  // = 100.00000000000006 Hz): 50 Hz is still at Nyquist, not below it.
  const double rate_from_steps = 1.0 / (0.11 - 0.10);
  ASSERT_GT(0.5 * rate_from_steps, 50.0);
  EXPECT_THROW(DesignButterworthLowPass(50.0, rate_from_steps), std::invalid_argument);
  EXPECT_NO_THROW(DesignButterworthLowPass(49.999, rate_from_steps));
  EXPECT_THROW(DesignButterworthLowPass(60.0, 100.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(std::nan(""), 100.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(10.0, 0.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(10.0, INFINITY), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(10.0, 100.0, 0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(10.0, 100.0, 9), std::invalid_argument);
}

TEST(ButterworthFilter, LFilterZiMatchesScipy) {
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0);
  const std::vector<double> zi = LFilterZi(f.b, f.a);
  // scipy.signal.lfilter_zi(b, a).
  ASSERT_EQ(zi.size(), 2u);
  EXPECT_NEAR(zi[0], 0.93254472611092787, kCoefficientTol);
  EXPECT_NEAR(zi[1], -0.34534632420711675, kCoefficientTol);
  // Steady state: a constant input from state c*zi gives c from sample 0.
  const std::vector<double> y = FilterForward(f.b, f.a, std::vector<double>(50, 2.5),
                                              {2.5 * zi[0], 2.5 * zi[1]});
  for (double v : y) EXPECT_NEAR(v, 2.5, kResponseTol);
  EXPECT_THROW(LFilterZi({1.0}, {1.0, -1.0}), std::invalid_argument);  // integrator
}

TEST(ButterworthFilter, FilterForwardValidatesArguments) {
  EXPECT_THROW(FilterForward({}, {1.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(FilterForward({1.0}, {0.0, 1.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(FilterForward({1.0, 1.0}, {1.0}, {1.0}, {0.0, 0.0}), std::invalid_argument);
  // a[0] != 1 is normalised: y = (0.5 x) / 2.
  const std::vector<double> y = FilterForward({0.5}, {2.0}, {4.0, 8.0});
  EXPECT_DOUBLE_EQ(y[0], 1.0);
  EXPECT_DOUBLE_EQ(y[1], 2.0);
}

TEST(ButterworthFilter, FiltFiltGainIsHalfAtCutoffAndZeroPhase) {
  // fs = 100 Hz, fc = 10 Hz; a 10 Hz sine has a period of exactly 10 samples.
  const double fs = 100.0, fc = 10.0;
  const FilterCoefficients f = DesignButterworthLowPass(fc, fs);
  const std::size_t n = 1000;
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = std::sin(2.0 * kPi * fc * i / fs);
  const std::vector<double> y = FiltFilt(f, x);
  // Project the middle 800 samples (80 whole periods) onto sin and cos: for
  // y = A sin(wt + phi), s = A cos(phi), c = A sin(phi). Expected A = |H|^2 = 0.5,
  // phi = 0.
  double s = 0.0, c = 0.0;
  const std::size_t first = 100, count = 800;
  for (std::size_t i = first; i < first + count; ++i) {
    s += y[i] * std::sin(2.0 * kPi * fc * i / fs);
    c += y[i] * std::cos(2.0 * kPi * fc * i / fs);
  }
  s *= 2.0 / count;
  c *= 2.0 / count;
  EXPECT_NEAR(s, 0.5, kSteadyStateTol);
  EXPECT_NEAR(c, 0.0, kSteadyStateTol);
}

TEST(ButterworthFilter, FiltFiltPassbandSinePeaksAtTheSameSample) {
  // cos(2 pi 2 t) at 100 Hz peaks at samples 0, 50, 100, ...; a causal filter
  // would delay the peak by several samples (group delay of the forward 10 Hz
  // filter at 2 Hz is ~2.3 samples), the zero-phase one must not move it.
  const double fs = 100.0;
  const FilterCoefficients f = DesignButterworthLowPass(10.0, fs);
  const std::size_t n = 1000;
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = std::cos(2.0 * kPi * 2.0 * i / fs);
  const std::vector<double> y = FiltFilt(f, x);
  const std::vector<double> forward = FilterForward(f.b, f.a, x);
  for (std::size_t period = 2; period < 18; ++period) {
    const auto begin = static_cast<std::ptrdiff_t>(period * 50 - 25);
    const auto end = begin + 50;
    const auto peak_in = std::max_element(x.begin() + begin, x.begin() + end) - x.begin();
    const auto peak_out = std::max_element(y.begin() + begin, y.begin() + end) - y.begin();
    const auto peak_fwd =
        std::max_element(forward.begin() + begin, forward.begin() + end) - forward.begin();
    EXPECT_EQ(peak_out, peak_in);
    EXPECT_EQ(peak_in, static_cast<std::ptrdiff_t>(period * 50));
    EXPECT_GT(peak_fwd, peak_in);  // the causal filter lags: the test can tell
  }
}

TEST(ButterworthFilter, FiltFiltKeepsConstantsAndLines) {
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0);
  // DC gain 1 with steady-state initial conditions: a constant comes out
  // unchanged, edges included.
  const std::vector<double> y = FiltFilt(f, std::vector<double>(40, -3.25));
  for (double v : y) EXPECT_NEAR(v, -3.25, kResponseTol);
  // Odd reflection continues a straight line through the ends, and a ramp
  // passes a DC-gain-1, zero-phase filter unchanged (after the start-up,
  // which the steady-state zi and the line-continuing padding remove up to
  // the short 6-sample padding's residual transient; checked loosely at the
  // ends and tightly inside).
  std::vector<double> ramp(200);
  for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = 0.01 * i;
  const std::vector<double> r = FiltFilt(f, ramp);
  // Start-up error ~1e-2 decays as 0.64^i: below 1e-15 after 80 samples.
  for (std::size_t i = 80; i < 120; ++i) EXPECT_NEAR(r[i], ramp[i], 1e-12) << i;
}

std::vector<std::vector<double>> ReadReference(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::vector<std::vector<double>> cols(3);
  std::string line;
  bool header_seen = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      EXPECT_EQ(line, "input,filtfilt,lfilter");
      header_seen = true;
      continue;
    }
    std::istringstream ss(line);
    std::string cell;
    for (int k = 0; k < 3; ++k) {
      std::getline(ss, cell, ',');
      cols[k].push_back(std::stod(cell));
    }
  }
  return cols;
}

TEST(ButterworthFilter, MatchesScipyReferenceVector) {
  const auto cols = ReadReference(std::string(TESSERA_SOURCE_DIR) + "/tests/data/filtfilt_reference.csv");
  ASSERT_EQ(cols[0].size(), 3000u);
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0);
  const std::vector<double> y = FiltFilt(f, cols[0]);
  const std::vector<double> forward = FilterForward(f.b, f.a, cols[0]);
  double max_dev_filtfilt = 0.0, max_dev_forward = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    max_dev_filtfilt = std::max(max_dev_filtfilt, std::abs(y[i] - cols[1][i]));
    max_dev_forward = std::max(max_dev_forward, std::abs(forward[i] - cols[2][i]));
  }
  EXPECT_LT(max_dev_filtfilt, kReferenceTol);
  EXPECT_LT(max_dev_forward, kReferenceTol);
  RecordProperty("max_abs_dev_filtfilt", std::to_string(max_dev_filtfilt));
  RecordProperty("max_abs_dev_lfilter", std::to_string(max_dev_forward));
  std::printf("max |C++ - scipy|: filtfilt %.3g, lfilter %.3g\n", max_dev_filtfilt,
              max_dev_forward);
}

TEST(ButterworthFilter, MinimumLengthSignalMatchesScipy) {
  // len(x) = padlen + 1 = 7: the reflection uses every sample. Values from
  // scipy filtfilt(..., padtype='odd', padlen=6) printed by the script.
  const std::vector<double> x = {0.5, -1.25, 2, 3.5, -0.75, 1, 4};
  const std::vector<double> want10 = {0.41539745852269655, 0.64915034416894413,
                                      0.95634632338824865, 1.3701271791686294,
                                      1.9742928838825651,  2.8780496246381433,
                                      4.0309343055619564};
  const std::vector<double> want3 = {0.50888416181935159, 0.95498824524950388,
                                     1.4523519064640429,  2.0072618319890809,
                                     2.6221061507275198,  3.2902200025174926,
                                     3.9746812635712621};
  const std::vector<double> y10 = FiltFilt(DesignButterworthLowPass(10.0, 100.0), x);
  const std::vector<double> y3 = FiltFilt(DesignButterworthLowPass(3.0, 50.0), x);
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR(y10[i], want10[i], kReferenceTol) << i;
    EXPECT_NEAR(y3[i], want3[i], kReferenceTol) << i;
  }
}

TEST(ButterworthFilter, FiltFiltRejectsTooShortSignals) {
  const FilterCoefficients f = DesignButterworthLowPass(10.0, 100.0);
  EXPECT_EQ(FiltFiltPadLength(f.b, f.a), 6u);
  EXPECT_THROW(FiltFilt(f, std::vector<double>(6, 1.0)), std::invalid_argument);
  EXPECT_THROW(FiltFilt(f, {}), std::invalid_argument);
  EXPECT_NO_THROW(FiltFilt(f, std::vector<double>(7, 1.0)));
}

}  // namespace
}  // namespace tessera
