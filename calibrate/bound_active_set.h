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
#include <utility>
#include <vector>

namespace tessera {

// Zeroes the bound-active columns of the row-major m x n Jacobian j at u
// (residuals r, m entries), returns how many. lower and upper: n entries.
// @throws std::invalid_argument for bounds of another size than n.
int FreezeBoundActiveColumns(const double* u, const std::vector<double>& lower,
                             const std::vector<double>& upper, const double* r, int m, int n,
                             double* j);

// FreezeBoundActiveColumns over a fit's passes (FitOptions::
// freeze_bound_columns): off, or on for every Jacobian of a pass but its
// first. Ceres computes a solve's Jacobi scaling, 1 / (1 + |column|), from
// its iteration-0 Jacobian and keeps it for the solve; a column frozen
// there would get the scaling of a zero column (1) for the whole pass,
// whatever its size once it is free again. (A design choice, not a
// measured gain: on the CI twin of FitBoundActiveSetTest freezing the
// first Jacobians too reached the same cost in 133 simulations instead of
// 167, session 22's review.) Not thread-safe: one solve evaluates at a
// time (Ceres's num_threads = 1 in the fit).
class BoundActiveSet {
 public:
  BoundActiveSet(std::vector<double> lower, std::vector<double> upper)
      : lower_(std::move(lower)), upper_(std::move(upper)) {}
  // Before each pass (each Ceres solve): on or off from its next Jacobian,
  // that one left as it is.
  void BeginPass(bool on) {
    on_ = on;
    first_of_pass_ = true;
  }
  // Applies the rule to the Jacobian of a pass (the next one after
  // BeginPass is its first); returns the columns frozen.
  int Apply(const double* u, const double* r, int m, int n, double* j);
  long frozen_columns() const { return frozen_; }  // over all passes so far

 private:
  std::vector<double> lower_, upper_;
  bool on_ = false;
  bool first_of_pass_ = false;
  long frozen_ = 0;
};

}  // namespace tessera
