#include "calibrate/bound_active_set.h"

#include <cstddef>
#include <stdexcept>

namespace tessera {

int FreezeBoundActiveColumns(const double* u, const std::vector<double>& lower,
                             const std::vector<double>& upper, const double* r, int m, int n,
                             double* j) {
  if (static_cast<int>(lower.size()) != n || static_cast<int>(upper.size()) != n)
    throw std::invalid_argument("FreezeBoundActiveColumns: one lower and one upper bound per unknown");
  int frozen = 0;
  for (int k = 0; k < n; ++k) {
    const bool at_lower = u[k] <= lower[k], at_upper = u[k] >= upper[k];
    if (!at_lower && !at_upper) continue;
    double g = 0.0;  // (J^T r)_k
    for (int i = 0; i < m; ++i) g += j[static_cast<size_t>(i) * n + k] * r[i];
    if (!((at_lower && g > 0.0) || (at_upper && g < 0.0))) continue;
    for (int i = 0; i < m; ++i) j[static_cast<size_t>(i) * n + k] = 0.0;
    ++frozen;
  }
  return frozen;
}

int BoundActiveSet::Apply(const double* u, const double* r, int m, int n, double* j) {
  if (!on_) return 0;
  if (first_of_pass_) {
    first_of_pass_ = false;
    return 0;
  }
  const int frozen = FreezeBoundActiveColumns(u, lower_, upper_, r, m, n, j);
  frozen_ += frozen;
  return frozen;
}

}  // namespace tessera
