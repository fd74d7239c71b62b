#include "engine/implicit_force_solver.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace tessera {
namespace {

// Passes allowed to the hard rows' box program (MaxBoxPasses in the
// header): Murty's single pivots (SolveBoxQp, after 10 block passes)
// terminate for a positive definite S, but their number grows with the
// rows and S's conditioning: on the 14L twin's refits (session 35) up to
// 1894 passes for 49 rows at a condition number of 7e10, where a fixed 50
// failed the step ("did not settle") and with it the simulation. 50 per
// row (at least 50) covers that (1894 is 77 % of the 2450 allowed); a pass
// costs one factorisation of the free rows (49 rows: about 40 000 flops).
constexpr int kMinBoxPasses = 50;
constexpr int kBoxPassesPerRow = 50;

using Matrix6 = Eigen::Matrix<double, 6, 6>;

Matrix6 MassMatrix(const SolverBody& b) {
  Matrix6 m = Matrix6::Zero();
  m.topLeftCorner<3, 3>().diagonal().setConstant(b.mass);
  m.bottomRightCorner<3, 3>() = b.inertia_W;
  return m;
}

bool IsDynamic(const std::vector<SolverBody>& bodies, int i) {
  return i >= 0 && !bodies[i].kinematic;
}

void CheckBody(const std::vector<SolverBody>& bodies, int i, const char* what) {
  if (i < -1 || i >= static_cast<int>(bodies.size()))
    throw std::invalid_argument(std::string("ImplicitForceSolver: ") + what + " body " +
                                std::to_string(i) + " out of range");
}

// The band part of r <- L^-1 r for the columns of the row-major block
// `rows` (n rows of `stride` doubles; L's band row-major, half-band p),
// at row i over its first live(i) columns (all when live is null; columns
// beyond are zero there): per column the products of the scalar
// substitution, subtracted in the same order, the columns' independent
// updates vectorised.
void BandForwardRows(const double* L, int n, int p, double* rows, int stride, const int* live) {
  const int w = p + 1;
  for (int i = 0; i < n; ++i) {
    const int m = live != nullptr ? live[i] : stride;
    if (m == 0) continue;
    const double* Li = L + static_cast<size_t>(i) * w - i + p;
    double* __restrict ri = rows + static_cast<size_t>(i) * stride;
    for (int k = std::max(0, i - p); k < i; ++k) {
      const double l = Li[k];
      const double* __restrict rk = rows + static_cast<size_t>(k) * stride;
      for (int c = 0; c < m; ++c) ri[c] -= l * rk[c];
    }
    const double d = Li[i];
    for (int c = 0; c < m; ++c) ri[c] /= d;
  }
}

// Whether rows[indices[k]] act on the bodies `last` recorded for the last
// solve, in the same order (its row states then are this solve's guess);
// `last` is made this solve's.
bool SameRowBodies(const std::vector<HardRow>& rows, const std::vector<int>& indices,
                   std::vector<std::pair<int, int>>* last) {
  const int n = static_cast<int>(indices.size());
  bool same = static_cast<int>(last->size()) == n;
  last->resize(n);
  for (int k = 0; k < n; ++k) {
    const std::pair<int, int> bodies_k{rows[indices[k]].body_a, rows[indices[k]].body_b};
    same = same && (*last)[k] == bodies_k;
    (*last)[k] = bodies_k;
  }
  return same;
}

}  // namespace

int MaxBoxPasses(int rows) { return std::max(kMinBoxPasses, kBoxPassesPerRow * rows); }

