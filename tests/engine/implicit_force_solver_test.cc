#include "engine/implicit_force_solver.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

namespace tessera {
namespace {

using Matrix6 = Eigen::Matrix<double, 6, 6>;

// Relative tolerance of the comparisons with a dense solve of the same
// equations: both are direct factorisations of matrices with condition
// numbers below ~1e6, so they agree to ~1e-10 relative.
constexpr double kDenseTolerance = 1e-9;

SolverBody Body(double mass, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  SolverBody b;
  b.mass = mass;
  Eigen::Matrix3d r = Eigen::Matrix3d::NullaryExpr([&]() { return u(rng); });
  b.inertia_W = mass * 1e-6 * (Eigen::Matrix3d::Identity() + 0.1 * r * r.transpose());
  b.u0 = SolverVector6::NullaryExpr([&]() { return 1e-3 * u(rng); });
  b.wrench = SolverVector6::NullaryExpr([&]() { return u(rng); });
  return b;
}

SoftCoupling Coupling(int a, int b, int rows, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  SoftCoupling c;
  c.body_a = a;
  c.body_b = b;
  c.J_a = RowJacobian::NullaryExpr(rows, 6, [&]() { return u(rng); });
  c.J_b = RowJacobian::NullaryExpr(rows, 6, [&]() { return u(rng); });
  const Eigen::MatrixXd r = Eigen::MatrixXd::NullaryExpr(rows, rows, [&]() { return u(rng); });
  c.A = 1e2 * (r * r.transpose() + 0.1 * Eigen::MatrixXd::Identity(rows, rows));
  c.f0 = RowVector::NullaryExpr(rows, [&]() { return u(rng); });
  return c;
}

// The same step by a dense KKT solve over all bodies: unknowns u (6 per
// dynamic body) and lambda_h; equations
//   (M + h sum J^T A J) u - h G^T lambda_h = M u0 + h (f + sum J^T f0'),
//   G u + cfm lambda_h = rhs'.
struct Dense {
  Eigen::VectorXd u;
  Eigen::VectorXd lambda_hard;
};

Dense DenseSolve(double h, const std::vector<SolverBody>& bodies,
                 const std::vector<SoftCoupling>& couplings, const std::vector<HardRow>& rows) {
  const int n = static_cast<int>(bodies.size());
  const int nh = static_cast<int>(rows.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(6 * n + nh, 6 * n + nh);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(6 * n + nh);
  auto J = [&](int body, const RowJacobian& j) {
    Eigen::MatrixXd full = Eigen::MatrixXd::Zero(j.rows(), 6 * n);
    if (body >= 0) full.middleCols(6 * body, 6) = j;
    return full;
  };
  for (int i = 0; i < n; ++i) {
    Matrix6 m = Matrix6::Zero();
    m.topLeftCorner<3, 3>().diagonal().setConstant(bodies[i].mass);
    m.bottomRightCorner<3, 3>() = bodies[i].inertia_W;
    if (bodies[i].kinematic) {
      K.block<6, 6>(6 * i, 6 * i).setIdentity();
      r.segment<6>(6 * i) = bodies[i].u0;
      continue;
    }
    K.block<6, 6>(6 * i, 6 * i) += m;
    r.segment<6>(6 * i) += m * bodies[i].u0 + h * bodies[i].wrench;
  }
  for (const SoftCoupling& c : couplings) {
    const Eigen::MatrixXd Jc = J(c.body_a, c.J_a) + J(c.body_b, c.J_b);
    Eigen::MatrixXd add = h * Jc.transpose() * c.A * Jc;
    Eigen::VectorXd radd = h * Jc.transpose() * Eigen::VectorXd(c.f0);
    for (int i = 0; i < n; ++i)
      if (bodies[i].kinematic) {
        add.middleRows(6 * i, 6).setZero();
        radd.segment<6>(6 * i).setZero();
      }
    K.topLeftCorner(6 * n, 6 * n) += add;
    r.head(6 * n) += radd;
  }
  for (int k = 0; k < nh; ++k) {
    Eigen::RowVectorXd g = Eigen::RowVectorXd::Zero(6 * n);
    if (rows[k].body_a >= 0) g.segment<6>(6 * rows[k].body_a) += rows[k].J_a.transpose();
    if (rows[k].body_b >= 0) g.segment<6>(6 * rows[k].body_b) += rows[k].J_b.transpose();
    Eigen::VectorXd gt = g.transpose();
    for (int i = 0; i < n; ++i)
      if (bodies[i].kinematic) gt.segment<6>(6 * i).setZero();
    K.block(0, 6 * n + k, 6 * n, 1) = -h * gt;
    K.block(6 * n + k, 0, 1, 6 * n) = g;
    K(6 * n + k, 6 * n + k) = rows[k].cfm;
    r(6 * n + k) = rows[k].rhs;
  }
  const Eigen::VectorXd x = K.fullPivLu().solve(r);
  return {x.head(6 * n), x.tail(nh)};
}

TEST(ImplicitForceSolver, OneBodyOnASpringDamperIsBackwardEuler) {
  // Body of mass m on a spring-damper row along x to the world:
  // lambda = f0 - a v1, m (v1 - v0) = h (f + lambda)
  // => v1 = (m v0 + h (f + f0)) / (m + h a).
  const double m = 2e-5, h = 0.01, a = 50.0, f0 = 0.3, f = -0.1, v0 = 1e-3;
  SolverBody body;
  body.mass = m;
  body.u0(0) = v0;
  body.wrench(0) = f;
  SoftCoupling c;
  c.body_a = 0;
  c.J_a = RowJacobian::Zero(1, 6);
  c.J_a(0, 0) = 1.0;
  c.A = RowMatrix::Constant(1, 1, a);
  c.f0 = RowVector::Constant(1, f0);
  ImplicitForceSolver solver;
  const ImplicitStepSolution s = solver.Solve(h, {body}, {c}, {});
  ASSERT_TRUE(s.ok) << s.message;
  const double v1 = (m * v0 + h * (f + f0)) / (m + h * a);
  EXPECT_NEAR(s.u[0](0), v1, 1e-15);
  EXPECT_NEAR(s.lambda[0](0), f0 - a * v1, 1e-12);
  EXPECT_EQ(s.u[0].tail<5>().norm(), 0.0);
}

// 10 chain bodies, one border body coupled to 7 of them, one kinematic
// body holding both chain ends by hard rows (a vise), world couplings.
struct ChainProblem {
  std::vector<SolverBody> bodies;
  std::vector<SoftCoupling> couplings;
  std::vector<HardRow> rows;
};

ChainProblem MakeChainProblem() {
  ChainProblem p;
  std::vector<SolverBody>& bodies = p.bodies;
  std::vector<SoftCoupling>& couplings = p.couplings;
  std::vector<HardRow>& rows = p.rows;
  std::mt19937_64 rng(7);
  for (int i = 0; i < 10; ++i) bodies.push_back(Body(1e-5, rng));
  bodies.push_back(Body(0.05, rng));  // border: index 10
  SolverBody vise = Body(1.0, rng);
  vise.kinematic = true;
  bodies.push_back(vise);  // index 11
  for (int i = 0; i + 1 < 10; ++i) couplings.push_back(Coupling(i, i + 1, 6, rng));
  couplings.push_back(Coupling(2, 4, 3, rng));  // bandwidth 2
  for (int i = 1; i < 8; ++i) couplings.push_back(Coupling(i, 10, 3, rng));
  couplings.push_back(Coupling(10, -1, 2, rng));
  couplings.push_back(Coupling(5, 11, 3, rng));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 3; ++k) {
    HardRow r;
    r.body_a = k == 2 ? 10 : 9 * k;
    r.body_b = k == 2 ? -1 : 11;
    r.J_a = SolverVector6::NullaryExpr([&]() { return u(rng); });
    r.J_b = SolverVector6::NullaryExpr([&]() { return u(rng); });
    r.rhs = 1e-3 * u(rng);
    r.cfm = k == 1 ? 1e-6 : 0.0;
    rows.push_back(r);
  }
  return p;
}

TEST(ImplicitForceSolver, ChainWithBorderKinematicBodyAndHardRowsMatchesDenseSolve) {
  const ChainProblem p = MakeChainProblem();
  const std::vector<SolverBody>& bodies = p.bodies;
  const std::vector<SoftCoupling>& couplings = p.couplings;
  const std::vector<HardRow>& rows = p.rows;
  const double h = 0.01;
  ImplicitForceSolver solver;
  const ImplicitStepSolution s = solver.Solve(h, bodies, couplings, rows);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(s.border_bodies, 1);
  EXPECT_EQ(s.bandwidth, 2);
  const Dense d = DenseSolve(h, bodies, couplings, rows);
  for (int i = 0; i < 12; ++i)
    EXPECT_LT((s.u[i] - d.u.segment<6>(6 * i)).norm(),
              kDenseTolerance * std::max(1e-3, d.u.segment<6>(6 * i).norm()))
        << "body " << i;
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(s.lambda_hard[k], d.lambda_hard(k),
                kDenseTolerance * std::max(1.0, std::abs(d.lambda_hard(k))));
  // Momentum balance of every dynamic body with the returned forces:
  // M (u1 - u0) = h (f + soft wrenches + J_h^T lambda_h).
  const std::vector<SolverVector6> w = ImplicitForceSolver::SoftWrenches(bodies, couplings, s);
  for (int i = 0; i < 11; ++i) {
    Matrix6 m = Matrix6::Zero();
    m.topLeftCorner<3, 3>().diagonal().setConstant(bodies[i].mass);
    m.bottomRightCorner<3, 3>() = bodies[i].inertia_W;
    SolverVector6 total = bodies[i].wrench + w[i];
    for (int k = 0; k < 3; ++k) {
      if (rows[k].body_a == i) total += rows[k].J_a * s.lambda_hard[k];
      if (rows[k].body_b == i) total += rows[k].J_b * s.lambda_hard[k];
    }
    const SolverVector6 residual = m * (s.u[i] - bodies[i].u0) - h * total;
    EXPECT_LT(residual.norm(), 1e-12 * std::max(1.0, h * total.norm())) << "body " << i;
  }
  // Hard rows hold: J u = rhs - cfm lambda.
  for (int k = 0; k < 3; ++k) {
    double ju = rows[k].J_a.dot(s.u[rows[k].body_a]);
    if (rows[k].body_b >= 0) ju += rows[k].J_b.dot(s.u[rows[k].body_b]);
    EXPECT_NEAR(ju, rows[k].rhs - rows[k].cfm * s.lambda_hard[k], 1e-12);
  }
}

TEST(ImplicitForceSolver, TangentIsTheSolveOfPerturbedInputsAtAFixedActiveSet) {
  // The chain problem plus a row on body 3 bounded tighter than the force it
  // would carry (at its bound). With the active set fixed the step is linear
  // in the wrenches, the rows' targets and the bounds, so the tangent must
  // equal (solve(x + eps dx) - solve(x)) / eps up to round-off: relative
  // 1e-12 / eps ~ 1e-6 on velocities of ~1e-3 m/s.
  ChainProblem p = MakeChainProblem();
  HardRow bounded;
  bounded.body_a = 3;
  bounded.J_a(0) = 1.0;
  bounded.lo = -1e-3;
  bounded.hi = 1e-3;
  p.rows.push_back(bounded);
  const int n = static_cast<int>(p.bodies.size()), nh = static_cast<int>(p.rows.size());
  const double h = 0.01, eps = 1e-6;
  constexpr double kTangentTolerance = 1e-5;  // relative to the column's largest entry
  ImplicitForceSolver solver;
  const ImplicitStepSolution s0 = solver.Solve(h, p.bodies, p.couplings, p.rows);
  ASSERT_TRUE(s0.ok) << s0.message;
  ASSERT_EQ(std::abs(s0.lambda_hard[nh - 1]), 1e-3) << "the bounded row is not at its bound";
  const double side = s0.lambda_hard[nh - 1] > 0.0 ? 1.0 : -1.0;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int columns = 2;
  std::vector<Eigen::MatrixXd> db(n, Eigen::MatrixXd::Zero(6, columns));
  std::vector<std::vector<SolverVector6>> dwrench(columns, std::vector<SolverVector6>(n));
  Eigen::MatrixXd drhs(nh, columns), dbound = Eigen::MatrixXd::Zero(nh, columns);
  for (int c = 0; c < columns; ++c) {
    for (int i = 0; i < n; ++i) {
      dwrench[c][i] = SolverVector6::NullaryExpr([&]() { return u(rng); });
      db[i].col(c) = h * dwrench[c][i];  // d(M u0 + h f) = h df
    }
    for (int k = 0; k < nh; ++k) drhs(k, c) = 1e-3 * u(rng);
    dbound(nh - 1, c) = 1e-3 * u(rng);  // the bound's change: lambda = side * bound
  }
  std::vector<Eigen::MatrixXd> du;
  Eigen::MatrixXd dlambda;
  std::string message;
  ASSERT_TRUE(solver.SolveTangent(db, drhs, side * dbound, &du, &dlambda, &message)) << message;
  for (int c = 0; c < columns; ++c) {
    ChainProblem q = p;
    for (int i = 0; i < n; ++i) q.bodies[i].wrench += eps * dwrench[c][i];
    for (int k = 0; k < nh; ++k) q.rows[k].rhs += eps * drhs(k, c);
    q.rows[nh - 1].hi += eps * dbound(nh - 1, c);
    q.rows[nh - 1].lo -= eps * dbound(nh - 1, c);
    ImplicitForceSolver other;
    const ImplicitStepSolution s1 = other.Solve(h, q.bodies, q.couplings, q.rows);
    ASSERT_TRUE(s1.ok) << s1.message;
    double scale = 0.0;
    for (int i = 0; i < n; ++i) scale = std::max(scale, du[i].col(c).cwiseAbs().maxCoeff());
    ASSERT_GT(scale, 0.0);
    for (int i = 0; i < n; ++i) {
      const SolverVector6 fd = (s1.u[i] - s0.u[i]) / eps;
      if (p.bodies[i].kinematic) {
        EXPECT_EQ(du[i].col(c).norm(), 0.0);
        continue;
      }
      EXPECT_LT((fd - du[i].col(c)).cwiseAbs().maxCoeff(), kTangentTolerance * scale)
          << "column " << c << " body " << i;
    }
    for (int k = 0; k < nh; ++k) {
      const double fd = (s1.lambda_hard[k] - s0.lambda_hard[k]) / eps;
      EXPECT_NEAR(dlambda(k, c), fd, kTangentTolerance * std::max(1.0, std::abs(fd))) << "row " << k;
    }
    EXPECT_NEAR(dlambda(nh - 1, c), side * dbound(nh - 1, c), 1e-15);
  }
  // Before any solve there is nothing to linearise: a status, not a throw.
  ImplicitForceSolver fresh;
  EXPECT_FALSE(fresh.SolveTangent(db, drhs, dbound, &du, &dlambda, &message));
}

TEST(ImplicitForceSolver, EqualAndOppositeRowsGiveActionEqualsReaction) {
  // A coupling with J_b = -J_a on the linear part (a spring between two
  // points at the centres of mass) gives body b the opposite force.
  std::mt19937_64 rng(3);
  std::vector<SolverBody> bodies = {Body(1e-5, rng), Body(2e-5, rng)};
  SoftCoupling c = Coupling(0, 1, 3, rng);
  c.J_a.setZero();
  c.J_a.leftCols<3>().setIdentity();
  c.J_b = -c.J_a;
  ImplicitForceSolver solver;
  const ImplicitStepSolution s = solver.Solve(0.01, bodies, {c}, {});
  ASSERT_TRUE(s.ok);
  const std::vector<SolverVector6> w = ImplicitForceSolver::SoftWrenches(bodies, {c}, s);
  EXPECT_LT((w[0] + w[1]).norm(), 1e-14 * w[0].norm());
  EXPECT_GT(w[0].norm(), 0.0);
  // The above holds for any lambda (w_b = J_b^T lambda = -w_a); the solve
  // itself: the coupling's forces cancel in the total linear momentum, so
  //     m_0 (v_0 - v0_0) + m_1 (v_1 - v0_1) = h (f_0 + f_1)
  // (f the external forces), whatever the coupling did; and the velocities
  // are the dense system's.
  Eigen::Vector3d dp = Eigen::Vector3d::Zero(), impulse = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2; ++i) {
    dp += bodies[i].mass * (s.u[i].head<3>() - bodies[i].u0.head<3>());
    impulse += 0.01 * bodies[i].wrench.head<3>();
  }
  // Rounding of the solve: the step matrix's entries span M ~ 1e-5 kg to
  // h (h K + C) ~ 1 (condition ~ 1e5), so ~1e-11 relative; measured below
  // 1e-13 of the impulse.
  constexpr double kMomentumTolerance = 1e-9;
  EXPECT_LT((dp - impulse).norm(), kMomentumTolerance * impulse.norm()) << dp.transpose() << " / " << impulse.transpose();
  EXPECT_GT((s.u[0] - bodies[0].u0).head<3>().norm(), 0.0);
  const Dense d = DenseSolve(0.01, bodies, {c}, {});
  for (int i = 0; i < 2; ++i)
    EXPECT_LT((s.u[i] - d.u.segment<6>(6 * i)).norm(), kDenseTolerance * std::max(1e-3, d.u.segment<6>(6 * i).norm()))
        << "body " << i;
}

TEST(ImplicitForceSolver, IndefiniteCouplingIsAStatusNotAnException) {
  std::mt19937_64 rng(5);
  std::vector<SolverBody> bodies = {Body(1e-5, rng)};
  SoftCoupling c;
  c.body_a = 0;
  c.J_a = RowJacobian::Zero(1, 6);
  c.J_a(0, 0) = 1.0;
  c.A = RowMatrix::Constant(1, 1, -1.0);  // h a = -0.01 >> m: H < 0
  c.f0 = RowVector::Zero(1);
  ImplicitForceSolver solver;
  const ImplicitStepSolution s = solver.Solve(0.01, bodies, {c}, {});
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("positive definite"), std::string::npos);
}

