// The 6-axis field element (engine/field_element.h) against closed forms:
// Eq. 3 (the parabolic circumferential toe) with the thesis's Fig. 15 example,
// continuity of value and slope where the toe meets the linear branch, the
// energy function as the antiderivative of the toe, the hysteresis loop of a
// sinusoidal cycle, and EvaluateFieldElement's tangent, gradient, damping and
// dissipation identities by central finite differences at seeded random
// states.
#include "engine/field_element.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/field_element_parameters.h"
#include "engine/units.h"

namespace tessera {
namespace {

using units::kPi;
using units::MmToM;

// Closed-form comparisons of a few flops: round-off only.
constexpr double kRoundOffTolerance = 1e-12;

// The thesis's Fig. 15 example: k = 5 N/mm, x_l = 1 mm (toe 4 mm wide,
// -2 mm .. +2 mm), DR = 0.05 s.
constexpr double kFig15Stiffness = 5.0e3;        // N/m  (5 N/mm)
constexpr double kFig15ToeHalfLength = 1.0e-3;   // m    (1 mm)
constexpr double kFig15DampingRatio = 0.05;      // s

// Eq. 3 written out independently of the implementation.
double Eq3Force(double k, double x, double xl) {
  const double ax = std::abs(x);
  if (ax <= 2.0 * xl) return k * x * ax / (4.0 * xl);
  return k * (x - std::copysign(xl, x));
}

FieldElementParameters Fig15Parameters() {
  FieldElementParameters p;
  p.k_theta = kFig15Stiffness;
  p.toe_half_length = kFig15ToeHalfLength;
  p.damping_ratio = kFig15DampingRatio;
  return p;
}

TEST(FieldElementToeTest, Fig15ExampleForces) {
  const double k = kFig15Stiffness, xl = kFig15ToeHalfLength;
  // Forces are O(10 N): allow round-off on that scale.
  constexpr double kForceTolerance = 1e-12;  // N
  // x = 1 mm (inside the toe): k x^2 / (4 x_l) = 5000 * 1e-6 / 4e-3 = 1.25 N.
  EXPECT_NEAR(k * ToeDisplacement(MmToM(1.0), xl), 1.25, kForceTolerance);
  // x = 2 mm (end of the toe): 5000 * 4e-6 / 4e-3 = 5 N.
  EXPECT_NEAR(k * ToeDisplacement(MmToM(2.0), xl), 5.0, kForceTolerance);
  // x = 3 mm (linear): k (x - x_l) = 5000 * 2e-3 = 10 N.
  EXPECT_NEAR(k * ToeDisplacement(MmToM(3.0), xl), 10.0, kForceTolerance);
  // Mirrored: x = -3 mm gives -10 N, x = -1 mm gives -1.25 N.
  EXPECT_NEAR(k * ToeDisplacement(MmToM(-3.0), xl), -10.0, kForceTolerance);
  EXPECT_NEAR(k * ToeDisplacement(MmToM(-1.0), xl), -1.25, kForceTolerance);
  EXPECT_EQ(ToeDisplacement(0.0, xl), 0.0);
}

TEST(FieldElementToeTest, MatchesEq3ClosedFormOnAGrid) {
  const double k = kFig15Stiffness, xl = kFig15ToeHalfLength;
  // x from -5 mm to +5 mm in 0.01 mm steps, covering both toes and both
  // linear branches; the force is odd in x.
  for (int i = -500; i <= 500; ++i) {
    const double x = MmToM(0.01 * i);
    const double f = k * ToeDisplacement(x, xl);
    EXPECT_NEAR(f, Eq3Force(k, x, xl), kRoundOffTolerance * (1.0 + std::abs(f))) << "x = " << x;
    EXPECT_NEAR(f, -k * ToeDisplacement(-x, xl), kRoundOffTolerance) << "x = " << x;
  }
}

TEST(FieldElementToeTest, ContinuousValueAndSlopeAtTheEndOfTheToe) {
  const double xl = kFig15ToeHalfLength;
  const double x_end = 2.0 * xl;
  // Approach from either side by delta. Left: g = (2xl - d)^2/(4xl)
  // = xl - d + d^2/(4xl); right: g = xl + d. Both tend to g(2xl) = xl, with
  // slope -> 1 from either side (left: 1 - d/(2xl); right: 1).
  constexpr double kRelativeStep = 1e-9;  // delta / x_l
  const double delta = kRelativeStep * xl;
  // |g(2xl +- d) - xl| <= d (slope <= 1), plus round-off on xl.
  const double value_tolerance = delta * (1.0 + 1e-6) + 1e-15 * xl;
  // Slope changes by at most d/(2xl) across the joint.
  const double slope_tolerance = kRelativeStep;
  for (const double sign : {1.0, -1.0}) {
    const double left = ToeDisplacement(sign * (x_end - delta), xl);
    const double right = ToeDisplacement(sign * (x_end + delta), xl);
    EXPECT_NEAR(ToeDisplacement(sign * x_end, xl), sign * xl, kRoundOffTolerance * xl);
    EXPECT_NEAR(left, sign * xl, value_tolerance);
    EXPECT_NEAR(right, sign * xl, value_tolerance);
    EXPECT_NEAR(ToeSlope(sign * (x_end - delta), xl), 1.0, slope_tolerance);
    EXPECT_NEAR(ToeSlope(sign * (x_end + delta), xl), 1.0, slope_tolerance);
    EXPECT_NEAR(ToeSlope(sign * x_end, xl), 1.0, kRoundOffTolerance);
    // One-sided difference quotients on each side also give slope 1: over a
    // step s = 1e-4 x_l the left quotient is 1 - s/(4 x_l) (the parabola's
    // curvature 1/(2 x_l)), the right one is exactly 1.
    const double s = 1e-4 * xl;
    const double left_quotient =
        (ToeDisplacement(sign * x_end, xl) - ToeDisplacement(sign * (x_end - s), xl)) / (sign * s);
    const double right_quotient =
        (ToeDisplacement(sign * (x_end + s), xl) - ToeDisplacement(sign * x_end, xl)) / (sign * s);
    constexpr double kQuotientTolerance = 1e-9;  // round-off / s ~ 1e-16 / 1e-4 relative
    EXPECT_NEAR(left_quotient, 1.0 - s / (4.0 * xl), kQuotientTolerance);
    EXPECT_NEAR(right_quotient, 1.0, kQuotientTolerance);
  }
  // The energy function is continuous there too: inside (2xl)^3/(12xl) =
  // 2xl^2/3, beyond (xl)^2/2 + xl^2/6 = 2xl^2/3.
  const double g_end = 2.0 * xl * xl / 3.0;
  EXPECT_NEAR(ToeEnergyFunction(x_end - delta, xl), g_end, 2.0 * xl * delta);
  EXPECT_NEAR(ToeEnergyFunction(x_end + delta, xl), g_end, 2.0 * xl * delta);
}

TEST(FieldElementToeTest, EnergyFunctionDerivativeIsToeAndSlopeIsDerivative) {
  const double xl = kFig15ToeHalfLength;
  // Central differences with h = 1e-6 x_l: G''' is piecewise constant
  // (1/(2 xl) in the toe, 0 beyond), so the truncation error h^2 G'''/6 is
  // ~1e-16 m. g = x|x|/(4xl) has g''' = 0 on each piece, so its central
  // difference is exact up to round-off.
  const double h = 1e-6 * xl;
  // Round-off at |x| = 5 mm: eps * G / h = 2e-16 * 8e-6 m^2 / 1e-9 m ~ 2e-12 m
  // and eps * g / h = 2e-16 * 4e-3 m / 1e-9 m ~ 1e-9.
  constexpr double kEnergyDerivativeTolerance = 1e-11;  // m
  constexpr double kDerivativeTolerance = 1e-8;         // dimensionless
  const std::vector<double> xs_mm = {-5.0, -2.5, -2.001, -1.999, -1.0, -0.3, 0.0,
                                     0.3,  1.0,  1.999,  2.001,  2.5,  5.0};
  for (const double x_mm : xs_mm) {
    const double x = MmToM(x_mm);
    const double dG = (ToeEnergyFunction(x + h, xl) - ToeEnergyFunction(x - h, xl)) / (2.0 * h);
    EXPECT_NEAR(dG, ToeDisplacement(x, xl), kEnergyDerivativeTolerance) << "x = " << x_mm << " mm";
    const double dg = (ToeDisplacement(x + h, xl) - ToeDisplacement(x - h, xl)) / (2.0 * h);
    // At x = 0, g' = |x|/(2xl) has a kink; the central quotient is
    // (x^2 + h^2)/(4 xl h) = h/(4 xl) = 2.5e-7 there.
    const double tolerance = x_mm == 0.0 ? h / (4.0 * xl) + kDerivativeTolerance
                                         : kDerivativeTolerance;
    EXPECT_NEAR(dg, ToeSlope(x, xl), tolerance) << "x = " << x_mm << " mm";
  }
}

TEST(FieldElementToeTest, ZeroToeHalfLengthIsLinear) {
  for (const double x : {-3e-3, -1e-6, 0.0, 2e-7, 4e-3}) {
    EXPECT_EQ(ToeDisplacement(x, 0.0), x);
    EXPECT_EQ(ToeSlope(x, 0.0), 1.0);
    EXPECT_NEAR(ToeEnergyFunction(x, 0.0), 0.5 * x * x, kRoundOffTolerance * x * x);
  }
  // And a full element with x_l = 0 is K q.
  FieldElementParameters p;
  p.toe_half_length = 0.0;
  Vector6d q;
  q << 3e-6, -2e-6, 1e-6, 1e-3, -2e-3, 5e-4;  // m, rad
  const FieldElementEvaluation e = EvaluateFieldElement(p, q, Vector6d::Zero());
  const Vector6d expected = StiffnessMatrix(p) * q;
  // Elastic forces are ~1 N: round-off on that scale.
  EXPECT_TRUE(e.elastic.isApprox(expected, kRoundOffTolerance)) << e.elastic.transpose();
  EXPECT_NEAR(e.energy, 0.5 * q.dot(expected), kRoundOffTolerance * e.energy);
}

TEST(FieldElementToeTest, HysteresisLoopEnclosesTheDampingWork) {
  // x(t) = X sin(w t) through both toes and into the linear branches
  // (X = 3 mm > 2 x_l). The force the element resists with is
  // f(t) = -wrench_on_i(0) = k g(x) + c xdot, c = DR k. Over one period the
  // elastic part is conservative (k g = d(k G)/dx), so the loop area is
  //   A = closed-integral f dx = integral c xdot^2 dt = pi c w X^2
  //     = pi * 0.05 s * 5000 N/m * 2 pi rad/s * (3e-3 m)^2 = 0.044413 J,
  // and it equals -integral of the damping power over the period.
  const FieldElementParameters p = Fig15Parameters();
  const double X = MmToM(3.0);
  const double w = 2.0 * kPi * 1.0;  // rad/s (1 Hz)
  const double period = 2.0 * kPi / w;
  const int n = 20000;
  const double dt = period / n;
  double area = 0.0, damping_work = 0.0;
  // Rectangle rule on a periodic integrand (equal to the trapezoid rule):
  // converges faster than O(dt^2) for the smooth damping part; the toe makes
  // the elastic integrand only C^1, still O(dt^2) ~ 2.5e-9 relative.
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    Vector6d q = Vector6d::Zero(), qdot = Vector6d::Zero();
    q(0) = X * std::sin(w * t);
    qdot(0) = X * w * std::cos(w * t);
    const FieldElementEvaluation e = EvaluateFieldElement(p, q, qdot);
    area += -e.wrench_on_i(0) * qdot(0) * dt;
    damping_work += -e.damping_power * dt;
  }
  const double c = p.damping_ratio * p.k_theta;  // N*s/m
  const double expected = kPi * c * w * X * X;   // J
  EXPECT_NEAR(expected, 0.0444132, 1e-7);  // the hand value above
  constexpr double kQuadratureTolerance = 1e-8;  // relative, see above
  EXPECT_GT(area, 0.0);
  EXPECT_NEAR(area, expected, kQuadratureTolerance * expected);
  EXPECT_NEAR(area, damping_work, kQuadratureTolerance * expected);
}

// ---------------------------------------------------------------------------
// EvaluateFieldElement at seeded random states.

constexpr unsigned kSeed = 20240611;

// Thesis-default parameters (x_l = 0.01 mm) but with every coupling nonzero.
FieldElementParameters TestParameters() {
  FieldElementParameters p;
  std::string error;
  EXPECT_TRUE(p.IsValid(&error)) << error;
  return p;
}

// Random q with x_theta inside (|x| < 1.9 x_l) or beyond (2.2 x_l < |x| <
// 10 x_l) the toe, kept clear of the joint at 2 x_l by far more than the FD
// step; the other translations within 20 um, the rotations within 0.02 rad.
Vector6d RandomQ(std::mt19937& rng, double xl, bool inside_toe) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> beyond(2.2, 10.0);
  Vector6d q;
  if (inside_toe) {
    q(0) = 1.9 * xl * unit(rng);
  } else {
    q(0) = std::copysign(beyond(rng) * xl, unit(rng));
  }
  q(1) = 20e-6 * unit(rng);
  q(2) = 20e-6 * unit(rng);
  for (int i = 3; i < 6; ++i) q(i) = 0.02 * unit(rng);
  return q;
}