bool SolveBoxQp(const Eigen::MatrixXd& S, const Eigen::VectorXd& r, const Eigen::VectorXd& lo,
                const Eigen::VectorXd& hi, Eigen::VectorXd* x_out, int* iterations,
                int max_iterations, BoxQpActiveSet* active_set, const std::vector<int>* initial_state) {
  // Block principal pivoting on the KKT conditions: free rows solve their
  // equations, rows at a bound keep the gradient g = S x - r pointing out of
  // the box (g >= 0 at lo, g <= 0 at hi). Each pass moves every violating row
  // to its other set; a pass that would cycle moves only the first one
  // (Murty's rule), which terminates.
  const int n = static_cast<int>(r.size());
  std::vector<int> state(n, 0);  // 0 free, -1 at lo, +1 at hi
  if (initial_state != nullptr) {
    if (static_cast<int>(initial_state->size()) != n)
      throw std::invalid_argument("SolveBoxQp: initial_state must have one entry per row");
    for (int i = 0; i < n; ++i) {
      const int g = (*initial_state)[i];
      if (g < 0 && std::isfinite(lo(i))) state[i] = -1;
      if (g > 0 && std::isfinite(hi(i))) state[i] = 1;
    }
  }
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  int passes = 0;
  bool single = false;
  Eigen::LDLT<Eigen::MatrixXd> factor;
  for (; passes < max_iterations; ++passes) {
    std::vector<int> free;
    for (int i = 0; i < n; ++i) {
      if (state[i] == 0) free.push_back(i);
      else x(i) = state[i] < 0 ? lo(i) : hi(i);
    }
    if (!free.empty()) {
      const int m = static_cast<int>(free.size());
      Eigen::MatrixXd Sf(m, m);
      Eigen::VectorXd rf(m);
      for (int a = 0; a < m; ++a) {
        rf(a) = r(free[a]);
        for (int i = 0; i < n; ++i)
          if (state[i] != 0) rf(a) -= S(free[a], i) * x(i);
        for (int b = 0; b < m; ++b) Sf(a, b) = S(free[a], free[b]);
      }
      factor.compute(Sf);
      const Eigen::VectorXd xf = factor.solve(rf);
      for (int a = 0; a < m; ++a) x(free[a]) = xf(a);
    } else {
      factor.compute(Eigen::MatrixXd(0, 0));  // no free row: an empty, initialised factor
    }
    const Eigen::VectorXd g = S * x - r;
    std::vector<int> violating;
    for (int i = 0; i < n; ++i) {
      const double scale = 1e-12 * (std::abs(r(i)) + 1.0);
      if (state[i] == 0 && (x(i) < lo(i) || x(i) > hi(i))) violating.push_back(i);
      if (state[i] < 0 && g(i) < -scale) violating.push_back(i);
      if (state[i] > 0 && g(i) > scale) violating.push_back(i);
    }
    if (violating.empty()) {
      *x_out = x;
      *iterations = passes + 1;
      if (active_set) {
        active_set->state = state;
        active_set->free_factor = std::move(factor);
      }
      return true;
    }
    if (passes >= 10) single = true;
    for (size_t k = 0; k < (single ? 1 : violating.size()); ++k) {
      const int i = violating[k];
      if (state[i] == 0) state[i] = x(i) < lo(i) ? -1 : 1;
      else state[i] = 0;
    }
  }
  *x_out = x.cwiseMax(lo).cwiseMin(hi);
  *iterations = passes;
  return false;
}

ImplicitForceSolver::ImplicitForceSolver(ImplicitForceSolverOptions options)
    : options_(options) {
  if (options_.border_degree < 2)
    throw std::invalid_argument("ImplicitForceSolver: border_degree must be >= 2");
}

int ImplicitForceSolver::DofOf(int body) const {
  const int s = slot_[body];
  return s >= 0 ? 6 * s : 6 * n_band_ + 6 * (-s - 1);
}

void ImplicitForceSolver::AddBlock(int dof_row, int dof_col, const Matrix6& block) {
  // Adds block at H(dof_row.., dof_col..) and its transpose at the mirrored
  // place, storing only the lower triangle.
  const int nbd = 6 * n_band_;
  const int p = half_band_;
  if (dof_row != dof_col && dof_row < nbd && dof_col < nbd && std::abs(dof_row - dof_col) + 5 <= p) {
    // An off-diagonal block inside the band (a chain's neighbours): its
    // lower-triangle image, without the per-entry tests below.
    const bool below = dof_row > dof_col;
    const int i0 = below ? dof_row : dof_col, j0 = below ? dof_col : dof_row;
    for (int a = 0; a < 6; ++a) {
      double* row = band_.data() + static_cast<size_t>(i0 + a) * (p + 1) + (j0 - i0 - a + p);
      for (int b = 0; b < 6; ++b) row[b] += below ? block(a, b) : block(b, a);
    }
    return;
  }
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      int i = dof_row + r, j = dof_col + c;
      if (dof_row == dof_col && c > r) continue;  // diagonal block: lower part
      if (i < j) std::swap(i, j);
      const double v = block(r, c);
      if (i < nbd) {
        if (i - j > p) throw std::logic_error("ImplicitForceSolver: entry outside the band");
        band_[static_cast<size_t>(i) * (p + 1) + (j - i + p)] += v;
      } else if (j < nbd) {
        border_coupling_(j, i - nbd) += v;
      } else {
        border_block_(i - nbd, j - nbd) += v;
      }
    }
  }
}

void ImplicitForceSolver::AddCrossBlock(int body_a, int body_b, const Matrix6& cross) {
  if (body_a == body_b) {
    AddBlock(DofOf(body_a), DofOf(body_a), cross + cross.transpose());
  } else {
    AddBlock(DofOf(body_a), DofOf(body_b), cross);
  }
}