TEST(ImplicitForceSolver, MalformedInputThrows) {
  std::mt19937_64 rng(5);
  std::vector<SolverBody> bodies = {Body(1e-5, rng)};
  SoftCoupling c = Coupling(0, 3, 2, rng);
  ImplicitForceSolver solver;
  EXPECT_THROW(solver.Solve(0.01, bodies, {c}, {}), std::invalid_argument);
  c.body_b = -1;
  c.f0 = RowVector::Zero(3);
  EXPECT_THROW(solver.Solve(0.01, bodies, {c}, {}), std::invalid_argument);
  bodies[0].mass = 0.0;
  EXPECT_THROW(solver.Solve(0.01, bodies, {}, {}), std::invalid_argument);
}

// A random box QP of n rows: S = A A^T + 0.1 I (positive definite), r in
// [-2, 2], bounds +-[0.2, 1.2] except every unbounded_every-th row (free).
struct BoxQpCase {
  Eigen::MatrixXd S;
  Eigen::VectorXd r, lo, hi;
};
BoxQpCase RandomBoxQp(std::mt19937_64& rng, int n, int unbounded_every) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  BoxQpCase c;
  const Eigen::MatrixXd a = Eigen::MatrixXd::NullaryExpr(n, n, [&]() { return u(rng); });
  c.S = a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  c.r = Eigen::VectorXd::NullaryExpr(n, [&]() { return 2.0 * u(rng); });
  c.lo.resize(n);
  c.hi.resize(n);
  for (int i = 0; i < n; ++i) {
    const double b = 0.2 + std::abs(u(rng));
    c.lo(i) = i % unbounded_every == 0 ? -INFINITY : -b;
    c.hi(i) = i % unbounded_every == 0 ? INFINITY : b;
  }
  return c;
}

