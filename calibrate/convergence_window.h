#pragma once
// When a least-squares pass has converged: its lowest accepted cost has
// stopped falling (FitOptions::function_tolerance_window).
//
// Law. With L_j the lowest cost after the j-th accepted step (iteration 0
// included; non-increasing), the pass has converged after accepted step k
// once k >= w and
//     L_{k-w} - L_k <= max(tau L_{k-w}, kappa rho s^2),   s^2 = 2 L_k / dof,
// tau the relative function tolerance, kappa the number of residual
// variances (dof = m - n residuals less unknowns; s^2 the residual variance
// at L_k for cost = 1/2 sum r^2), rho >= 1 the residuals' autocorrelation
// factor at L_k (1 + 2 sum_k (1 - k/(K+1)) rho_k: correlated residuals carry
// fewer independent samples, so one effective variance is rho s^2; the
// fit's covariance is scaled by the same factor; rho = 1: uncorrected).
// A cost change of kappa rho s^2 is a chi-square change of 2 kappa in
// effective samples; the 95 % confidence region of n unknowns spans
// chi2_n(0.95) (21 for n = 12), so steps that gain less move no parameter
// by a meaningful part of the interval the fit reports.
// Units: those of the cost (mm^2 in Tessera's fits).
#include <string>
#include <vector>

namespace tessera {

struct ConvergenceWindow {
  int window = 3;            // w, accepted steps
  double relative = 1e-4;    // tau
  double variances = 1.0;    // kappa (0: off)
  int dof = 1;               // m - n (>= 1)
  double inflation = 1.0;    // rho at L_k (>= 1; 1: s^2 uncorrected)
};

struct WindowVerdict {
  bool converged = false;
  double gain = 0.0;         // L_{k-w} - L_k
  double allowed = 0.0;      // max(tau L_{k-w}, kappa s^2)
  std::string message;       // when converged: the figures
};

// lowest: L_0 .. L_k. Not converged while fewer than w + 1 entries.
// @throws std::invalid_argument for w < 1, tau < 0, kappa < 0, dof < 1,
// rho < 1 or not finite.
WindowVerdict CheckConvergenceWindow(const std::vector<double>& lowest, const ConvergenceWindow& rule);

}  // namespace tessera
