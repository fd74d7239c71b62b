#include "calibrate/linearity_check.h"

#include <atomic>
#include <cmath>
#include <functional>
#include <stdexcept>

#include <gtest/gtest.h>

namespace tessera {
namespace {

// Round-off of sums of a few products of O(1) numbers.
constexpr double kTolerance = 1e-12;

// Residuals r_k(u) = sum_j A_kj (u_j - c_j) + B_k (u_0 - c_0)^2 over m = 3
// residuals and n = 2 unknowns; at u = c their Jacobian is A exactly.
struct Model {
  double A[3][2] = {{1.0, 0.5}, {-2.0, 1.0}, {0.5, 3.0}};
  double B[3] = {0.0, 0.0, 0.0};
  double c[2] = {0.2, -0.1};
  bool Residuals(const std::vector<double>& u, double* r) const {
    for (int k = 0; k < 3; ++k)
      r[k] = A[k][0] * (u[0] - c[0]) + A[k][1] * (u[1] - c[1]) + B[k] * (u[0] - c[0]) * (u[0] - c[0]);
    return true;
  }
  std::vector<double> Jacobian() const {  // row-major 3 x 2
    return {A[0][0], A[0][1], A[1][0], A[1][1], A[2][0], A[2][1]};
  }
};

const std::vector<double> kLower = {-10.0, -10.0}, kUpper = {10.0, 10.0};

// The optimum u* = c and its residuals r* (zero).
struct Optimum {
  std::vector<double> u, r;
  explicit Optimum(const Model& model) : u{model.c[0], model.c[1]}, r(3) { model.Residuals(u, r.data()); }
};
const std::vector<double> kSigma = {0.3, 0.05};

using Residuals = std::function<bool(const std::vector<double>&, double*)>;

// CheckLinearity at the model's optimum with its exact Jacobian; `residuals`
// defaults to the model's own.
LinearityRatios CheckAtOptimum(const Model& model, const std::vector<bool>& checked,
                               const std::vector<double>& upper = kUpper, Residuals residuals = nullptr) {
  const Optimum optimum(model);
  if (!residuals) residuals = [&](const std::vector<double>& v, double* out) { return model.Residuals(v, out); };
  return CheckLinearity(residuals, optimum.r, model.Jacobian(), optimum.u, kLower, upper, kSigma, checked, 2);
}

TEST(LinearityCheckTest, LinearResidualsGiveOneAtBothEnds) {
  // r = A (u - c): r(end) - r* = delta A e_i = delta J e_i exactly.
  const LinearityRatios q = CheckAtOptimum(Model(), {true, true});
  EXPECT_EQ(q.evaluations, 4);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(q.low[i], 1.0, kTolerance) << i;
    EXPECT_NEAR(q.high[i], 1.0, kTolerance) << i;
  }
}

TEST(LinearityCheckTest, AQuadraticTermGivesTheClosedFormRatio) {
  // With B != 0, moving u_0 by delta changes r_k by A_k0 delta + B_k delta^2,
  // so q = sum_k (A_k0 + B_k delta)^2 / sum_k A_k0^2 at delta = +-1.96 sigma_0;
  // u_1 enters linearly: q = 1.
  Model model;
  model.B[0] = 2.0;
  model.B[1] = -1.0;
  model.B[2] = 1.0;
  const LinearityRatios q = CheckAtOptimum(model, {true, true});
  auto expected = [&](double delta) {
    double num = 0.0, den = 0.0;
    for (int k = 0; k < 3; ++k) {
      num += (model.A[k][0] + model.B[k] * delta) * (model.A[k][0] + model.B[k] * delta);
      den += model.A[k][0] * model.A[k][0];
    }
    return num / den;
  };
  const double delta = 1.96 * kSigma[0];
  EXPECT_NEAR(q.low[0], expected(-delta), kTolerance);
  EXPECT_NEAR(q.high[0], expected(delta), kTolerance);
  // The two ends differ: the curves bend one way (here 0.39 and 2.40).
  EXPECT_LT(q.low[0], 0.5);
  EXPECT_GT(q.high[0], 2.0);
  EXPECT_NEAR(q.low[1], 1.0, kTolerance);
  EXPECT_NEAR(q.high[1], 1.0, kTolerance);
}

TEST(LinearityCheckTest, BoundsClipTheEndsAndUncheckedUnknownsAreSkipped) {
  // u_0 lies 0.4 below its upper bound: its high end is u_0 + 0.4, not
  // u_0 + 1.96 sigma_0 = u_0 + 0.588 (still q = 1 for linear residuals,
  // whatever delta). 0.1 below (under kMinEndFraction x 0.588 = 0.294) or
  // at the bound itself there is no high end (NAN).
  ASSERT_GT(0.4, kMinEndFraction * 1.96 * kSigma[0]);
  ASSERT_LT(0.1, kMinEndFraction * 1.96 * kSigma[0]);
  const Model model;
  const std::vector<double> u = Optimum(model).u;
  std::atomic<int> calls{0};
  double largest_step = 0.0;
  auto residuals = [&](const std::vector<double>& v, double* out) {
    ++calls;
    if (v[0] > u[0]) largest_step = v[0] - u[0];  // only one evaluation moves u_0 up
    return model.Residuals(v, out);
  };
  const std::vector<double> upper = {u[0] + 0.4, kUpper[1]};
  LinearityRatios q = CheckAtOptimum(model, {true, false}, upper, residuals);
  EXPECT_EQ(q.evaluations, 2);
  EXPECT_EQ(calls.load(), 2);
  EXPECT_NEAR(largest_step, 0.4, kTolerance);
  EXPECT_NEAR(q.high[0], 1.0, kTolerance);
  EXPECT_TRUE(std::isnan(q.low[1]));
  EXPECT_TRUE(std::isnan(q.high[1]));
  for (double room : {0.1, 0.0}) {
    const std::vector<double> near_bound = {u[0] + room, kUpper[1]};
    q = CheckAtOptimum(model, {true, false}, near_bound, residuals);
    EXPECT_EQ(q.evaluations, 1) << room;
    EXPECT_TRUE(std::isnan(q.high[0])) << room;
    EXPECT_NEAR(q.low[0], 1.0, kTolerance) << room;
  }
}

TEST(LinearityCheckTest, AFailedSimulationIsInfiniteAndBadSizesThrow) {
  const Model model;
  const Optimum optimum(model);
  const std::vector<double>& u = optimum.u;
  const LinearityRatios q = CheckAtOptimum(model, {true, false}, kUpper, [&](const std::vector<double>& v, double* out) {
    return v[0] < u[0] && model.Residuals(v, out);
  });
  EXPECT_NEAR(q.low[0], 1.0, kTolerance);
  EXPECT_TRUE(std::isinf(q.high[0]));
  EXPECT_THROW(CheckLinearity([](const std::vector<double>&, double*) { return true; }, optimum.r,
                              {1.0, 2.0}, u, kLower, kUpper, kSigma, {true, true}, 1),
               std::invalid_argument);
}

}  // namespace
}  // namespace tessera