// Checks x against the KKT conditions of min 1/2 x^T S x - r^T x on
// lo <= x <= hi (S positive definite, so x is the unique minimiser iff they
// hold), with g = S x - r: g_i = 0 where lo_i < x_i < hi_i, g_i >= 0 where
// x_i = lo_i, g_i <= 0 where x_i = hi_i, each to tol. Returns the rows at a
// bound.
int ExpectKktPoint(const Eigen::MatrixXd& S, const Eigen::VectorXd& r, const Eigen::VectorXd& lo,
                   const Eigen::VectorXd& hi, const Eigen::VectorXd& x, double tol) {
  const Eigen::VectorXd g = S * x - r;
  int at_bounds = 0;
  for (int i = 0; i < static_cast<int>(x.size()); ++i) {
    EXPECT_GE(x(i), lo(i)) << "row " << i;
    EXPECT_LE(x(i), hi(i)) << "row " << i;
    if (x(i) == lo(i)) {
      EXPECT_GE(g(i), -tol) << "row " << i;
      ++at_bounds;
    } else if (x(i) == hi(i)) {
      EXPECT_LE(g(i), tol) << "row " << i;
      ++at_bounds;
    } else {
      EXPECT_NEAR(g(i), 0.0, tol) << "row " << i;
    }
  }
  return at_bounds;
}

