#include "calibrate/convergence_window.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tessera {

WindowVerdict CheckConvergenceWindow(const std::vector<double>& lowest, const ConvergenceWindow& rule) {
  if (rule.window < 1 || !(rule.relative >= 0) || !(rule.variances >= 0) || rule.dof < 1 ||
      !(rule.inflation >= 1.0) || !std::isfinite(rule.inflation))
    throw std::invalid_argument(
        "CheckConvergenceWindow: needs window >= 1, relative >= 0, variances >= 0, dof >= 1, 1 <= inflation < inf");
  WindowVerdict v;
  const size_t k = lowest.size();
  if (k <= static_cast<size_t>(rule.window)) return v;
  const double before = lowest[k - 1 - rule.window], now = lowest[k - 1];
  const double variance = rule.inflation * 2.0 * now / rule.dof;  // rho s^2
  v.gain = before - now;
  v.allowed = std::max(rule.relative * before, rule.variances * variance);
  v.converged = v.gain <= v.allowed;
  if (v.converged) {
    // "x s^2" uncorrected, "x rho s^2 ..., rho R" with the autocorrelation.
    const bool corrected = rule.inflation != 1.0;
    char rho[32] = "";
    if (corrected) std::snprintf(rho, sizeof(rho), ", rho %.3g", rule.inflation);
    char buf[340];
    std::snprintf(buf, sizeof(buf),
                  "Function tolerance reached over the last %d accepted steps: lowest cost %.6g -> %.6g, "
                  "gain %.3g <= max(%.2g x cost, %.3g x %s = %.3g%s)",
                  rule.window, before, now, v.gain, rule.relative, rule.variances, corrected ? "rho s^2" : "s^2",
                  rule.variances * variance, rho);
    v.message = buf;
  }
  return v;
}

}  // namespace tessera