Vector6d RandomQdot(std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Vector6d v;
  for (int i = 0; i < 3; ++i) v(i) = 1e-3 * unit(rng);  // m/s
  for (int i = 3; i < 6; ++i) v(i) = 1.0 * unit(rng);   // rad/s
  return v;
}

// FD steps: 1e-9 m (1e-4 x_l) and 1e-7 rad.
Vector6d FdSteps() {
  Vector6d s;
  s << 1e-9, 1e-9, 1e-9, 1e-7, 1e-7, 1e-7;
  return s;
}

class FieldElementEvaluationTest : public ::testing::TestWithParam<bool> {};

TEST_P(FieldElementEvaluationTest, TangentStiffnessMatchesCentralDifferences) {
  const bool inside_toe = GetParam();
  const FieldElementParameters p = TestParameters();
  std::mt19937 rng(kSeed + (inside_toe ? 1 : 0));
  const Vector6d steps = FdSteps();
  // The elastic force is piecewise quadratic in q(0) with g''' = 0, linear in
  // the rest, so central differences are exact up to round-off:
  // eps * |f| / step ~ 2e-16 * 10 N / 1e-9 m = 2e-6 N/m against entries of
  // 1e5 N/m (translations) or 1 N*m/rad (rotations, step 1e-7 rad:
  // 2e-16 * 0.05 N*m / 1e-7 = 1e-10).
  constexpr double kTranslationalTolerance = 1e-4;  // N/m
  constexpr double kRotationalTolerance = 1e-7;     // N*m/rad (and mixed)
  for (int trial = 0; trial < 10; ++trial) {
    const Vector6d q = RandomQ(rng, p.toe_half_length, inside_toe);
    const FieldElementEvaluation e = EvaluateFieldElement(p, q, Vector6d::Zero());
    EXPECT_TRUE(e.tangent_stiffness.isApprox(e.tangent_stiffness.transpose(), 0.0));
    for (int j = 0; j < 6; ++j) {
      Vector6d qp = q, qm = q;
      qp(j) += steps(j);
      qm(j) -= steps(j);
      const Vector6d column = (EvaluateFieldElement(p, qp, Vector6d::Zero()).elastic -
                               EvaluateFieldElement(p, qm, Vector6d::Zero()).elastic) /
                              (2.0 * steps(j));
      for (int i = 0; i < 6; ++i) {
        const double tolerance =
            (i < 3 && j < 3) ? kTranslationalTolerance : kRotationalTolerance;
        EXPECT_NEAR(e.tangent_stiffness(i, j), column(i), tolerance)
            << "entry (" << i << ", " << j << "), q = " << q.transpose();
      }
    }
    // The theta entry: K_theta g'(x) = K_theta |x|/(2 x_l) inside, K_theta beyond.
    const double slope = inside_toe ? std::abs(q(0)) / (2.0 * p.toe_half_length) : 1.0;
    EXPECT_NEAR(e.tangent_stiffness(0, 0), p.k_theta * slope, kRoundOffTolerance * p.k_theta);
  }
}

