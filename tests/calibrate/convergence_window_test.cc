#include "calibrate/convergence_window.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

namespace tessera {
namespace {

// Lowest accepted costs of a pass that has slowed down: over the last three
// accepted steps (9 -> 8.9975) it gained 0.0025.
const std::vector<double> kSlowing = {10.0, 9.0, 8.999, 8.998, 8.9975};

TEST(ConvergenceWindowTest, NotConvergedBeforeTheWindowIsFull) {
  // w = 3 needs L_0 .. L_3: four entries.
  const ConvergenceWindow rule{3, 0.5, 0.0, 100};
  EXPECT_FALSE(CheckConvergenceWindow({10.0, 10.0, 10.0}, rule).converged);
  EXPECT_TRUE(CheckConvergenceWindow({10.0, 10.0, 10.0, 10.0}, rule).converged);
}

TEST(ConvergenceWindowTest, RelativeToleranceAlone) {
  // Gain 9 - 8.9975 = 0.0025 against tau L_{k-3} = 1e-4 x 9 = 9e-4: not
  // converged; with tau = 3e-4 the allowance is 2.7e-3 > 0.0025.
  const ConvergenceWindow strict{3, 1e-4, 0.0, 1000};
  const WindowVerdict a = CheckConvergenceWindow(kSlowing, strict);
  EXPECT_FALSE(a.converged);
  EXPECT_NEAR(a.gain, 0.0025, 1e-12);
  EXPECT_NEAR(a.allowed, 9e-4, 1e-15);
  const ConvergenceWindow loose{3, 3e-4, 0.0, 1000};
  const WindowVerdict b = CheckConvergenceWindow(kSlowing, loose);
  EXPECT_TRUE(b.converged);
  EXPECT_NE(b.message.find("8.9975"), std::string::npos) << b.message;
}

TEST(ConvergenceWindowTest, ResidualVariances) {
  // s^2 = 2 x 8.9975 / dof. dof = 1000: s^2 = 0.017995, kappa = 1 allows
  // 0.017995 > 0.0025: converged. dof = 10000: s^2 = 0.0017995 < 0.0025,
  // and the relative tolerance's 9e-4 is smaller still: not converged; with
  // kappa = 2 the allowance is 0.003599 > 0.0025.
  const WindowVerdict a = CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 1000});
  EXPECT_TRUE(a.converged);
  EXPECT_NEAR(a.allowed, 2.0 * 8.9975 / 1000.0, 1e-15);
  EXPECT_NE(a.message.find("s^2"), std::string::npos) << a.message;
  EXPECT_FALSE(CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 10000}).converged);
  EXPECT_TRUE(CheckConvergenceWindow(kSlowing, {3, 1e-4, 2.0, 10000}).converged);
}

TEST(ConvergenceWindowTest, EffectiveVariancesScaleWithTheAutocorrelationFactor) {
  // dof = 10000 left the pass unconverged above (s^2 = 0.0017995 < gain
  // 0.0025). Residuals correlated with rho = 2 count half as many
  // independent samples: one effective variance is rho s^2 = 0.003599 >
  // 0.0025, converged; rho = 1.3 gives 0.00233935 < 0.0025, not.
  ConvergenceWindow rule{3, 1e-4, 1.0, 10000};
  rule.inflation = 2.0;
  const WindowVerdict a = CheckConvergenceWindow(kSlowing, rule);
  EXPECT_TRUE(a.converged);
  EXPECT_NEAR(a.allowed, 2.0 * 2.0 * 8.9975 / 10000.0, 1e-15);
  EXPECT_NE(a.message.find("rho s^2"), std::string::npos) << a.message;
  EXPECT_NE(a.message.find("rho 2"), std::string::npos) << a.message;
  rule.inflation = 1.3;
  EXPECT_FALSE(CheckConvergenceWindow(kSlowing, rule).converged);
  // The relative tolerance is not scaled: kappa = 0 leaves tau L_{k-3}.
  rule.variances = 0.0;
  rule.inflation = 10.0;
  EXPECT_NEAR(CheckConvergenceWindow(kSlowing, rule).allowed, 9e-4, 1e-15);
}

TEST(ConvergenceWindowTest, AWindowOfOneComparesConsecutiveSteps) {
  // w = 1: L_3 - L_4 = 0.0005 <= 1e-4 x 8.998 = 8.998e-4.
  EXPECT_TRUE(CheckConvergenceWindow(kSlowing, {1, 1e-4, 0.0, 1000}).converged);
  // A cost that is still falling fast: 10 -> 9 gains 1 > 1e-4 x 10.
  EXPECT_FALSE(CheckConvergenceWindow({10.0, 9.0}, {1, 1e-4, 0.0, 1000}).converged);
}

TEST(ConvergenceWindowTest, RejectsBadRules) {
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {0, 1e-4, 1.0, 10}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, -1.0, 1.0, 10}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, 1e-4, -1.0, 10}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 0}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 10, 0.5}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 10, NAN}), std::invalid_argument);
  EXPECT_THROW(CheckConvergenceWindow(kSlowing, {3, 1e-4, 1.0, 10, INFINITY}), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
