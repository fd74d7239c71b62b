#include "calibrate/linearity_check.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "calibrate/parallel_for.h"

namespace tessera {

LinearityRatios CheckLinearity(const std::function<bool(const std::vector<double>&, double*)>& residuals,
                               const std::vector<double>& r_star, const std::vector<double>& jac,
                               const std::vector<double>& u, const std::vector<double>& lower,
                               const std::vector<double>& upper, const std::vector<double>& sigma,
                               const std::vector<bool>& checked, int threads) {
  const size_t n = u.size();
  const size_t m = r_star.size();
  if (lower.size() != n || upper.size() != n || sigma.size() != n || checked.size() != n ||
      jac.size() != m * n)
    throw std::invalid_argument("CheckLinearity: inconsistent sizes");
  LinearityRatios out;
  out.low.assign(n, NAN);
  out.high.assign(n, NAN);
  struct End {
    size_t i;
    double delta;  // scaled unknowns
    double* ratio;
  };
  std::vector<End> ends;
  for (size_t i = 0; i < n; ++i) {
    if (!checked[i] || !(sigma[i] > 0)) continue;
    const double half = 1.96 * sigma[i];
    const double lo = std::max(lower[i], u[i] - half) - u[i];
    const double hi = std::min(upper[i], u[i] + half) - u[i];
    if (-lo >= kMinEndFraction * half) ends.push_back({i, lo, &out.low[i]});
    if (hi >= kMinEndFraction * half) ends.push_back({i, hi, &out.high[i]});
  }
  out.evaluations = static_cast<int>(ends.size());
  ParallelFor(static_cast<int>(ends.size()), threads, [&](int e) {
    const End& end = ends[e];
    std::vector<double> v = u, r(m);
    v[end.i] += end.delta;
    if (!residuals(v, r.data())) {
      *end.ratio = INFINITY;
      return;
    }
    double simulated = 0.0, predicted = 0.0;
    for (size_t k = 0; k < m; ++k) {
      const double d = r[k] - r_star[k];
      const double l = end.delta * jac[k * n + end.i];
      simulated += d * d;
      predicted += l * l;
    }
    *end.ratio = predicted > 0 ? simulated / predicted : INFINITY;
  });
  return out;
}

}  // namespace tessera