bool ImplicitForceSolver::Factorize(std::string* message) {
  const int n = 6 * n_band_;
  const int p = half_band_;
  const int w = p + 1;
  double* L = band_.data();
  // Row by row, L(i, j) = (H(i, j) - sum_{k = j0}^{j - 1} L(i, k) L(j, k)) / L(j, j)
  // (j0 = max(0, i - p), which is also where row j's band starts for every
  // j in [j0, i]), and L(i, i) the square root of the same sum for j = i.
  // Each entry's products are subtracted in ascending k, but as soon as
  // L(i, k) is final rather than entry by entry: the updates of one row's
  // later entries are independent of each other (no chain of p dependent
  // subtractions per entry).
  for (int i = 0; i < n; ++i) {
    const int j0 = std::max(0, i - p);
    double* Li = L + static_cast<size_t>(i) * w - i + p;  // Li[k] = L(i, k)
    for (int j = j0; j < i; ++j) {
      const double* Lj = L + static_cast<size_t>(j) * w - j + p;
      const double l = Li[j] / Lj[j];
      Li[j] = l;
      for (int jj = j + 1; jj <= i; ++jj) Li[jj] -= l * L[static_cast<size_t>(jj) * w - jj + p + j];
    }
    const double s = Li[i];
    if (!(s > 0.0)) {
      *message = "the step matrix is not positive definite (dof " + std::to_string(i) + ")";
      return false;
    }
    Li[i] = std::sqrt(s);
  }
  if (n_border_ == 0) return true;
  // X = L^-1 B, S = C - X^T X.
  x_rows_ = border_coupling_;
  BandForwardRows(L, n, p, x_rows_.data(), static_cast<int>(x_rows_.cols()), nullptr);
  x_ = x_rows_;
  Eigen::MatrixXd S = border_block_.selfadjointView<Eigen::Lower>();
  S.noalias() -= x_.transpose() * x_;
  schur_.compute(S);
  if (schur_.info() != Eigen::Success) {
    *message = "the border block of the step matrix is not positive definite";
    return false;
  }
  return true;
}

void ImplicitForceSolver::ForwardInPlace(Eigen::Ref<Eigen::VectorXd> r, int first_nonzero) const {
  const int n = 6 * n_band_;
  const int p = half_band_;
  const int w = p + 1;
  const double* L = band_.data();
  double* y = r.data();
  for (int i = std::max(0, first_nonzero); i < n; ++i) {
    const double* Li = L + static_cast<size_t>(i) * w - i + p;
    double s = y[i];
    for (int k = std::max(first_nonzero, i - p); k < i; ++k) s -= Li[k] * y[k];
    y[i] = s / Li[i];
  }
  if (n_border_ > 0) {
    auto z = r.tail(6 * n_border_);
    if (first_nonzero < n) z.noalias() -= x_.transpose() * r.head(n);
    schur_.matrixL().solveInPlace(z);
  }
}

void ImplicitForceSolver::BackwardInPlace(Eigen::Ref<Eigen::VectorXd> r) const {
  const int n = 6 * n_band_;
  const int p = half_band_;
  const int w = p + 1;
  const double* L = band_.data();
  double* y = r.data();
  if (n_border_ > 0) {
    auto z = r.tail(6 * n_border_);
    schur_.matrixU().solveInPlace(z);
    r.head(n).noalias() -= x_ * z;
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = y[i];
    const int k1 = std::min(n - 1, i + p);
    for (int k = i + 1; k <= k1; ++k)
      s -= L[static_cast<size_t>(k) * w - k + p + i] * y[k];
    y[i] = s / L[static_cast<size_t>(i) * w - i + p + i];
  }
}

void ImplicitForceSolver::ForwardInPlace(RowMajorMatrix* R) const {
  const int n = 6 * n_band_;
  const int c = static_cast<int>(R->cols());
  if (c > 0) BandForwardRows(band_.data(), n, half_band_, R->data(), c, nullptr);
  if (n_border_ > 0 && c > 0) {
    auto z = R->bottomRows(6 * n_border_);
    z.noalias() -= x_.transpose() * R->topRows(n);
    schur_.matrixL().solveInPlace(z);
  }
}

void ImplicitForceSolver::ForwardColumnsInPlace(Eigen::MatrixXd* W, const std::vector<int>& first) {
  const int n = 6 * n_band_;
  const int nc = static_cast<int>(W->cols());
  // Columns ordered by their first non-zero dof: at row i the columns
  // non-zero so far are the first `live` ones.
  w_order_.resize(nc);
  for (int k = 0; k < nc; ++k) w_order_[k] = k;
  std::stable_sort(w_order_.begin(), w_order_.end(), [&](int a, int b) { return first[a] < first[b]; });
  w_rows_.resize(n, nc);
  for (int c = 0; c < nc; ++c) w_rows_.col(c) = W->col(w_order_[c]).head(n);
  w_live_.resize(n);
  for (int i = 0, live = 0; i < n; ++i) {
    while (live < nc && first[w_order_[live]] <= i) ++live;
    w_live_[i] = live;
  }
  BandForwardRows(band_.data(), n, half_band_, w_rows_.data(), nc, w_live_.data());
  for (int c = 0; c < nc; ++c) {
    const int k = w_order_[c];
    auto col = W->col(k);
    col.head(n) = w_rows_.col(c);
    if (n_border_ > 0) {
      // ForwardInPlace's border part, column by column as there.
      auto z = col.tail(6 * n_border_);
      if (first[k] < n) z.noalias() -= x_.transpose() * col.head(n);
      schur_.matrixL().solveInPlace(z);
    }
  }
}