TEST(SolveBoxQp, SatisfiesTheKktConditionsOfTheBoxedQuadraticProgram) {
  // For min 1/2 x^T S x - r^T x on lo <= x <= hi with S positive definite,
  // x is the (unique) minimiser iff, with g = S x - r: g_i = 0 where
  // lo_i < x_i < hi_i, g_i >= 0 where x_i = lo_i, g_i <= 0 where x_i = hi_i.
  constexpr double kKktTolerance = 1e-10;  // relative to |r|
  std::mt19937_64 rng(17);
  int at_bounds = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 2 + trial % 9;
    const BoxQpCase c = RandomBoxQp(rng, n, 3);  // some rows unbounded
    const Eigen::MatrixXd& S = c.S;
    const Eigen::VectorXd &r = c.r, &lo = c.lo, &hi = c.hi;
    Eigen::VectorXd x;
    int iterations = 0;
    ASSERT_TRUE(SolveBoxQp(S, r, lo, hi, &x, &iterations)) << "trial " << trial;
    SCOPED_TRACE("trial " + std::to_string(trial));
    at_bounds += ExpectKktPoint(S, r, lo, hi, x, kKktTolerance * std::max(1.0, r.norm()));
  }
  EXPECT_GT(at_bounds, 20);  // the bounds were active, the test is not vacuous
}

