#pragma once
// The linearity check of a fit's 95 % intervals (FitOptions::linearity_factor).
//
// An interval from the covariance rests on the linear model of the
// residuals about the optimum u*,
//     r(u) ~ r* + J (u - u*),
// J the Jacobian the covariance was computed from. Moving unknown i alone
// to an end of its interval, u_i = u*_i + delta (delta = +-1.96 sigma_i,
// clipped to the bounds), that model predicts the change of the residuals
//     |r(end) - r*|^2 = delta^2 |J e_i|^2.
// The check simulates both ends and reports, per end, the ratio
//     q = |r(end) - r*|^2 / (delta^2 |J e_i|^2),
// 1 where the model holds over the interval; q < 1: the curves change less
// than predicted (the cost flattens: the interval is too narrow that way),
// q > 1: more. Units: r in the residuals' unit, u in the scaled unknowns of
// ParameterVector (ln p for log-scaled p); q is a pure number.
#include <functional>
#include <vector>

namespace tessera {

// An end the bounds clip to less than this fraction of 1.96 sigma_i is not
// checked: the curves' change over a much shorter step is the simulation's
// own jitter (contact and friction switching) rather than the model's
// slope (session 13: 14L's T_r, 0.3 % above its lower bound, read 4800 on
// that side).
constexpr double kMinEndFraction = 0.5;

struct LinearityRatios {
  // Per unknown, at the interval's low and high ends: q as above; NAN where
  // not checked or where the bound leaves less than kMinEndFraction of the
  // interval's half-width on that side; +inf where
  // the evaluation failed or J e_i is zero.
  std::vector<double> low, high;
  int evaluations = 0;  // calls of `residuals` made (2 per checked unknown, fewer at bounds)
};

// residuals(u, out): the m residuals at u (false if the simulation failed).
// r_star: the residuals at u; jac: J, m x n row-major; lower, upper: the
// unknowns' bounds; sigma: their standard errors; checked[i]: check unknown
// i. The evaluations run in parallel on up to `threads` threads.
// @throws std::invalid_argument for inconsistent sizes.
LinearityRatios CheckLinearity(const std::function<bool(const std::vector<double>&, double*)>& residuals,
                               const std::vector<double>& r_star, const std::vector<double>& jac,
                               const std::vector<double>& u, const std::vector<double>& lower,
                               const std::vector<double>& upper, const std::vector<double>& sigma,
                               const std::vector<bool>& checked, int threads);

}  // namespace tessera
