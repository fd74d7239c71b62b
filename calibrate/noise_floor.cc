#include "calibrate/noise_floor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tessera {
namespace {

constexpr int kOrder = 3;

double Median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), mid));
  return m;
}

std::vector<double> Difference(std::vector<double> x, int order) {
  for (int k = 0; k < order && x.size() > 1; ++k) {
    for (size_t i = 0; i + 1 < x.size(); ++i) x[i] = x[i + 1] - x[i];
    x.pop_back();
  }
  return x;
}

}  // namespace

double DifferencedNoiseGain(const FilterCoefficients& filter, int order) {
  // The impulse response of the zero-phase filter; it decays within a few
  // hundred samples for the cutoffs the preprocessing allows, so 2 x 2000
  // samples leave no truncation.
  constexpr int kHalf = 2000;
  std::vector<double> h(2 * kHalf + 1, 0.0);
  h[kHalf] = 1.0;
  if (!filter.b.empty()) h = FiltFilt(filter, h);
  double s = 0.0;
  for (double v : h) s += v * v;
  double d = 0.0;
  for (double v : Difference(h, order)) d += v * v;
  return s > 0.0 ? std::sqrt(d / s) : NAN;
}

double EstimateNoiseFloor(const double* r, int n, const FilterCoefficients& filter) {
  if (n < 10) return NAN;
  std::vector<double> d = Difference(std::vector<double>(r, r + n), kOrder);
  const double med = Median(d);
  for (double& v : d) v = std::abs(v - med);
  const double g = DifferencedNoiseGain(filter, kOrder);
  return g > 0.0 ? 1.4826 * Median(d) / g : NAN;
}

double PoolNoiseFloors(const std::vector<int>& samples, const std::vector<double>& floors) {
  double sum = 0.0;
  long count = 0;
  for (size_t i = 0; i < floors.size() && i < samples.size(); ++i)
    if (std::isfinite(floors[i])) {
      sum += samples[i] * floors[i] * floors[i];
      count += samples[i];
    }
  return count > 0 ? std::sqrt(sum / count) : NAN;
}

double EstimateNoiseFloor(const double* simulated, const double* measured, int n,
                          const FilterCoefficients& filter) {
  if (n < 10) return NAN;
  std::vector<double> r(simulated, simulated + n);
  if (!filter.b.empty()) r = FiltFilt(filter, r);
  for (int i = 0; i < n; ++i) r[i] -= measured[i];
  return EstimateNoiseFloor(r.data(), n, filter);
}

double ResidualAutocorrelationFactor(const double* r, const std::vector<int>& offsets,
                                     const std::vector<int>& counts) {
  if (offsets.size() != counts.size())
    throw std::invalid_argument("ResidualAutocorrelationFactor: offsets and counts differ in size");
  for (size_t t = 0; t < offsets.size(); ++t)
    if (offsets[t] < 0 || counts[t] < 0)
      throw std::invalid_argument("ResidualAutocorrelationFactor: series " + std::to_string(t) +
                                  " has a negative offset or count");
  constexpr int K = kAutocorrelationMaxLag;
  std::vector<double> num(K + 1, 0.0);
  for (size_t t = 0; t < offsets.size(); ++t) {
    const double* x = r + offsets[t];
    const int len = counts[t];
    double mean = 0.0;
    for (int i = 0; i < len; ++i) mean += x[i];
    mean /= std::max(1, len);
    for (int k = 0; k <= K && k < len; ++k)
      for (int i = 0; i + k < len; ++i) num[k] += (x[i] - mean) * (x[i + k] - mean);
  }
  // A residual that is not finite (a failed simulation's) has no factor.
  if (!std::isfinite(num[0])) return NAN;
  if (!(num[0] > 0.0)) return 1.0;
  double f = 1.0;
  for (int k = 1; k <= K; ++k) f += 2.0 * (1.0 - k / (K + 1.0)) * num[k] / num[0];
  return std::isfinite(f) ? std::max(1.0, f) : NAN;
}

}  // namespace tessera
