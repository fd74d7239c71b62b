#pragma once
// The linearly implicit (backward-Euler) step of a set of rigid bodies joined
// by stiff spring-dampers ("soft couplings") and a few rigid or ERP/CFM rows
// ("hard rows"), solved with the sparsity of a tissue: a banded part (a chain
// of segments, later a grid) plus a few dense "border" bodies (the v-block,
// an indenter) that touch many segments. Pure Eigen: no ODE here.
//
// Law. Body k has the generalised velocity u_k = [v_WBo_W; w_WB_W] (m/s,
// rad/s, world frame, at its centre of mass), mass matrix M_k = diag(m I,
// I_W) and an external wrench f_k = [force; torque] (N, N*m, world, at the
// centre of mass; gyroscopic torque included by the caller). A soft coupling
// c between bodies a and b has a row-space velocity
//     y_c = J_a u_a + J_b u_b                      (rows x 6 each)
// and carries the row force
//     lambda_c = f0_c - A_c y_c(n+1),               A_c symmetric >= 0,
// i.e. a spring-damper f(x_n) - (h K_t + C) J v_{n+1} linearised about the
// start of the step. Body a receives the wrench J_a^T lambda_c, body b
// J_b^T lambda_c. A hard row r satisfies
//     J_r u(n+1) = rhs_r - cfm_r lambda_r            (ODE's row convention),
// with wrench J_r^T lambda_r. The step solves
//     M (u(n+1) - u(n)) = h (f + sum_c J_c^T lambda_c + sum_r J_r^T lambda_r)
// exactly (to rounding): with H = M + h sum_c J_c^T A_c J_c,
//     H u = M u(n) + h (f + sum_c J_c^T f0_c) + h J_h^T lambda_h,
//     (h J_h H^-1 J_h^T + diag(cfm)) lambda_h = rhs - J_h H^-1 b,
// the last with the rows' bounds as a box-constrained convex quadratic
// program (the bounded LCP of ODE's dWorldStep), solved exactly by active
// sets on this small dense system.
// Kinematic bodies (and the world, index -1) have known velocities; their
// terms move to the right-hand side.
//
// Structure. Bodies with more than `border_degree` distinct soft neighbours
// are border bodies; the others keep their index order and must form a band
// (couplings between band bodies at most `w` positions apart). H is factored
// by a banded Cholesky of the band part (cost ~ 36 n (6 w + 6)^2 / 2) and a
// dense Schur complement for the border. Hard rows cost one pair of
// triangular solves each; bounded rows with CFM can instead be folded into
// H while inside their bounds (HardRow::fold, Solve's "Folded rows").
//
// Units: SI throughout. Frames: world W.
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace tessera {

using SolverVector6 = Eigen::Matrix<double, 6, 1>;
// Row-space matrices of up to 6 rows (no heap allocation).
using RowJacobian = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor, 6, 6>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
using RowVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;

struct SolverBody {
  bool kinematic = false;       // velocity u0 is prescribed for the step
  double mass = 0.0;            // kg (> 0 unless kinematic)
  Eigen::Matrix3d inertia_W = Eigen::Matrix3d::Identity();  // kg*m^2, about COM
  SolverVector6 u0 = SolverVector6::Zero();     // [m/s; rad/s] at the start
  SolverVector6 wrench = SolverVector6::Zero(); // [N; N*m] external, whole step
};

struct SoftCoupling {
  int body_a = -1, body_b = -1;  // -1: the world
  RowJacobian J_a, J_b;          // rows x 6 (J_b ignored for the world)
  RowMatrix A;                   // rows x rows, symmetric positive semi-definite
  RowVector f0;                  // rows
};

struct HardRow {
  int body_a = -1, body_b = -1;
  SolverVector6 J_a = SolverVector6::Zero(), J_b = SolverVector6::Zero();
  double rhs = 0.0;  // target of J u (m/s or rad/s)
  double cfm = 0.0;  // >= 0, (m/s) per N
  // Bounds of lambda (N or N*m), as ODE's lo/hi: a row at a bound no longer
  // holds J u = rhs - cfm lambda (a friction row sliding at its limit).
  double lo = -INFINITY, hi = INFINITY;
  // A bounded row with cfm > 0 may be folded into H instead of the hard
  // rows' Schur system (ImplicitForceSolver::Solve, "Folded rows"): the same
  // solution to rounding, for a factorisation per active-set pass instead
  // of a triangular-solve pair per row and the dense Schur matrix.
  bool fold = false;
};

struct ImplicitForceSolverOptions {
  // Bodies with more distinct soft neighbours than this are border bodies
  // (solved densely); a chain segment has 2, a grid piece 4.
  int border_degree = 4;
};

struct ImplicitStepSolution {
  bool ok = false;
  std::string message;               // why not, when !ok
  std::vector<SolverVector6> u;      // u(n+1) per body (kinematic: u0)
  std::vector<RowVector> lambda;     // per soft coupling, row forces
  std::vector<double> lambda_hard;   // per hard row
  int bandwidth = 0;                 // in bodies, of the band part
  int border_bodies = 0;
  int box_iterations = 0;            // active-set passes of the hard bounded rows (all passes)
  int fold_passes = 0;               // active-set passes of the folded rows (factorisations)
};

// min 1/2 x^T S x - r^T x subject to lo <= x <= hi, S symmetric positive
// definite (n small). Exact active-set iteration; returns false when it does
// not settle within max_iterations (x is then the last iterate clamped to
// the box). @throws std::invalid_argument for an initial_state whose size
// is not n.
// On success, optionally: each row's final state (0 free, -1 at lo, +1 at
// hi) and the factorisation of S over the free rows (ascending order).
// initial_state (optional, n entries of 0 / -1 / +1; rows whose bound is
// infinite start free whatever it says) is the first pass's guess of the
// states, e.g. the last time step's: the solution is unique (S positive
// definite), so the guess changes only the number of passes, and where it
// is right the first pass is the last.
struct BoxQpActiveSet {
  std::vector<int> state;
  Eigen::LDLT<Eigen::MatrixXd> free_factor;
};
bool SolveBoxQp(const Eigen::MatrixXd& S, const Eigen::VectorXd& r, const Eigen::VectorXd& lo,
                const Eigen::VectorXd& hi, Eigen::VectorXd* x, int* iterations,
                int max_iterations = 50, BoxQpActiveSet* active_set = nullptr,
                const std::vector<int>* initial_state = nullptr);

// The passes ImplicitForceSolver::Solve allows the box program of `rows`
// bounded hard rows: 50 per row, at least 50.
int MaxBoxPasses(int rows);

class ImplicitForceSolver {
 public:
  explicit ImplicitForceSolver(ImplicitForceSolverOptions options = {});

  // One step of length h (s). The hard bounded rows' box program (SolveBoxQp)
  // gets 50 passes per row, at least 50; a program that does not settle
  // within them fails the step ("the bounded hard rows did not settle").
  // Throws std::invalid_argument on malformed
  // input (h <= 0, index out of range, wrong row sizes, non-positive mass, a
  // hard row with cfm < 0 or bounds not lo <= 0 <= hi, a folded row without
  // cfm > 0); a matrix that is not positive definite is a status, not an
  // exception.
  //
  // Folded rows (HardRow::fold). Inside its bounds a row with cfm > 0 is
  // J u = rhs - cfm lambda, i.e. lambda = (rhs - J u) / cfm: a one-row soft
  // coupling with A = 1 / cfm and f0 = rhs / cfm; at a bound its lambda is
  // known and only adds h J^T lambda to the right-hand side. So each folded
  // row's state (inside, at lo, at hi) is guessed (the last solve's, for
  // the same rows on the same bodies, else inside), H is factored with the
  // rows inside folded in, the other hard rows are solved as above, and
  // the states are checked against the box program's conditions (a row
  // inside must have lo <= lambda <= hi; at lo, g = J u + cfm lo - rhs >= 0;
  // at hi, g <= 0); every row that fails them switches (after 10 passes
  // only the first, Murty's rule) and the step is solved again, at most
  // 50 + 2 x (folded rows) passes ("did not settle" otherwise). The answer is the box program's
  // over all rows (unique: S is positive definite), to rounding. Cost: a
  // factorisation of H per pass (one in most steps: the states rarely
  // change between steps) instead of a forward solve per row over the
  // rest of the band and the rows' dense Schur matrix.
  ImplicitStepSolution Solve(double h, const std::vector<SolverBody>& bodies,
                             const std::vector<SoftCoupling>& couplings,
                             const std::vector<HardRow>& hard_rows);

  // The last successful Solve's tangent (forward sensitivities, docs/
  // integration.md): with that solve's matrix H and its hard rows' active
  // set held fixed, solves for each of `columns` right-hand sides
  //     H du = db + h J_h^T dlambda,
  //     J_h du = drhs - cfm dlambda      (rows strictly inside their bounds),
  //     dlambda = dlambda_bound          (rows at a bound),
  // where db is the change of M u(n) + h (f + sum_c J_c^T f0_c) per body
  // (6 x columns; rows of kinematic bodies ignored) and drhs, dlambda_bound
  // are per hard row of that Solve (hard_rows.size() x columns). Terms of
  // kinematic bodies' velocity changes belong in db and drhs (the caller's).
  // Fills du per body (6 x columns, zero for kinematic bodies) and dlambda
  // per hard row; false (with *message) when there is no solve to linearise.
  bool SolveTangent(const std::vector<Eigen::MatrixXd>& db, const Eigen::MatrixXd& drhs,
                    const Eigen::MatrixXd& dlambda_bound, std::vector<Eigen::MatrixXd>* du,
                    Eigen::MatrixXd* dlambda, std::string* message) const;

  // Wrench [force; torque] on each body from the soft couplings of a
  // solution (N, N*m, world).
  static std::vector<SolverVector6> SoftWrenches(const std::vector<SolverBody>& bodies,
                                                 const std::vector<SoftCoupling>& couplings,
                                                 const ImplicitStepSolution& solution);

 private:
  ImplicitForceSolverOptions options_;
  // Work storage reused between steps.
  std::vector<int> slot_;     // body -> position in the band, or -(border index) - 1
  std::vector<double> band_;  // lower band of the band part, row-major (n x (p + 1))
  Eigen::MatrixXd border_coupling_;  // B: band dofs x border dofs
  Eigen::MatrixXd border_block_;     // C: border x border
  Eigen::MatrixXd x_;                // L_A^-1 B
  Eigen::LLT<Eigen::MatrixXd> schur_;
  int n_band_ = 0, half_band_ = 0, n_border_ = 0;
  // The last solve, for SolveTangent: L^-1 J_h^T of the hard rows acting on
  // dynamic bodies (`active_`, indices into that solve's hard rows), their
  // Schur matrix h W^T W + diag(cfm), each one's state at the solution (0
  // inside its bounds, -1 / +1 at lo / hi), the body count and the step.
  bool tangent_ready_ = false;
  Eigen::MatrixXd w_;
  Eigen::MatrixXd s_;
  std::vector<int> active_;
  BoxQpActiveSet active_set_;  // of the rows in active_
  // The bounded rows' states at the last solve, with each active row's
  // bodies: the next solve's first guess when its active rows act on the
  // same bodies in the same order (the same contacts, so the same rows).
  std::vector<int> warm_state_;
  std::vector<std::pair<int, int>> warm_bodies_;
  std::vector<char> kinematic_;
  int num_hard_rows_ = 0;
  double h_ = 0.0;
  // The folded rows of the last solve (indices into its hard rows, the rows
  // themselves, their final states), for SolveTangent; the states are the
  // next solve's guess where its folded rows act on the same bodies.
  std::vector<int> folded_;
  std::vector<HardRow> folded_rows_;
  std::vector<int> fold_state_;
  std::vector<std::pair<int, int>> fold_warm_bodies_;
  // H and b before the folded rows (restored for each pass).
  std::vector<double> base_band_;
  Eigen::MatrixXd base_border_coupling_, base_border_block_;

  // The hard rows in active_ (not folded, acting on a dynamic body) solved
  // on the factored H: lambda into sol->lambda_hard, u_all <- w + h W lambda
  // (w = L^-1 b on entry). False with sol->message when they do not settle.
  bool SolveHardRows(double h, const std::vector<SolverBody>& bodies,
                     const std::vector<HardRow>& hard_rows, Eigen::VectorXd* u_all,
                     ImplicitStepSolution* sol);

  bool Factorize(std::string* message);
  // With H = L L^T (band and border): r <- L^-1 r, skipping the band
  // entries before first_nonzero (zero in r), and r <- L^-T r.
  void ForwardInPlace(Eigen::Ref<Eigen::VectorXd> r, int first_nonzero = 0) const;
  void BackwardInPlace(Eigen::Ref<Eigen::VectorXd> r) const;
  // The same for several right-hand sides at once (the rows of R, each a
  // contiguous row of the columns).
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  void ForwardInPlace(RowMajorMatrix* R) const;
  void BackwardInPlace(RowMajorMatrix* R) const;
  // The hard rows' W <- L^-1 W (band and border), column k zero above its
  // dof first[k]. The band's substitution runs along rows, over the columns
  // already non-zero there (independent, so vectorised), and gives every
  // column bit for bit what ForwardInPlace(W.col(k), first[k]) gives it:
  // the same products subtracted in the same order, plus products with
  // exact zeros.
  void ForwardColumnsInPlace(Eigen::MatrixXd* W, const std::vector<int>& first);
  RowMajorMatrix w_rows_, x_rows_;   // ForwardColumnsInPlace's and Factorize's work
  std::vector<int> w_order_, w_live_;
  void AddBlock(int slot_a, int slot_b, const Eigen::Matrix<double, 6, 6>& block);
  // A coupling's cross term h J_a^T A J_b between two dynamic bodies: at
  // (a, b) and mirrored, or, for a coupling of a body with itself, its
  // symmetric part on the diagonal.
  void AddCrossBlock(int body_a, int body_b, const Eigen::Matrix<double, 6, 6>& cross);
  int DofOf(int body) const;  // first dof of a dynamic body in the solve vector
};

}  // namespace tessera