// An ill-conditioned program of the hard rows' size (40 rows, eigenvalues
// 1e-5 to 1e6 as a step's friction and vise rows reach, every row boxed):
// the block passes cycle and Murty's single pivots take hundreds of passes
// (818 here; 323-818 over seeds 1-10 of this construction), so a fixed 50
// fails it while 50 per row (the solver's MaxBoxPasses) settles it, and the
// answer meets the KKT conditions (the test above). The step matrix on the
// 14L twin's refits needed up to 1894 passes for 49 rows (session 35).
TEST(SolveBoxQp, AnIllConditionedProgramNeedsHundredsOfPassesAndSettles) {
  constexpr int n = 40;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = u(rng);
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(A).householderQ();
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d(i) = std::pow(10.0, -5.0 + 11.0 * i / (n - 1));
  Eigen::MatrixXd S = Q * d.asDiagonal() * Q.transpose();
  S = (0.5 * (S + S.transpose())).eval();
  Eigen::VectorXd r(n), lo(n), hi(n);
  for (int i = 0; i < n; ++i) {
    r(i) = 1e3 * u(rng);
    hi(i) = 0.5 + 0.5 * std::abs(u(rng));
    lo(i) = -hi(i);
  }
  Eigen::VectorXd x;
  int iterations = 0;
  EXPECT_FALSE(SolveBoxQp(S, r, lo, hi, &x, &iterations, 50));
  // The solver's limit: 50 per row, at least 50.
  EXPECT_EQ(MaxBoxPasses(0), 50);
  EXPECT_EQ(MaxBoxPasses(n), 2000);
  ASSERT_TRUE(SolveBoxQp(S, r, lo, hi, &x, &iterations, MaxBoxPasses(n)));
  EXPECT_GT(iterations, 50);
  EXPECT_GT(ExpectKktPoint(S, r, lo, hi, x, 1e-10 * r.norm()), 0);
}

