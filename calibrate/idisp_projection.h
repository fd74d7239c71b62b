#pragma once
// Variable projection of the fitted trials' iDisps (Golub and Pereyra, "The
// differentiation of pseudo-inverses and nonlinear least squares problems
// whose variables separate", SIAM J. Numer. Anal. 10, 1973): the iDisps
// enter the residuals linearly, so the fit can minimise over the tissue
// parameters alone, each evaluation with every trial's best iDisp.
//
// Law. Under force control a rigid shift of the vises shifts the whole rig:
// the v-block's displacement, measured from its aligned position, moves by
// the same amount once the iDisp ramp is over (docs/benchmarks.md, "Against
// the thesis": 2R lateral wide's sine peaks 0.8330 mm apart for iDisps
// 0.833 mm apart; an iDisp's finite-difference column is 1 +- 4e-6). So a
// trial t's residuals (mm, simulated - measured, over its m_t compared
// samples), simulated with the iDisp d_s (mm), are at any iDisp d
//     r_t(theta, d) = r_t(theta, d_s) + (d - d_s),
// and the trial's best iDisp for the tissue theta, within its bounds, is
//     d*(theta) = clamp(d_s - mean(r_t(theta, d_s)), lower, upper).
// ProjectTrialResiduals replaces r_t(theta, d_s) by r_t(theta, d*): the sum
// of squares is then the lowest any iDisp gives, and a least-squares fit of
// theta on these residuals is a fit of (theta, d) (the same minima). A
// finite difference of projected residuals is the projected derivative,
//     (I - 1 1^T / m_t) dr_t/dtheta        (d* inside its bounds),
//     dr_t/dtheta                           (d* at a bound),
// which ProjectTrialJacobian forms from unprojected derivatives (tangents).
// Units: mm for residuals and iDisps; the Jacobian's columns per unit of
// any unknown.
#include <vector>

namespace tessera {

struct ProjectedIdisp {
  double idisp = 0.0;    // d* (mm)
  bool clamped = false;  // d* at one of its bounds
};

// residuals: the trial's `count` residuals (mm) simulated with idisp_sim
// (mm), replaced by those at d*. lower <= upper (mm). A trial without
// samples keeps d_s. Non-finite residuals leave them unchanged and return
// d_s, clamped = false (the simulation failed: its caller's status says so).
ProjectedIdisp ProjectTrialResiduals(double idisp_sim, double lower, double upper, int count,
                                     double* residuals);

// The trial's Jacobian rows (row-major count x columns, unprojected: the
// derivatives at d_s, which are those at any d) made those of the projected
// residuals: each column's mean removed unless d* is clamped.
void ProjectTrialJacobian(const ProjectedIdisp& projection, int count, int columns,
                          double* jacobian);

}  // namespace tessera