TEST_P(FieldElementEvaluationTest, ElasticIsTheGradientOfTheEnergy) {
  const bool inside_toe = GetParam();
  const FieldElementParameters p = TestParameters();
  std::mt19937 rng(kSeed + 10 + (inside_toe ? 1 : 0));
  const Vector6d steps = FdSteps();
  // U is piecewise cubic in q(0) (G''' = 1/(2 x_l) in the toe), quadratic in
  // the rest: truncation K_theta step^2 G'''/6 = 4e5 * 1e-18 / (6 * 2e-5)
  // ~ 3e-9 N; round-off eps * U / step ~ 2e-16 * 1e-3 J / 1e-9 m = 2e-10 N,
  // against forces of ~1..10 N. Torques: eps * U / 1e-7 rad ~ 2e-12 N*m.
  constexpr double kForceTolerance = 1e-7;   // N
  constexpr double kTorqueTolerance = 1e-9;  // N*m
  for (int trial = 0; trial < 10; ++trial) {
    const Vector6d q = RandomQ(rng, p.toe_half_length, inside_toe);
    const FieldElementEvaluation e = EvaluateFieldElement(p, q, Vector6d::Zero());
    for (int j = 0; j < 6; ++j) {
      Vector6d qp = q, qm = q;
      qp(j) += steps(j);
      qm(j) -= steps(j);
      const double dU = (EvaluateFieldElement(p, qp, Vector6d::Zero()).energy -
                         EvaluateFieldElement(p, qm, Vector6d::Zero()).energy) /
                        (2.0 * steps(j));
      EXPECT_NEAR(e.elastic(j), dU, j < 3 ? kForceTolerance : kTorqueTolerance)
          << "component " << j << ", q = " << q.transpose();
    }
    // And the closed form of f_el(0) = K_theta g(x) + K_theta_r x_r + K_theta_z x_z.
    const double f0 = p.k_theta * ToeDisplacement(q(0), p.toe_half_length) +
                      p.k_theta_r * q(1) + p.k_theta_z * q(2);
    EXPECT_NEAR(e.elastic(0), f0, kRoundOffTolerance * 1e2);
  }
}