TEST(SolveBoxQp, AnInitialStateGuessChangesOnlyThePasses) {
  // The minimiser is unique (S positive definite), so any guess of the
  // rows' states must end at the cold start's solution (to the KKT
  // tolerance: a different last free set factorises another submatrix);
  // guessing the solution's own states settles in one pass (the first
  // pass's free rows are then exactly the final ones), and a wrong guess
  // (every bounded row at its other bound) still settles.
  constexpr double kSameSolution = 1e-10;  // relative to |x|
  std::mt19937_64 rng(23);
  int cold_passes = 0, warm_passes = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 3 + trial % 10;
    const BoxQpCase c = RandomBoxQp(rng, n, 4);
    const Eigen::MatrixXd& S = c.S;
    const Eigen::VectorXd &r = c.r, &lo = c.lo, &hi = c.hi;
    Eigen::VectorXd x_cold, x_warm, x_wrong;
    int it_cold = 0, it_warm = 0, it_wrong = 0;
    BoxQpActiveSet cold;
    ASSERT_TRUE(SolveBoxQp(S, r, lo, hi, &x_cold, &it_cold, 50, &cold)) << "trial " << trial;
    ASSERT_TRUE(SolveBoxQp(S, r, lo, hi, &x_warm, &it_warm, 50, nullptr, &cold.state));
    EXPECT_EQ(it_warm, 1) << "trial " << trial;
    std::vector<int> wrong(n);
    for (int i = 0; i < n; ++i) wrong[i] = cold.state[i] > 0 ? -1 : 1;  // unbounded rows: ignored
    ASSERT_TRUE(SolveBoxQp(S, r, lo, hi, &x_wrong, &it_wrong, 50, nullptr, &wrong));
    const double tol = kSameSolution * std::max(1.0, x_cold.norm());
    EXPECT_LT((x_warm - x_cold).norm(), tol) << "trial " << trial;
    EXPECT_LT((x_wrong - x_cold).norm(), tol) << "trial " << trial;
    cold_passes += it_cold;
    warm_passes += it_warm;
  }
  EXPECT_LT(warm_passes, cold_passes);  // the cold starts needed passes: not vacuous
  Eigen::VectorXd x;
  int it = 0;
  const std::vector<int> short_guess(1, 0);
  EXPECT_THROW(SolveBoxQp(Eigen::MatrixXd::Identity(2, 2), Eigen::VectorXd::Ones(2), -Eigen::VectorXd::Ones(2),
                          Eigen::VectorXd::Ones(2), &x, &it, 50, nullptr, &short_guess),
               std::invalid_argument);
}

TEST(ImplicitForceSolver, BoundedRowSlidesAtItsBound) {
  // A body pushed by F along x, held by a rigid row along x bounded by
  // |lambda| <= b < F (friction at its limit): the row carries -b and the
  // body accelerates, m (v1 - v0) = h (F - b). Unbounded it would hold.
  const double m = 1e-5, h = 0.01, F = 0.3, b = 0.1;
  SolverBody body;
  body.mass = m;
  body.wrench(0) = F;
  HardRow row;
  row.body_a = 0;
  row.J_a(0) = 1.0;
  row.lo = -b;
  row.hi = b;
  ImplicitForceSolver solver;
  ImplicitStepSolution s = solver.Solve(h, {body}, {}, {row});
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_NEAR(s.lambda_hard[0], -b, 1e-15);
  EXPECT_NEAR(s.u[0](0), h * (F - b) / m, 1e-12);
  row.lo = -INFINITY;
  row.hi = INFINITY;
  s = solver.Solve(h, {body}, {}, {row});
  ASSERT_TRUE(s.ok);
  EXPECT_NEAR(s.lambda_hard[0], -F, 1e-12);
  EXPECT_NEAR(s.u[0](0), 0.0, 1e-12);
}

