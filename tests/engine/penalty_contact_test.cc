// The penalty contact law (engine/penalty_contact.h) against closed forms:
// Eq. 4 with Table 1's values, its tangent stiffness by finite differences,
// the cubic damping ramp B(d), the unilateral normal force and the
// speed-dependent friction coefficient.
#include "engine/penalty_contact.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/units.h"

namespace tessera {
namespace {

using units::MmToM;

// Closed-form comparisons of a few flops, pow included: round-off only.
constexpr double kRoundOffTolerance = 1e-12;  // relative

// Table 1: k = 5000 N/mm^2.25, e = 2.25. In SI
//   F = 5000 N * (d / 1 mm)^2.25 = 5000 * (1000 d/m)^2.25 N
//     = 5000 * 1000^2.25 N/m^2.25 * d^2.25,
// with 1000^2.25 = 10^6.75 = 5623413.25, so k = 2.8117066e10 N/m^2.25, the
// default of PenaltyContactLaw.
constexpr double kTable1StiffnessNPerMm = 5000.0;  // N/mm^2.25
constexpr double kTable1Exponent = 2.25;

TEST(PenaltyContactTest, DefaultStiffnessIsTable1InSi) {
  const PenaltyContactLaw law;
  const double k_si = kTable1StiffnessNPerMm * std::pow(1e3, kTable1Exponent);  // N/m^2.25
  EXPECT_NEAR(law.stiffness, k_si, kRoundOffTolerance * k_si);
  EXPECT_NEAR(law.stiffness, 2.8117066e10, 1e-7 * 2.8117066e10);
  EXPECT_EQ(law.exponent, kTable1Exponent);
}

TEST(PenaltyContactTest, Eq4ClosedFormAtAFewDepths) {
  const PenaltyContactLaw law;  // Table 1
  struct Case {
    double depth_mm;
    double force;  // N, by hand
  };
  // F = 5000 N * (d/mm)^2.25:
  //   d = 1 mm:    5000 N
  //   d = 0.1 mm:  5000 * 10^-2.25 = 5000 * 5.6234133e-3 = 28.117066 N
  //   d = 0.01 mm: 5000 * 10^-4.5  = 5000 * 3.1622777e-5 = 0.15811388 N
  //   d = 1 um:    5000 * 10^-6.75 = 5000 * 1.7782794e-7 = 8.8913971e-4 N
  //   d = 0.5 mm:  5000 * 0.5^2.25 = 5000 * 0.21022410 = 1051.1205 N
  const std::vector<Case> cases = {{1.0, 5000.0},
                                   {0.1, 28.117066},
                                   {0.01, 0.15811388},
                                   {1e-3, 8.8913971e-4},
                                   {0.5, 1051.1205}};
  // The hand values carry 8 significant digits.
  constexpr double kHandValueTolerance = 1e-7;  // relative
  for (const Case& c : cases) {
    const double d = MmToM(c.depth_mm);
    const double f = law.ElasticForce(d);
    EXPECT_NEAR(f, c.force, kHandValueTolerance * c.force) << c.depth_mm << " mm";
    const double exact = kTable1StiffnessNPerMm * std::pow(c.depth_mm, kTable1Exponent);
    EXPECT_NEAR(f, exact, 1e-11 * exact) << c.depth_mm << " mm";
  }
  // No force without penetration.
  EXPECT_EQ(law.ElasticForce(0.0), 0.0);
  EXPECT_EQ(law.ElasticForce(-1e-6), 0.0);
  EXPECT_EQ(law.TangentStiffness(0.0), 0.0);
  EXPECT_EQ(law.TangentStiffness(-1e-6), 0.0);
}

TEST(PenaltyContactTest, TangentStiffnessMatchesCentralDifferences) {
  const PenaltyContactLaw law;
  // Step 1e-6 d: truncation (e-1)(e-2)(h/d)^2/6 ~ 5e-14 relative; round-off
  // eps / (e * 1e-6) ~ 1e-10 relative.
  constexpr double kFdTolerance = 1e-8;  // relative
  for (const double d : {1e-8, 1e-7, 1e-6, 5e-6, 2e-5, 1e-4, 1e-3}) {
    const double h = 1e-6 * d;
    const double fd = (law.ElasticForce(d + h) - law.ElasticForce(d - h)) / (2.0 * h);
    const double kt = law.TangentStiffness(d);
    EXPECT_NEAR(kt, fd, kFdTolerance * kt) << "d = " << d;
    // Closed form k e d^(e-1).
    EXPECT_NEAR(kt, law.stiffness * law.exponent * std::pow(d, law.exponent - 1.0),
                kRoundOffTolerance * kt);
  }
}

TEST(PenaltyContactTest, DampingRampsCubicallyToFullDampingAtDmax) {
  const PenaltyContactLaw law;
  const double c = law.damping, dmax = law.dmax;
  EXPECT_EQ(law.DampingCoefficient(0.0), 0.0);
  EXPECT_EQ(law.DampingCoefficient(-1e-6), 0.0);
  EXPECT_NEAR(law.DampingCoefficient(dmax), c, kRoundOffTolerance * c);
  EXPECT_EQ(law.DampingCoefficient(2.0 * dmax), c);
  EXPECT_EQ(law.DampingCoefficient(1e-3), c);
  // Midpoint u = 1/2: u^2 (3 - 2u) = 1/4 * 2 = 1/2  ->  c/2.
  EXPECT_NEAR(law.DampingCoefficient(0.5 * dmax), 0.5 * c, kRoundOffTolerance * c);
  // u = 1/4: 1/16 * 5/2 = 5/32 = 0.15625  ->  0.15625 c.
  EXPECT_NEAR(law.DampingCoefficient(0.25 * dmax), 0.15625 * c, kRoundOffTolerance * c);
  // Monotone non-decreasing across the ramp.
  double previous = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double b = law.DampingCoefficient(1.5 * dmax * i / 200.0);
    EXPECT_GE(b, previous) << i;
    previous = b;
  }
}

TEST(PenaltyContactTest, NormalForceIsNeverNegative) {
  const PenaltyContactLaw law;
  // Depths from -1 um to 50 um, rates from -10 m/s (fast separation, where
  // k d^e + B d_dot < 0) to +10 m/s.
  for (int i = -10; i <= 500; ++i) {
    const double d = 1e-7 * i;
    for (const double d_dot : {-10.0, -1e-1, -1e-3, 0.0, 1e-3, 1e-1, 10.0}) {
      const double f = law.NormalForce(d, d_dot);
      EXPECT_GE(f, 0.0) << "d = " << d << ", d_dot = " << d_dot;
      if (d <= 0.0) {
        EXPECT_EQ(f, 0.0);
      }
      // Where it is not clamped it is Eq. 4.
      const double raw = law.ElasticForce(d) + law.DampingCoefficient(d) * d_dot;
      if (d > 0.0 && raw > 0.0) {
        EXPECT_NEAR(f, raw, kRoundOffTolerance * raw);
      }
    }
  }
  // A concrete clamped case: d = 10 um (B = c = 2.5 N*s/m), F_el = 0.158 N,
  // d_dot = -1 m/s gives 0.158 - 2.5 < 0 -> 0.
  EXPECT_EQ(law.NormalForce(1e-5, -1.0), 0.0);
  // And an unclamped one: d_dot = +0.01 m/s: 0.15811388 + 0.025 = 0.18311388 N.
  EXPECT_NEAR(law.NormalForce(1e-5, 0.01), 0.18311388, 1e-7);
}

TEST(PenaltyContactTest, FrictionCoefficientSteps) {
  const PenaltyContactLaw law;
  const double vs = law.stiction_velocity, vd = law.friction_velocity;
  EXPECT_EQ(law.FrictionCoefficient(0.0), 0.0);
  EXPECT_NEAR(law.FrictionCoefficient(vs), law.mu_static, kRoundOffTolerance);
  EXPECT_NEAR(law.FrictionCoefficient(vd), law.mu_dynamic, kRoundOffTolerance);
  EXPECT_EQ(law.FrictionCoefficient(2.0 * vd), law.mu_dynamic);
  EXPECT_EQ(law.FrictionCoefficient(1.0), law.mu_dynamic);
  // Midpoints of the two cubic steps: mu_s/2 at v_s/2, (mu_s + mu_d)/2
  // halfway between v_s and v_d.
  EXPECT_NEAR(law.FrictionCoefficient(0.5 * vs), 0.5 * law.mu_static, kRoundOffTolerance);
  EXPECT_NEAR(law.FrictionCoefficient(0.5 * (vs + vd)), 0.5 * (law.mu_static + law.mu_dynamic),
              kRoundOffTolerance);
  // Depends on the slip speed only.
  EXPECT_EQ(law.FrictionCoefficient(-0.5 * vs), law.FrictionCoefficient(0.5 * vs));
  // Monotone pieces: rising to mu_s on [0, v_s], falling to mu_d on
  // [v_s, v_d] (mu_d < mu_s), constant beyond.
  ASSERT_LT(law.mu_dynamic, law.mu_static);
  double previous = law.FrictionCoefficient(0.0);
  for (int i = 1; i <= 100; ++i) {
    const double mu = law.FrictionCoefficient(vs * i / 100.0);
    EXPECT_GE(mu, previous) << i;
    EXPECT_LE(mu, law.mu_static + kRoundOffTolerance);
    previous = mu;
  }
  for (int i = 1; i <= 100; ++i) {
    const double mu = law.FrictionCoefficient(vs + (vd - vs) * i / 100.0);
    EXPECT_LE(mu, previous) << i;
    EXPECT_GE(mu, law.mu_dynamic - kRoundOffTolerance);
    previous = mu;
  }
  for (int i = 1; i <= 10; ++i) {
    EXPECT_EQ(law.FrictionCoefficient(vd * (1.0 + i)), law.mu_dynamic);
  }
}

TEST(PenaltyContactTest, CubicStepEndpointsAndMidpoint) {
  // h0 = 2 below x0 = 1, h1 = 6 above x1 = 3; midpoint 4; at u = 1/4:
  // 2 + 4 * 5/32 = 2.625.
  EXPECT_EQ(CubicStep(0.0, 1.0, 2.0, 3.0, 6.0), 2.0);
  EXPECT_EQ(CubicStep(1.0, 1.0, 2.0, 3.0, 6.0), 2.0);
  EXPECT_EQ(CubicStep(3.0, 1.0, 2.0, 3.0, 6.0), 6.0);
  EXPECT_EQ(CubicStep(9.0, 1.0, 2.0, 3.0, 6.0), 6.0);
  EXPECT_NEAR(CubicStep(2.0, 1.0, 2.0, 3.0, 6.0), 4.0, kRoundOffTolerance);
  EXPECT_NEAR(CubicStep(1.5, 1.0, 2.0, 3.0, 6.0), 2.625, kRoundOffTolerance);
}

// IsValid with or without a message: the defaults pass; a law out of range
// or not finite fails, saying why when asked (a null message pointer was
// written through).
TEST(PenaltyContactTest, IsValidWithAndWithoutAMessage) {
  std::string why;
  EXPECT_TRUE(PenaltyContactLaw{}.IsValid(&why));
  EXPECT_TRUE(PenaltyContactLaw{}.IsValid(nullptr));
  PenaltyContactLaw bad;
  bad.exponent = 1.0;
  EXPECT_FALSE(bad.IsValid(nullptr));
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("exponent > 1"), std::string::npos) << why;
  bad = PenaltyContactLaw{};
  bad.damping = NAN;
  EXPECT_FALSE(bad.IsValid(nullptr));
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("finite"), std::string::npos) << why;
}

}  // namespace
}  // namespace tessera
