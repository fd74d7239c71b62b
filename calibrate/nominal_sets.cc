#include "calibrate/nominal_sets.h"

#include <algorithm>
#include <stdexcept>

namespace tessera {

NominalSets ComputeNominalSets(const std::vector<FieldElementParameters>& optimized) {
  if (optimized.empty()) throw std::invalid_argument("ComputeNominalSets: no fitted set");
  constexpr int n = FieldElementParameters::kCount;
  std::array<double, n> mean{}, median{}, average{};
  for (int i = 0; i < n; ++i) {
    std::vector<double> v;
    for (const FieldElementParameters& p : optimized) v.push_back(p.ToArray()[i]);
    double s = 0.0;
    for (double x : v) s += x;
    mean[i] = s / v.size();
    std::sort(v.begin(), v.end());
    const size_t m = v.size();
    median[i] = m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
    average[i] = 0.5 * (mean[i] + median[i]);
  }
  NominalSets out;
  out.mean = FieldElementParameters::FromArray(mean);
  out.median = FieldElementParameters::FromArray(median);
  out.average = FieldElementParameters::FromArray(average);
  out.specimens = static_cast<int>(optimized.size());
  return out;
}

FieldElementParameters WithOwnToe(const FieldElementParameters& nominal,
                                  const FieldElementParameters& own) {
  FieldElementParameters p = nominal;
  p.toe_half_length = own.toe_half_length;
  return p;
}

}  // namespace tessera