TEST(ImplicitForceSolver, TheNextStepStartsFromTheLastStepsRowStates) {
  // Two bounded rows on one body: x saturates (F_x > b), y holds (F_y < b).
  // The first solve starts with both free and needs a second pass; the
  // same step again starts from its states (same rows, same bodies) and
  // settles in one, with the same answer bit for bit (the same last free
  // set). Rows on other bodies start cold again.
  const double m = 1e-5, h = 0.01, b = 0.1;
  SolverBody body;
  body.mass = m;
  body.wrench(0) = 0.3;
  body.wrench(1) = 0.05;
  std::vector<HardRow> rows(2);
  for (int k = 0; k < 2; ++k) {
    rows[k].body_a = 0;
    rows[k].J_a(k) = 1.0;
    rows[k].lo = -b;
    rows[k].hi = b;
  }
  ImplicitForceSolver solver;
  const ImplicitStepSolution first = solver.Solve(h, {body}, {}, rows);
  ASSERT_TRUE(first.ok) << first.message;
  EXPECT_EQ(first.box_iterations, 2);
  EXPECT_EQ(first.lambda_hard[0], -b);
  EXPECT_NEAR(first.lambda_hard[1], -0.05, 1e-12);
  const ImplicitStepSolution again = solver.Solve(h, {body}, {}, rows);
  ASSERT_TRUE(again.ok);
  EXPECT_EQ(again.box_iterations, 1);
  EXPECT_EQ(again.lambda_hard, first.lambda_hard);
  EXPECT_EQ(again.u[0], first.u[0]);
  // The same rows on a second body (body 0 now without rows): cold again.
  for (HardRow& r : rows) r.body_a = 1;
  const ImplicitStepSolution other = solver.Solve(h, {SolverBody(body), body}, {}, rows);
  ASSERT_TRUE(other.ok);
  EXPECT_EQ(other.box_iterations, 2);
}

// The chain problem plus ten bounded rows with cfm > 0 (friction-like:
// chain bodies 1-7 against the border body, body 5 against the kinematic
// vise, bodies 0 and 9, not coupled otherwise, so a folded row widens the
// band, and body 4 with itself), every other one bounded at half the force
// it carries unbounded (so pushed to its bound) and the rest at twice it.
// fold: how they are solved.
ChainProblem MakeBoundedChainProblem(bool fold) {
  ChainProblem p = MakeChainProblem();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int first = static_cast<int>(p.rows.size());
  const int body_a[10] = {1, 2, 3, 4, 5, 6, 7, 5, 0, 4};
  const int body_b[10] = {10, 10, 10, 10, 10, 10, 10, 11, 9, 4};
  for (int k = 0; k < 10; ++k) {
    HardRow r;
    r.body_a = body_a[k];
    r.body_b = body_b[k];
    r.J_a = SolverVector6::NullaryExpr([&]() { return u(rng); });
    // Equal and opposite on the first half; independent on the rest.
    r.J_b = k < 5 ? SolverVector6(-r.J_a) : SolverVector6::NullaryExpr([&]() { return u(rng); });
    r.rhs = 1e-4 * u(rng);
    r.cfm = 1e-3 * (1.0 + 0.5 * u(rng));
    p.rows.push_back(r);
  }
  ImplicitForceSolver unbounded;
  const ImplicitStepSolution s = unbounded.Solve(0.01, p.bodies, p.couplings, p.rows);
  for (int k = 0; k < 10; ++k) {
    HardRow& r = p.rows[first + k];
    const double b = (k % 2 == 0 ? 0.5 : 2.0) * std::abs(s.lambda_hard[first + k]);
    r.lo = -b;
    r.hi = b;
    r.fold = fold;
  }
  return p;
}

// The bounded chain problem solved both ways, each by its own solver (kept
// for the tangents): a with the rows in the Schur system, b folded.
struct FoldComparison {
  explicit FoldComparison(double h)
      : hard(MakeBoundedChainProblem(false)),
        folded(MakeBoundedChainProblem(true)),
        sa(a.Solve(h, hard.bodies, hard.couplings, hard.rows)),
        sb(b.Solve(h, folded.bodies, folded.couplings, folded.rows)) {}
  ChainProblem hard, folded;
  ImplicitForceSolver a, b;
  ImplicitStepSolution sa, sb;
};

