#pragma once
// The active set of a bounded least-squares step: which unknowns sit at a
// bound that the cost's gradient pushes them through.
//
// Law. For cost = 1/2 |r(u)|^2 with Jacobian J (m x n) at u in the box
// lower <= u <= upper, the gradient is g = J^T r. Unknown k is bound-active
// when u_k <= lower_k and g_k > 0 (descent, -g_k, points below the box) or
// u_k >= upper_k and g_k < 0 (descent points above it): the projected
// gradient's component k is zero, and a step that moves u_k leaves the box.
// FreezeBoundActiveColumns zeroes those columns of J. A Levenberg-Marquardt
// step (J^T J + mu D) d = -J^T r on the frozen J then has d_k = 0 for every
// frozen k (row k of the system reads mu D_kk d_k = 0), so the model's
// decrease -(J d)^T (r + J d / 2) is that of a step the bounds leave
// whole: Bertsekas's projected-Newton active set ("Projected Newton methods
// for optimization problems with simple constraints", SIAM J. Control
// Optim. 20, 1982) with the tolerance 0, which suits Ceres's steps, since
// its projection puts an unknown exactly on its bound.
// Units: those of u (any scaling) and r; no frame.
#include <vector>

namespace tessera {

// Zeroes the bound-active columns of the row-major m x n Jacobian j at u
// (residuals r, m entries), returns how many. lower and upper: n entries.
// @throws std::invalid_argument for bounds of another size than n.
int FreezeBoundActiveColumns(const double* u, const std::vector<double>& lower,
                             const std::vector<double>& upper, const double* r, int m, int n,
                             double* j);

}  // namespace tessera
