#include "calibrate/bound_active_set.h"

#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

namespace tessera {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Sums of a few products of O(1) numbers.
constexpr double kRoundOff = 1e-12;

// A linear problem r(u) = r0 + J (u - u0) with five unknowns in the box
// [0, 1]^5 at u0 = (0, 0, 1, 0.5, 1): unknown 0 at its lower bound with
// g_0 = (J^T r0)_0 > 0 (descent pushes it below the box), 1 at its lower
// bound with g_1 < 0 (descent moves it inwards), 2 at its upper bound with
// g_2 < 0 (descent pushes it above), 3 inside, 4 at its upper bound with
// g_4 > 0 (inwards). Columns of J: unit vectors, so g_k = r0 . J_k.
struct BoxProblem {
  RowMajor J = RowMajor::Zero(6, 5);
  Eigen::VectorXd r0 = Eigen::VectorXd(6);
  std::vector<double> u0 = {0.0, 0.0, 1.0, 0.5, 1.0};
  std::vector<double> lower = std::vector<double>(5, 0.0), upper = std::vector<double>(5, 1.0);
  BoxProblem() {
    J << 1.0, 0.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 0.0, 1.0,
         0.5, 0.0, 0.0, 0.5, 0.0;
    // g = J^T r0 = (0.3 + 0.5 * 0.2, -0.4, -0.2, 0.1 + 0.5 * 0.2, 0.25).
    r0 << 0.3, -0.4, -0.2, 0.1, 0.25, 0.2;
  }
  double Cost(const Eigen::VectorXd& u) const {
    const Eigen::VectorXd r = r0 + J * (u - Eigen::Map<const Eigen::VectorXd>(u0.data(), 5));
    return 0.5 * r.squaredNorm();
  }
};

// The Levenberg-Marquardt step (J^T J + mu diag(J^T J, at least 1e-6)) d = -J^T r,
// Ceres's regularisation.
Eigen::VectorXd LmStep(const RowMajor& J, const Eigen::VectorXd& r, double mu) {
  Eigen::MatrixXd A = J.transpose() * J;
  for (int k = 0; k < A.rows(); ++k) A(k, k) += mu * std::max(A(k, k), 1e-6);
  return A.ldlt().solve(-(J.transpose() * r));
}

TEST(BoundActiveSetTest, FreezesTheColumnsWhoseDescentLeavesTheBox) {
  BoxProblem p;
  RowMajor j = p.J;
  EXPECT_EQ(FreezeBoundActiveColumns(p.u0.data(), p.lower, p.upper, p.r0.data(), 6, 5, j.data()), 2);
  // Columns 0 (at lower, g > 0) and 2 (at upper, g < 0) are zero, exactly;
  // the others are untouched.
  for (int k = 0; k < 5; ++k) {
    const bool frozen = k == 0 || k == 2;
    EXPECT_EQ(j.col(k), frozen ? Eigen::VectorXd::Zero(6) : Eigen::VectorXd(p.J.col(k))) << "column " << k;
  }
}

TEST(BoundActiveSetTest, TheStepOnTheFrozenJacobianKeepsItsModelsDecrease) {
  // On the frozen J the LM step leaves unknowns 0 and 2 where they are
  // (d_k = 0: row k of the system is mu 1e-6 d_k = 0), moves the others
  // inside the box, and since r is linear the cost falls by exactly the
  // model's -(J d)^T (r0 + J d / 2): the step's quality ratio is 1. On the
  // unfrozen J the step pushes 0 and 2 out of the box; projected back, the
  // cost falls by less than its model says (ratio below 1), which is what
  // shrinks a trust region along a bound.
  BoxProblem p;
  const Eigen::Map<const Eigen::VectorXd> u0(p.u0.data(), 5);
  const Eigen::Map<const Eigen::VectorXd> lo(p.lower.data(), 5), hi(p.upper.data(), 5);
  const double mu = 1.0;  // steps of order g / 2: inside the box for the free unknowns
  auto ratio = [&](const RowMajor& J) {
    const Eigen::VectorXd d = LmStep(J, p.r0, mu);
    const Eigen::VectorXd Jd = J * d;
    const double model = -Jd.dot(p.r0 + 0.5 * Jd);
    const Eigen::VectorXd u = (u0 + d).cwiseMax(lo).cwiseMin(hi);
    return std::make_pair(d, (p.Cost(u0) - p.Cost(u)) / model);
  };
  RowMajor frozen = p.J;
  ASSERT_EQ(FreezeBoundActiveColumns(p.u0.data(), p.lower, p.upper, p.r0.data(), 6, 5, frozen.data()), 2);
  const auto [d_frozen, ratio_frozen] = ratio(frozen);
  EXPECT_EQ(d_frozen(0), 0.0);
  EXPECT_EQ(d_frozen(2), 0.0);
  EXPECT_GT(d_frozen(1), 0.0);  // inwards from its lower bound
  EXPECT_LT(d_frozen(4), 0.0);  // inwards from its upper bound
  EXPECT_NEAR(ratio_frozen, 1.0, kRoundOff);
  const auto [d_full, ratio_full] = ratio(p.J);
  EXPECT_LT(d_full(0), 0.0);  // through its lower bound
  EXPECT_GT(d_full(2), 0.0);  // through its upper bound
  EXPECT_LT(ratio_full, 0.9);
}

TEST(BoundActiveSetTest, InsideTheBoxOrWithAnInwardGradientNothingIsFrozen) {
  BoxProblem p;
  // Every unknown inside, then every one at a bound its descent leaves.
  std::vector<double> inside = {0.5, 0.5, 0.5, 0.5, 0.5};
  RowMajor j = p.J;
  EXPECT_EQ(FreezeBoundActiveColumns(inside.data(), p.lower, p.upper, p.r0.data(), 6, 5, j.data()), 0);
  EXPECT_EQ(j, p.J);
  // g_k = 0 at a bound: the projected gradient is zero either way; kept.
  Eigen::VectorXd r = Eigen::VectorXd::Zero(6);
  EXPECT_EQ(FreezeBoundActiveColumns(p.u0.data(), p.lower, p.upper, r.data(), 6, 5, j.data()), 0);
  EXPECT_THROW(FreezeBoundActiveColumns(p.u0.data(), {0.0}, p.upper, p.r0.data(), 6, 5, j.data()),
               std::invalid_argument);
}

TEST(BoundActiveSetTest, EachPassesFirstJacobianIsLeftAsItIs) {
  // BoundActiveSet: off, nothing frozen; on, every Jacobian of a pass but
  // its first (the one Ceres takes its Jacobi scaling from), again after
  // each BeginPass; the count adds up over the passes.
  BoxProblem p;
  BoundActiveSet set(p.lower, p.upper);
  auto apply = [&](RowMajor* j) { return set.Apply(p.u0.data(), p.r0.data(), 6, 5, j->data()); };
  RowMajor j = p.J;
  EXPECT_EQ(apply(&j), 0);  // before any pass: off
  set.BeginPass(false);
  EXPECT_EQ(apply(&j), 0);
  EXPECT_EQ(apply(&j), 0);
  EXPECT_EQ(j, p.J);
  for (int pass = 0; pass < 2; ++pass) {
    set.BeginPass(true);
    j = p.J;
    EXPECT_EQ(apply(&j), 0) << "pass " << pass;  // the pass's first
    EXPECT_EQ(j, p.J);
    EXPECT_EQ(apply(&j), 2) << "pass " << pass;
    EXPECT_EQ(j.col(0), Eigen::VectorXd::Zero(6));
    j = p.J;
    EXPECT_EQ(apply(&j), 2) << "pass " << pass;
  }
  EXPECT_EQ(set.frozen_columns(), 8);
}

}  // namespace
}  // namespace tessera