TEST(ImplicitForceSolver, FoldedRowsGiveTheBoxProgramsSolution) {
  // The same bounded rows solved in the hard rows' Schur system (the box
  // program, SolveBoxQp) and folded into H: one convex program with a
  // unique solution (S positive definite), so both answers agree to the
  // factorisations' rounding (kDenseTolerance), and the folded one meets
  // the program's conditions: inside its bounds a row holds J u = rhs -
  // cfm lambda; at lo, g = J u + cfm lambda - rhs >= 0; at hi, g <= 0.
  const double h = 0.01;
  FoldComparison c(h);
  const ChainProblem &hard = c.hard, &folded = c.folded;
  ImplicitForceSolver& b = c.b;
  const ImplicitStepSolution &sa = c.sa, &sb = c.sb;
  ASSERT_TRUE(sa.ok) << sa.message;
  ASSERT_TRUE(sb.ok) << sb.message;
  EXPECT_EQ(sa.fold_passes, 1);
  EXPECT_GT(sb.fold_passes, 1) << "every folded row starts inside its bounds";
  for (size_t i = 0; i < hard.bodies.size(); ++i)
    EXPECT_LT((sa.u[i] - sb.u[i]).norm(), kDenseTolerance * std::max(1e-3, sa.u[i].norm())) << "body " << i;
  int at_bound = 0, inside = 0;
  for (size_t k = 0; k < hard.rows.size(); ++k) {
    EXPECT_NEAR(sb.lambda_hard[k], sa.lambda_hard[k],
                kDenseTolerance * std::max(1.0, std::abs(sa.lambda_hard[k])))
        << "row " << k;
    const HardRow& r = folded.rows[k];
    if (!r.fold) continue;
    double ju = r.J_a.dot(sb.u[r.body_a]);
    if (r.body_b >= 0) ju += r.J_b.dot(sb.u[r.body_b]);
    const double lambda = sb.lambda_hard[k];
    const double g = ju + r.cfm * lambda - r.rhs;  // m/s
    ASSERT_GE(lambda, r.lo);
    ASSERT_LE(lambda, r.hi);
    if (lambda == r.lo) {
      EXPECT_GE(g, -1e-12);
      ++at_bound;
    } else if (lambda == r.hi) {
      EXPECT_LE(g, 1e-12);
      ++at_bound;
    } else {
      EXPECT_NEAR(g, 0.0, 1e-12);
      ++inside;
    }
  }
  EXPECT_GT(at_bound, 0);
  EXPECT_GT(inside, 0);
  // The same rows again start from the states just found: one pass, the
  // same answer bit for bit.
  const ImplicitStepSolution again = b.Solve(h, folded.bodies, folded.couplings, folded.rows);
  ASSERT_TRUE(again.ok);
  EXPECT_EQ(again.fold_passes, 1);
  EXPECT_EQ(again.lambda_hard, sb.lambda_hard);
  for (size_t i = 0; i < folded.bodies.size(); ++i) EXPECT_EQ(again.u[i], sb.u[i]);
}

TEST(ImplicitForceSolver, FoldedRowsTangentIsTheHardRowsTangent) {
  // At the same active set the tangent is the solve of one linear system
  // however the rows are arranged (folded into H or in the Schur system):
  // the two agree to rounding on random inputs' changes, and a row at its
  // bound follows its bound's change exactly.
  FoldComparison c(0.01);
  const ChainProblem &hard = c.hard, &folded = c.folded;
  ImplicitForceSolver &a = c.a, &b = c.b;
  const ImplicitStepSolution& sb = c.sb;
  ASSERT_TRUE(c.sa.ok && sb.ok);
  const int n = static_cast<int>(hard.bodies.size()), nh = static_cast<int>(hard.rows.size());
  const int columns = 3;
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::MatrixXd> db(n);
  for (int i = 0; i < n; ++i) db[i] = 1e-2 * Eigen::MatrixXd::NullaryExpr(6, columns, [&]() { return u(rng); });
  const Eigen::MatrixXd drhs = 1e-3 * Eigen::MatrixXd::NullaryExpr(nh, columns, [&]() { return u(rng); });
  const Eigen::MatrixXd dbound = 1e-3 * Eigen::MatrixXd::NullaryExpr(nh, columns, [&]() { return u(rng); });
  std::vector<Eigen::MatrixXd> dua, dub;
  Eigen::MatrixXd dla, dlb;
  std::string message;
  ASSERT_TRUE(a.SolveTangent(db, drhs, dbound, &dua, &dla, &message)) << message;
  ASSERT_TRUE(b.SolveTangent(db, drhs, dbound, &dub, &dlb, &message)) << message;
  for (int i = 0; i < n; ++i)
    EXPECT_LT((dua[i] - dub[i]).cwiseAbs().maxCoeff(),
              kDenseTolerance * std::max(1e-3, dua[i].cwiseAbs().maxCoeff()))
        << "body " << i;
  for (int k = 0; k < nh; ++k) {
    EXPECT_LT((dla.row(k) - dlb.row(k)).cwiseAbs().maxCoeff(),
              kDenseTolerance * std::max(1.0, dla.row(k).cwiseAbs().maxCoeff()))
        << "row " << k;
    const HardRow& r = folded.rows[k];
    if (r.fold && (sb.lambda_hard[k] == r.lo || sb.lambda_hard[k] == r.hi)) {
      EXPECT_EQ(dlb.row(k), dbound.row(k)) << "row " << k;
    }
  }
}

TEST(ImplicitForceSolver, AFoldedRowNeedsCompliance) {
  // lambda = (rhs - J u) / cfm needs cfm > 0.
  std::mt19937_64 rng(31);
  HardRow r;
  r.body_a = 0;
  r.J_a(0) = 1.0;
  r.lo = -1.0;
  r.hi = 1.0;
  r.fold = true;
  ImplicitForceSolver solver;
  EXPECT_THROW(solver.Solve(0.01, {Body(1e-5, rng)}, {}, {r}), std::invalid_argument);
  r.cfm = 1e-3;
  EXPECT_TRUE(solver.Solve(0.01, {Body(1e-5, rng)}, {}, {r}).ok);
}

}  // namespace
}  // namespace tessera
