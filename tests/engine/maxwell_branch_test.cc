// The Maxwell branch (engine/maxwell_branch.h) against closed forms: the
// backward-Euler relaxation of a held deformation, (1 + h/tau)^-n exactly,
// its first-order convergence to exp(-t/tau), the step's spring
// k / (1 + h/tau), the discrete energy balance (work in = stored +
// dashpot dissipation + the scheme's own non-negative dissipation), and
// the validity checks.
#include "engine/maxwell_branch.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace tessera {
namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;

// A few flops per step over at most a few hundred steps: round-off only.
constexpr double kRoundOffTolerance = 1e-12;  // relative

MaxwellBranch ThetaBranch(double k, double tau) {
  MaxwellBranch b;
  b.stiffness(0) = k;
  b.relaxation_time = tau;
  return b;
}

TEST(MaxwellBranchTest, HeldDeformationRelaxesAsTheBackwardEulerPower) {
  // q held at q0 from a relaxed start (s = 0): s(n+1) = (s(n) + r q0)/(1 + r)
  // with r = h / tau, so q0 - s(n+1) = (q0 - s(n)) / (1 + r) and
  // f_b(n) = k q0 (1 + r)^-n.
  const double k = 200e3, tau = 0.5, h = 0.02, q0 = 1e-4;  // N/m, s, s, m
  const MaxwellBranch b = ThetaBranch(k, tau);
  Vector6 q = Vector6::Zero();
  q(0) = q0;
  Vector6 s = Vector6::Zero();
  for (int n = 1; n <= 100; ++n) {
    s = AdvanceMaxwellState(b, s, q, h);
    const double expected = k * q0 * std::pow(1.0 + h / tau, -n);
    EXPECT_NEAR(MaxwellForce(b, q, s)(0), expected, kRoundOffTolerance * k * q0) << "step " << n;
  }
}

// Relative error at t = tau of the held deformation's force against the
// continuous exp(-t / tau), with n = tau / h steps.
double RelaxationErrorAtTau(double h) {
  const double k = 1.0, tau = 1.0;
  const MaxwellBranch b = ThetaBranch(k, tau);
  Vector6 q = Vector6::Zero();
  q(0) = 1.0;
  Vector6 s = Vector6::Zero();
  const int n = static_cast<int>(std::lround(tau / h));
  for (int i = 0; i < n; ++i) s = AdvanceMaxwellState(b, s, q, h);
  return MaxwellForce(b, q, s)(0) / std::exp(-1.0) - 1.0;
}

TEST(MaxwellBranchTest, RelaxationConvergesToTheExponentialAtFirstOrder) {
  // (1 + h)^(-1/h) = exp(-ln(1 + h)/h) = exp(-1 + h/2 - ...): relative error
  // about h / 2 (0.0025 at h = 0.005), halving with h.
  const double e1 = RelaxationErrorAtTau(0.01), e2 = RelaxationErrorAtTau(0.005);
  EXPECT_NEAR(e1, 0.005, 0.0005);
  constexpr double kFirstOrderRatioTolerance = 0.05;  // the h^2 terms at h = 0.01
  EXPECT_NEAR(e1 / e2, 2.0, 2.0 * kFirstOrderRatioTolerance);
}

TEST(MaxwellBranchTest, StepTermsAreTheSpringOverTheStep) {
  // f_b(n+1) = k/(1+r) (q(n+1) - s(n)): the step's terms predict the force
  // AdvanceMaxwellState leaves, for any end deformation.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  MaxwellBranch b;
  b.stiffness << 3e5, 1e4, 2e4, 0.5, 0.0, 0.2;  // one axis without a branch
  b.relaxation_time = 0.7;
  for (int trial = 0; trial < 20; ++trial) {
    Vector6 q, s, dq;
    for (int i = 0; i < 6; ++i) {
      q(i) = u(rng);
      s(i) = u(rng);
      dq(i) = u(rng);
    }
    const double h = 0.01 + 0.1 * (trial % 5);
    const MaxwellBranchStepTerms t = MaxwellBranchStep(b, q, s, h);
    const Vector6 s_next = AdvanceMaxwellState(b, s, q + dq, h);
    const Vector6 predicted = t.force_at_start + t.stiffness.cwiseProduct(dq);
    const Vector6 actual = MaxwellForce(b, q + dq, s_next);
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(actual(i), predicted(i), kRoundOffTolerance * (b.stiffness(i) * 4e-3 + 1e-30))
          << "axis " << i;
      EXPECT_DOUBLE_EQ(t.stiffness(i), b.stiffness(i) / (1.0 + h / b.relaxation_time));
    }
    EXPECT_EQ(actual(4), 0.0);  // no branch on that axis: no force, ever
  }
}

TEST(MaxwellBranchTest, DiscreteEnergyBalanceDissipatesNeverGains) {
  // Per step, with d = q - s and f = k d(n+1):
  //     f dq = dE_b + f ds + k (dd)^2 / 2,
  // the work in equals the change of stored energy, plus the dashpot's work
  // f ds = h f^2 / c >= 0, plus the scheme's own dissipation k (dd)^2/2 >= 0
  // (backward Euler). Over a random path both stay >= 0 and the identity
  // holds to round-off.
  std::mt19937 rng(11);
  std::normal_distribution<double> step(0.0, 1e-5);
  const MaxwellBranch b = ThetaBranch(1e5, 0.3);
  const double h = 0.02;
  Vector6 q = Vector6::Zero(), s = Vector6::Zero();
  for (int n = 0; n < 500; ++n) {
    Vector6 q1 = q;
    q1(0) += step(rng);
    const Vector6 s1 = AdvanceMaxwellState(b, s, q1, h);
    const double f = MaxwellForce(b, q1, s1)(0);
    const double work = f * (q1(0) - q(0));
    const double dE = MaxwellEnergy(b, q1, s1) - MaxwellEnergy(b, q, s);
    const double dashpot = f * (s1(0) - s(0));
    const double dd = (q1(0) - s1(0)) - (q(0) - s(0));
    const double scheme = 0.5 * b.stiffness(0) * dd * dd;
    EXPECT_GE(dashpot, 0.0);
    EXPECT_NEAR(dashpot, h * f * f / (b.stiffness(0) * b.relaxation_time), 1e-9 * std::abs(dashpot) + 1e-30);
    EXPECT_NEAR(work, dE + dashpot + scheme, 1e-9 * (std::abs(work) + std::abs(dE)) + 1e-30);
    q = q1;
    s = s1;
  }
}

TEST(MaxwellBranchTest, InvalidBranchesAreRejectedWithTheField) {
  std::string error;
  MaxwellBranch b = ThetaBranch(1.0, 1.0);
  EXPECT_TRUE(b.IsValid(&error));
  b.stiffness(2) = -1.0;
  EXPECT_FALSE(b.IsValid(&error));
  EXPECT_NE(error.find("stiffness[2]"), std::string::npos) << error;
  b = ThetaBranch(NAN, 1.0);
  EXPECT_FALSE(b.IsValid(&error));
  for (double tau : {0.0, -1.0, double(INFINITY), double(NAN)}) {
    b = ThetaBranch(1.0, tau);
    EXPECT_FALSE(b.IsValid(&error)) << tau;
    EXPECT_NE(error.find("relaxation_time"), std::string::npos) << error;
  }
  EXPECT_TRUE(MaxwellBranch{}.empty());
  EXPECT_THROW(AdvanceMaxwellState(ThetaBranch(1, 1), Vector6::Zero(), Vector6::Zero(), 0.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace tessera