TEST_P(FieldElementEvaluationTest, DampingWrenchAndDissipation) {
  const bool inside_toe = GetParam();
  const FieldElementParameters p = TestParameters();
  std::mt19937 rng(kSeed + 20 + (inside_toe ? 1 : 0));
  const Matrix6d k = StiffnessMatrix(p);
  // Wrench components ~ 10 N and 1e-2 N*m; power ~ DR * K * v^2 ~ 0.4 *
  // 4e5 * 1e-6 + 0.4 * 2.7 * 1 ~ 1 W: round-off at 1e-12 relative.
  constexpr double kWrenchTolerance = 1e-10;  // N or N*m
  constexpr double kPowerTolerance = 1e-12;   // W
  for (int trial = 0; trial < 20; ++trial) {
    const Vector6d q = RandomQ(rng, p.toe_half_length, inside_toe);
    const Vector6d qdot = RandomQdot(rng);
    const FieldElementEvaluation e = EvaluateFieldElement(p, q, qdot);
    // C = DR * K with the linear K (Appendix A).
    EXPECT_TRUE(e.damping.isApprox(p.damping_ratio * k, kRoundOffTolerance));
    const Vector6d expected_wrench = -e.elastic - p.damping_ratio * k * qdot;
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(e.wrench_on_i(i), expected_wrench(i), kWrenchTolerance) << i;
    }
    EXPECT_LE(e.damping_power, 0.0);
    EXPECT_NEAR(e.damping_power, -qdot.dot(p.damping_ratio * k * qdot), kPowerTolerance);
    // The wrench at zero rate is purely elastic.
    const FieldElementEvaluation e0 = EvaluateFieldElement(p, q, Vector6d::Zero());
    EXPECT_TRUE(e0.wrench_on_i.isApprox(-e0.elastic, 0.0));
    EXPECT_EQ(e0.damping_power, 0.0);
  }
}