void ImplicitForceSolver::BackwardInPlace(RowMajorMatrix* R) const {
  const int n = 6 * n_band_;
  const int p = half_band_;
  const int w = p + 1;
  const int c = static_cast<int>(R->cols());
  const double* L = band_.data();
  if (n_border_ > 0 && c > 0) {
    auto z = R->bottomRows(6 * n_border_);
    schur_.matrixU().solveInPlace(z);
    R->topRows(n).noalias() -= x_ * z;
  }
  for (int i = n - 1; i >= 0; --i) {
    auto ri = R->row(i);
    const int k1 = std::min(n - 1, i + p);
    for (int k = i + 1; k <= k1; ++k)
      ri.noalias() -= L[static_cast<size_t>(k) * w - k + p + i] * R->row(k);
    ri /= L[static_cast<size_t>(i) * w - i + p + i];
  }
}

ImplicitStepSolution ImplicitForceSolver::Solve(double h, const std::vector<SolverBody>& bodies,
                                                const std::vector<SoftCoupling>& couplings,
                                                const std::vector<HardRow>& hard_rows) {
  if (!(h > 0.0)) throw std::invalid_argument("ImplicitForceSolver: h must be > 0");
  const int nbodies = static_cast<int>(bodies.size());
  for (int i = 0; i < nbodies; ++i)
    if (!bodies[i].kinematic && !(bodies[i].mass > 0.0))
      throw std::invalid_argument("ImplicitForceSolver: body " + std::to_string(i) +
                                  " has no positive mass");
  for (const SoftCoupling& c : couplings) {
    CheckBody(bodies, c.body_a, "coupling");
    CheckBody(bodies, c.body_b, "coupling");
    const int m = static_cast<int>(c.f0.size());
    if (c.J_a.rows() != m || c.A.rows() != m || c.A.cols() != m ||
        (c.body_b >= 0 && c.J_b.rows() != m))
      throw std::invalid_argument("ImplicitForceSolver: coupling rows do not match");
  }
  for (const HardRow& r : hard_rows) {
    CheckBody(bodies, r.body_a, "hard row");
    CheckBody(bodies, r.body_b, "hard row");
    if (r.cfm < 0.0) throw std::invalid_argument("ImplicitForceSolver: cfm must be >= 0");
    if (!(r.lo <= 0.0 && r.hi >= 0.0))
      throw std::invalid_argument("ImplicitForceSolver: bounds must satisfy lo <= 0 <= hi");
    if (r.fold && !(r.cfm > 0.0))
      throw std::invalid_argument("ImplicitForceSolver: a folded row needs cfm > 0");
  }

  // Rows: folded (into H) and hard (the Schur system), each acting on a
  // dynamic body.
  tangent_ready_ = false;
  active_.clear();
  active_set_.state.clear();
  folded_.clear();
  for (int r = 0; r < static_cast<int>(hard_rows.size()); ++r) {
    if (!IsDynamic(bodies, hard_rows[r].body_a) && !IsDynamic(bodies, hard_rows[r].body_b))
      continue;
    (hard_rows[r].fold ? folded_ : active_).push_back(r);
  }

  // Structure: distinct dynamic neighbours per dynamic body, through the
  // soft couplings and the folded rows.
  std::vector<std::vector<int>> neighbours(nbodies);
  auto link = [&](int a, int b) {
    if (IsDynamic(bodies, a) && IsDynamic(bodies, b) && a != b) {
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
  };
  for (const SoftCoupling& c : couplings) link(c.body_a, c.body_b);
  for (int r : folded_) link(hard_rows[r].body_a, hard_rows[r].body_b);
  slot_.assign(nbodies, 0);
  n_band_ = 0;
  n_border_ = 0;
  for (int i = 0; i < nbodies; ++i) {
    if (bodies[i].kinematic) continue;
    std::vector<int>& nb = neighbours[i];
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  for (int i = 0; i < nbodies; ++i) {
    if (bodies[i].kinematic) {
      slot_[i] = 0;
      continue;
    }
    if (static_cast<int>(neighbours[i].size()) > options_.border_degree) {
      slot_[i] = -(++n_border_);
    } else {
      slot_[i] = n_band_++;
    }
  }
  int bandwidth = 0;
  for (int i = 0; i < nbodies; ++i) {
    if (bodies[i].kinematic || slot_[i] < 0) continue;
    for (int j : neighbours[i])
      if (slot_[j] >= 0) bandwidth = std::max(bandwidth, std::abs(slot_[i] - slot_[j]));
  }
  half_band_ = 6 * (bandwidth + 1) - 1;
  const int nbd = 6 * n_band_;
  const int ndof = nbd + 6 * n_border_;
  band_.assign(static_cast<size_t>(nbd) * (half_band_ + 1), 0.0);
  border_coupling_.setZero(nbd, 6 * n_border_);
  border_block_.setZero(6 * n_border_, 6 * n_border_);

  ImplicitStepSolution sol;
  sol.bandwidth = bandwidth;
  sol.border_bodies = n_border_;
  sol.lambda_hard.assign(hard_rows.size(), 0.0);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(ndof);
  for (int i = 0; i < nbodies; ++i) {
    if (bodies[i].kinematic) continue;
    const Matrix6 m = MassMatrix(bodies[i]);
    const int d = DofOf(i);
    AddBlock(d, d, m);
    b.segment<6>(d) = m * bodies[i].u0 + h * bodies[i].wrench;
  }
  for (const SoftCoupling& c : couplings) {
    const bool da = IsDynamic(bodies, c.body_a), db = IsDynamic(bodies, c.body_b);
    RowVector y_known = RowVector::Zero(c.f0.size());
    if (c.body_a >= 0 && !da) y_known += c.J_a * bodies[c.body_a].u0;
    if (c.body_b >= 0 && !db) y_known += c.J_b * bodies[c.body_b].u0;
    const RowVector f0 = c.f0 - c.A * y_known;
    // h J^T A J per pair of bodies, with fixed-size products for the
    // 6-row couplings (field elements) and small dynamic ones otherwise.
    Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6> AJa_t, AJb_t;  // (A J)^T
    if (c.f0.size() == 6) {
      const Matrix6 A6 = c.A;
      if (da) AJa_t.noalias() = (A6 * Matrix6(c.J_a)).transpose();
      if (db) AJb_t.noalias() = (A6 * Matrix6(c.J_b)).transpose();
    } else {
      if (da) AJa_t.noalias() = (c.A * c.J_a).transpose();
      if (db) AJb_t.noalias() = (c.A * c.J_b).transpose();
    }
    auto product = [&](const RowJacobian& J, const Eigen::Matrix<double, 6, Eigen::Dynamic, 0,
                                                                  6, 6>& AJ_t) -> Matrix6 {
      if (J.rows() == 6) return h * (Matrix6(J).transpose() * Matrix6(AJ_t.transpose()));
      return h * (J.transpose() * AJ_t.transpose());
    };
    if (da) {
      const int d = DofOf(c.body_a);
      b.segment<6>(d) += h * (c.J_a.transpose() * f0);
      AddBlock(d, d, product(c.J_a, AJa_t));
    }
    if (db) {
      const int d = DofOf(c.body_b);
      b.segment<6>(d) += h * (c.J_b.transpose() * f0);
      AddBlock(d, d, product(c.J_b, AJb_t));
    }
    if (da && db) {
      AddCrossBlock(c.body_a, c.body_b, product(c.J_a, AJb_t));
    }
  }

  // The folded rows' states: the last solve's where its folded rows act on
  // the same bodies in the same order, else all inside their bounds.
  const int nf = static_cast<int>(folded_.size());
  {
    const bool warm = SameRowBodies(hard_rows, folded_, &fold_warm_bodies_) &&
                      static_cast<int>(fold_state_.size()) == nf;
    if (!warm) fold_state_.assign(nf, 0);
    for (int k = 0; k < nf; ++k) {
      const HardRow& r = hard_rows[folded_[k]];
      if ((fold_state_[k] < 0 && !std::isfinite(r.lo)) || (fold_state_[k] > 0 && !std::isfinite(r.hi)))
        fold_state_[k] = 0;
    }
  }
  if (nf > 0) {
    base_band_ = band_;
    base_border_coupling_ = border_coupling_;
    base_border_block_ = border_block_;
  }
  // J u over a row's bodies (kinematic ones at their known velocity).
  auto row_velocity = [&](const HardRow& r, const Eigen::VectorXd& u_all) {
    double v = 0.0;
    if (IsDynamic(bodies, r.body_a)) v += r.J_a.dot(u_all.segment<6>(DofOf(r.body_a)));
    else if (r.body_a >= 0) v += r.J_a.dot(bodies[r.body_a].u0);
    if (IsDynamic(bodies, r.body_b)) v += r.J_b.dot(u_all.segment<6>(DofOf(r.body_b)));
    else if (r.body_b >= 0) v += r.J_b.dot(bodies[r.body_b].u0);
    return v;
  };
  // Passes: 10 switching every failing row, then one row each (Murty), so
  // at least as many as there are rows to switch.
  const int kMaxFoldPasses = 50 + 2 * static_cast<int>(folded_.size());
  Eigen::VectorXd u_all;
  bool settled = false;
  bool single = false;
  for (int pass = 0; pass < kMaxFoldPasses; ++pass) {
    sol.fold_passes = pass + 1;
    u_all = b;
    if (pass > 0) {
      band_ = base_band_;
      border_coupling_ = base_border_coupling_;
      border_block_ = base_border_block_;
    }
    for (int k = 0; k < nf; ++k) {
      const HardRow& r = hard_rows[folded_[k]];
      const bool da = IsDynamic(bodies, r.body_a), db = IsDynamic(bodies, r.body_b);
      if (fold_state_[k] != 0) {
        // At a bound: a known force.
        const double lambda = fold_state_[k] < 0 ? r.lo : r.hi;
        if (da) u_all.segment<6>(DofOf(r.body_a)) += (h * lambda) * r.J_a;
        if (db) u_all.segment<6>(DofOf(r.body_b)) += (h * lambda) * r.J_b;
        continue;
      }
      // Inside: the one-row coupling lambda = (rhs' - J u) / cfm, rhs' the
      // target less the kinematic bodies' part.
      double rhs = r.rhs;
      if (r.body_a >= 0 && !da) rhs -= r.J_a.dot(bodies[r.body_a].u0);
      if (r.body_b >= 0 && !db) rhs -= r.J_b.dot(bodies[r.body_b].u0);
      const double a = h / r.cfm;
      if (da) {
        const int d = DofOf(r.body_a);
        u_all.segment<6>(d) += (a * rhs) * r.J_a;
        AddBlock(d, d, a * r.J_a * r.J_a.transpose());
      }
      if (db) {
        const int d = DofOf(r.body_b);
        u_all.segment<6>(d) += (a * rhs) * r.J_b;
        AddBlock(d, d, a * r.J_b * r.J_b.transpose());
      }
      if (da && db) {
        AddCrossBlock(r.body_a, r.body_b, a * r.J_a * r.J_b.transpose());
      }
    }
    if (!Factorize(&sol.message)) return sol;
    // With H = L L^T: w = L^-1 b; the hard rows; then u = L^-T (w + h W lambda).
    ForwardInPlace(u_all);
    if (!SolveHardRows(h, bodies, hard_rows, &u_all, &sol)) return sol;
    BackwardInPlace(u_all);
    // The folded rows' forces and the box program's conditions on them.
    std::vector<int> violating;
    for (int k = 0; k < nf; ++k) {
      const HardRow& r = hard_rows[folded_[k]];
      const double ju = row_velocity(r, u_all);
      const double scale = 1e-12 * (std::abs(r.rhs) + 1.0);
      double& lambda = sol.lambda_hard[folded_[k]];
      if (fold_state_[k] == 0) {
        lambda = (r.rhs - ju) / r.cfm;
        if (lambda < r.lo || lambda > r.hi) violating.push_back(k);
      } else {
        lambda = fold_state_[k] < 0 ? r.lo : r.hi;
        const double g = ju + r.cfm * lambda - r.rhs;
        if ((fold_state_[k] < 0 && g < -scale) || (fold_state_[k] > 0 && g > scale))
          violating.push_back(k);
      }
    }
    if (violating.empty()) {
      settled = true;
      break;
    }
    if (pass >= 10) single = true;
    for (size_t v = 0; v < (single ? 1 : violating.size()); ++v) {
      const int k = violating[v];
      const double lambda = sol.lambda_hard[folded_[k]];
      if (fold_state_[k] == 0) fold_state_[k] = lambda < hard_rows[folded_[k]].lo ? -1 : 1;
      else fold_state_[k] = 0;
    }
  }
  if (!settled) {
    fold_state_.clear();
    sol.message = "the folded bounded rows did not settle";
    return sol;
  }
  folded_rows_.clear();
  for (int r : folded_) folded_rows_.push_back(hard_rows[r]);

  sol.u.resize(nbodies);
  for (int i = 0; i < nbodies; ++i)
    sol.u[i] = bodies[i].kinematic ? bodies[i].u0 : SolverVector6(u_all.segment<6>(DofOf(i)));
  sol.lambda.resize(couplings.size());
  for (size_t k = 0; k < couplings.size(); ++k) {
    const SoftCoupling& c = couplings[k];
    RowVector y = RowVector::Zero(c.f0.size());
    if (c.body_a >= 0) y += c.J_a * sol.u[c.body_a];
    if (c.body_b >= 0) y += c.J_b * sol.u[c.body_b];
    sol.lambda[k] = c.f0 - c.A * y;
  }
  if (!u_all.allFinite()) {
    sol.message = "non-finite velocities";
    return sol;
  }
  sol.ok = true;
  kinematic_.assign(nbodies, 0);
  for (int i = 0; i < nbodies; ++i) kinematic_[i] = bodies[i].kinematic ? 1 : 0;
  num_hard_rows_ = static_cast<int>(hard_rows.size());
  h_ = h;
  tangent_ready_ = true;
  return sol;
}

bool ImplicitForceSolver::SolveHardRows(double h, const std::vector<SolverBody>& bodies,
                                        const std::vector<HardRow>& hard_rows,
                                        Eigen::VectorXd* u_all_out, ImplicitStepSolution* sol) {
  // The hard rows' W = L^-1 G^T gives the Schur complement h W^T W +
  // diag(cfm) and G H^-1 b = W^T w.
  Eigen::VectorXd& u_all = *u_all_out;
  const int ndof = static_cast<int>(u_all.size());
  const std::vector<int>& active = active_;
  const int nh = static_cast<int>(active.size());
  if (nh == 0) return true;
  Eigen::MatrixXd& W = w_;
  W.setZero(ndof, nh);
  Eigen::VectorXd rhs(nh);
  std::vector<int> first_dof(nh, ndof);  // W's column k is zero above it
  for (int k = 0; k < nh; ++k) {
    const HardRow& r = hard_rows[active[k]];
    rhs(k) = r.rhs;
    int first = ndof;
    if (IsDynamic(bodies, r.body_a)) {
      W.col(k).segment<6>(DofOf(r.body_a)) += r.J_a;
      first = std::min(first, DofOf(r.body_a));
    } else if (r.body_a >= 0) {
      rhs(k) -= r.J_a.dot(bodies[r.body_a].u0);
    }
    if (IsDynamic(bodies, r.body_b)) {
      W.col(k).segment<6>(DofOf(r.body_b)) += r.J_b;
      first = std::min(first, DofOf(r.body_b));
    } else if (r.body_b >= 0) {
      rhs(k) -= r.J_b.dot(bodies[r.body_b].u0);
    }
    first_dof[k] = first;
  }
  ForwardColumnsInPlace(&W, first_dof);
  rhs.noalias() -= W.transpose() * u_all;
  // S = h W^T W over the rows where both columns can be non-zero (a
  // contact row of segment s starts at s's dofs).
  Eigen::MatrixXd& S = s_;
  S.resize(nh, nh);
  for (int i = 0; i < nh; ++i) {
    for (int j = 0; j <= i; ++j) {
      const int start = std::min(std::max(first_dof[i], first_dof[j]), ndof);
      const int len = ndof - start;
      S(i, j) = S(j, i) = h * W.col(i).segment(start, len).dot(W.col(j).segment(start, len));
    }
  }
  bool bounded = false;
  Eigen::VectorXd lo(nh), hi(nh);
  for (int k = 0; k < nh; ++k) {
    const HardRow& r = hard_rows[active[k]];
    S(k, k) += r.cfm;
    lo(k) = r.lo;
    hi(k) = r.hi;
    if (std::isfinite(r.lo) || std::isfinite(r.hi)) bounded = true;
  }
  Eigen::VectorXd lambda;
  if (!bounded) {
    active_set_.state.assign(nh, 0);
    active_set_.free_factor.compute(S);
    lambda = active_set_.free_factor.solve(rhs);
    if (active_set_.free_factor.info() != Eigen::Success) lambda.setConstant(NAN);
  } else {
    // The last solve's states as the first guess, where its rows act on
    // the same bodies in the same order.
    const bool warm = SameRowBodies(hard_rows, active, &warm_bodies_) &&
                      static_cast<int>(warm_state_.size()) == nh;
    int iterations = 0;
    const bool settled = SolveBoxQp(S, rhs, lo, hi, &lambda, &iterations, MaxBoxPasses(nh), &active_set_,
                                    warm ? &warm_state_ : nullptr);
    sol->box_iterations += iterations;
    if (!settled) {
      warm_state_.clear();
      sol->message = "the bounded hard rows did not settle";
      return false;
    }
    warm_state_ = active_set_.state;
  }
  if (!lambda.allFinite()) {
    sol->message = "the hard rows are singular (redundant rigid constraints)";
    return false;
  }
  u_all.noalias() += h * (W * lambda);
  for (int k = 0; k < nh; ++k) sol->lambda_hard[active[k]] = lambda(k);
  return true;
}

bool ImplicitForceSolver::SolveTangent(const std::vector<Eigen::MatrixXd>& db,
                                       const Eigen::MatrixXd& drhs,
                                       const Eigen::MatrixXd& dlambda_bound,
                                       std::vector<Eigen::MatrixXd>* du, Eigen::MatrixXd* dlambda,
                                       std::string* message) const {
  if (!tangent_ready_) {
    *message = "no successful solve to linearise";
    return false;
  }
  const int nbodies = static_cast<int>(kinematic_.size());
  if (static_cast<int>(db.size()) != nbodies)
    throw std::invalid_argument("ImplicitForceSolver::SolveTangent: one db per body expected");
  const int columns = nbodies > 0 ? static_cast<int>(db[0].cols()) : 0;
  if (drhs.rows() != num_hard_rows_ || dlambda_bound.rows() != num_hard_rows_ ||
      drhs.cols() != columns || dlambda_bound.cols() != columns)
    throw std::invalid_argument("ImplicitForceSolver::SolveTangent: hard-row sizes do not match");
  const int ndof = 6 * (n_band_ + n_border_);
  RowMajorMatrix z = RowMajorMatrix::Zero(ndof, columns);
  for (int i = 0; i < nbodies; ++i) {
    if (kinematic_[i]) continue;
    if (db[i].rows() != 6 || db[i].cols() != columns)
      throw std::invalid_argument("ImplicitForceSolver::SolveTangent: db must be 6 x columns");
    z.middleRows<6>(DofOf(i)) = db[i];
  }
  // Folded rows: inside their bounds, d lambda = (drhs - J du) / cfm, the
  // J^T J part already in H and h J^T drhs / cfm on the right; at a bound,
  // h J^T dlambda_bound.
  auto add_row_wrench = [&](const HardRow& r, double scale, const Eigen::MatrixXd& rows, int k) {
    if (r.body_a >= 0 && !kinematic_[r.body_a])
      z.middleRows<6>(DofOf(r.body_a)).noalias() += (scale * r.J_a) * rows.row(k);
    if (r.body_b >= 0 && !kinematic_[r.body_b])
      z.middleRows<6>(DofOf(r.body_b)).noalias() += (scale * r.J_b) * rows.row(k);
  };
  for (size_t f = 0; f < folded_.size(); ++f) {
    const HardRow& r = folded_rows_[f];
    if (fold_state_[f] == 0) add_row_wrench(r, h_ / r.cfm, drhs, folded_[f]);
    else add_row_wrench(r, h_, dlambda_bound, folded_[f]);
  }
  ForwardInPlace(&z);
  dlambda->setZero(num_hard_rows_, columns);
  const int nh = static_cast<int>(active_.size());
  if (nh > 0) {
    const std::vector<int>& state = active_set_.state;
    std::vector<int> free, fixed;
    for (int k = 0; k < nh; ++k) (state[k] == 0 ? free : fixed).push_back(k);
    Eigen::MatrixXd dl = Eigen::MatrixXd::Zero(nh, columns);
    for (int k : fixed) dl.row(k) = dlambda_bound.row(active_[k]);
    if (!free.empty()) {
      const int m = static_cast<int>(free.size());
      Eigen::MatrixXd rf(m, columns);
      const Eigen::MatrixXd wz = w_.transpose() * z;
      for (int a = 0; a < m; ++a) {
        rf.row(a) = drhs.row(active_[free[a]]) - wz.row(free[a]);
        for (int k : fixed) rf.row(a) -= s_(free[a], k) * dl.row(k);
      }
      // The solve's own factorisation of the free rows.
      const Eigen::MatrixXd x = active_set_.free_factor.solve(rf);
      for (int a = 0; a < m; ++a) dl.row(free[a]) = x.row(a);
    }
    z.noalias() += h_ * (w_ * dl);
    for (int k = 0; k < nh; ++k) dlambda->row(active_[k]) = dl.row(k);
  }
  BackwardInPlace(&z);
  du->assign(nbodies, Eigen::MatrixXd::Zero(6, columns));
  for (int i = 0; i < nbodies; ++i)
    if (!kinematic_[i]) (*du)[i] = z.middleRows<6>(DofOf(i));
  for (size_t f = 0; f < folded_.size(); ++f) {
    const HardRow& r = folded_rows_[f];
    const int k = folded_[f];
    if (fold_state_[f] != 0) {
      dlambda->row(k) = dlambda_bound.row(k);
      continue;
    }
    Eigen::RowVectorXd dv = drhs.row(k);
    if (r.body_a >= 0) dv.noalias() -= r.J_a.transpose() * (*du)[r.body_a];
    if (r.body_b >= 0) dv.noalias() -= r.J_b.transpose() * (*du)[r.body_b];
    dlambda->row(k) = dv / r.cfm;
  }
  if (!z.allFinite()) {
    *message = "non-finite tangent";
    return false;
  }
  return true;
}

std::vector<SolverVector6> ImplicitForceSolver::SoftWrenches(
    const std::vector<SolverBody>& bodies, const std::vector<SoftCoupling>& couplings,
    const ImplicitStepSolution& solution) {
  std::vector<SolverVector6> w(bodies.size(), SolverVector6::Zero());
  for (size_t k = 0; k < couplings.size(); ++k) {
    const SoftCoupling& c = couplings[k];
    if (c.body_a >= 0) w[c.body_a] += c.J_a.transpose() * solution.lambda[k];
    if (c.body_b >= 0) w[c.body_b] += c.J_b.transpose() * solution.lambda[k];
  }
  return w;
}

}  // namespace tessera