TEST_P(FieldElementEvaluationTest, ParameterTangentMatchesCentralDifferences) {
  const bool inside_toe = GetParam();
  const FieldElementParameters p = TestParameters();
  std::mt19937 rng(kSeed + 30 + (inside_toe ? 1 : 0));
  // Along each parameter alone, step 1e-6 of its value. f_el, K_t and C are
  // linear in the stiffnesses and C bilinear in DR and K, so central
  // differences are exact there up to round-off (eps |f| / step relative to
  // the column, ~1e-10). In x_l, g is smooth away from |x| = 2 x_l (the
  // random q keep clear of it by 10 %): the truncation step^2 g'''(x_l) / 6
  // relative to g' is ~ (1e-6)^2, far below the tolerance.
  // Compared relative to the column's largest entry.
  constexpr double kRelativeTolerance = 1e-7;
  const std::array<double, FieldElementParameters::kCount> base = p.ToArray();
  for (int trial = 0; trial < 5; ++trial) {
    const Vector6d q = RandomQ(rng, p.toe_half_length, inside_toe);
    for (int j = 0; j < FieldElementParameters::kCount; ++j) {
      std::array<double, FieldElementParameters::kCount> unit{}, plus = base, minus = base;
      unit[j] = 1.0;
      const double step = 1e-6 * base[j];
      plus[j] += step;
      minus[j] -= step;
      const FieldElementParameterTangent t = EvaluateFieldElementParameterTangent(
          p, FieldElementParameters::FromArray(unit), q);
      const FieldElementEvaluation ep =
          EvaluateFieldElement(FieldElementParameters::FromArray(plus), q, Vector6d::Zero());
      const FieldElementEvaluation em =
          EvaluateFieldElement(FieldElementParameters::FromArray(minus), q, Vector6d::Zero());
      const Vector6d d_elastic = (ep.elastic - em.elastic) / (2.0 * step);
      const Matrix6d d_tangent = (ep.tangent_stiffness - em.tangent_stiffness) / (2.0 * step);
      const Matrix6d d_damping = (ep.damping - em.damping) / (2.0 * step);
      auto scale = [](double m) { return std::max(m, 1e-30); };
      EXPECT_LE((t.elastic - d_elastic).cwiseAbs().maxCoeff(),
                kRelativeTolerance * scale(d_elastic.cwiseAbs().maxCoeff()))
          << FieldElementParameters::Names()[j] << ", q = " << q.transpose();
      EXPECT_LE((t.tangent_stiffness - d_tangent).cwiseAbs().maxCoeff(),
                kRelativeTolerance * scale(d_tangent.cwiseAbs().maxCoeff()))
          << FieldElementParameters::Names()[j];
      EXPECT_LE((t.damping - d_damping).cwiseAbs().maxCoeff(),
                kRelativeTolerance * scale(d_damping.cwiseAbs().maxCoeff()))
          << FieldElementParameters::Names()[j];
    }
  }
  // x_l == 0 is linear: its tangent along x_l is not defined.
  FieldElementParameters linear = p;
  linear.toe_half_length = 0.0;
  FieldElementParameters d_toe = FieldElementParameters::FromArray({});
  d_toe.toe_half_length = 1.0;
  EXPECT_THROW(EvaluateFieldElementParameterTangent(linear, d_toe, Vector6d::Zero()),
               std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Toe, FieldElementEvaluationTest, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? std::string("InsideToe")
                                             : std::string("BeyondToe");
                         });

TEST(FieldElementEvaluationRestTest, RestStateGivesZeroWrench) {
  const FieldElementParameters p = TestParameters();
  const FieldElementEvaluation e = EvaluateFieldElement(p, Vector6d::Zero(), Vector6d::Zero());
  EXPECT_TRUE(e.elastic.isZero(0.0));
  EXPECT_TRUE(e.wrench_on_i.isZero(0.0));
  EXPECT_EQ(e.energy, 0.0);
  EXPECT_EQ(e.damping_power, 0.0);
  // At rest the toe is at its softest: K_theta g'(0) = 0.
  EXPECT_EQ(e.tangent_stiffness(0, 0), 0.0);
}

TEST(FieldElementEvaluationRestTest, StiffnessMatrixIsEq2) {
  const FieldElementParameters p = TestParameters();
  const Matrix6d k = StiffnessMatrix(p);
  Matrix6d expected = Matrix6d::Zero();
  expected.topLeftCorner<3, 3>() << p.k_theta, p.k_theta_r, p.k_theta_z,
                                    p.k_theta_r, p.k_r, p.k_rz,
                                    p.k_theta_z, p.k_rz, p.k_z;
  expected.bottomRightCorner<3, 3>() = Eigen::Vector3d(p.t_theta, p.t_r, p.t_z).asDiagonal();
  EXPECT_TRUE(k.isApprox(expected, 0.0));
}

}  // namespace
}  // namespace tessera
