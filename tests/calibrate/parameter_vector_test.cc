#include "calibrate/parameter_vector.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/units.h"

namespace tessera {
namespace {

// A start set: K_theta 400 N/mm, the other stiffnesses 10 N/mm or
// 10 N*mm/deg, x_l 0.01 mm, DR 0.4 s, iDisp -0.1 mm (in SI here).
ParameterSet StartSet() {
  ParameterSet p;
  auto a = p.tissue.ToArray();
  const auto& names = FieldElementParameters::Names();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    const std::string n = names[i];
    if (n == "k_theta") a[i] = 400e3;                     // N/m
    else if (i < 6) a[i] = 10e3;                          // N/m
    else if (i < 9) a[i] = 10.0 * units::kNewtonMetrePerRadianPerNewtonMillimetrePerDegree;
    else if (n == "toe_half_length") a[i] = 0.01e-3;      // m
    else a[i] = 0.4;                                      // s
  }
  p.tissue = FieldElementParameters::FromArray(a);
  p.initial_displacement = -0.1e-3;
  return p;
}

constexpr double kRoundTrip = 1e-12;  // relative, exp(log(x)) and back

TEST(ParameterVectorTest, UnknownsAreLogStiffnessesAndLinearIdispsInMillimetres) {
  const ParameterVector v(StartSet(), {"sine-a", "sine-b"}, {"k_z"}, ParameterBounds{});
  // 11 tissue parameters less the frozen K_z, and one iDisp per trial.
  ASSERT_EQ(v.num_free(), 12);
  const std::vector<double> u = v.FreeUnknowns();
  EXPECT_NEAR(u[0], std::log(400.0), kRoundTrip);   // K_theta in N/mm
  EXPECT_DOUBLE_EQ(u[10], -0.1);                    // iDisp of sine-a in mm
  EXPECT_DOUBLE_EQ(u[11], -0.1);
}

TEST(ParameterVectorTest, IdispsOnlyHoldsEveryTissueParameterAtItsCurrentValue) {
  ParameterVector v(StartSet(), {"sine-a", "sine-b"}, {"k_z"}, ParameterBounds{});
  // Move every free unknown: K_theta to 500 N/mm, the iDisps to 0.3 and 0.5 mm.
  std::vector<double> u = v.FreeUnknowns();
  u[0] = std::log(500.0);
  u[10] = 0.3;
  u[11] = 0.5;
  v.SetFreeUnknowns(u.data());
  const ParameterVector o = v.IdispsOnly();
  // Only the two iDisps are free, in trial order, at their current values.
  ASSERT_EQ(o.num_free(), 2);
  EXPECT_EQ(o.specs()[o.free_indices()[0]].name, "initial_displacement:sine-a");
  EXPECT_EQ(o.specs()[o.free_indices()[1]].name, "initial_displacement:sine-b");
  EXPECT_DOUBLE_EQ(o.FreeUnknowns()[0], 0.3);
  EXPECT_DOUBLE_EQ(o.FreeUnknowns()[1], 0.5);
  // Bounds as the full vector's (mm).
  EXPECT_DOUBLE_EQ(o.LowerUnknowns()[0], ParameterBounds{}.idisp_min);
  EXPECT_DOUBLE_EQ(o.UpperUnknowns()[1], ParameterBounds{}.idisp_max);
  // The tissue held at the moved value, not the start's.
  EXPECT_NEAR(o.Tissue().k_theta, 500e3, 500e3 * kRoundTrip);
  for (int i = 0; i < FieldElementParameters::kCount; ++i) EXPECT_TRUE(o.specs()[i].frozen) << i;
  // Moving its unknowns moves the iDisps alone.
  const double w[2] = {-0.2, 0.7};
  ParameterVector moved = o;
  moved.SetFreeUnknowns(w);
  EXPECT_DOUBLE_EQ(moved.Idisp()[0], -0.2e-3);
  EXPECT_DOUBLE_EQ(moved.Idisp()[1], 0.7e-3);
  EXPECT_EQ(moved.Tissue().ToArray(), o.Tissue().ToArray());
  // The original is unchanged.
  EXPECT_EQ(v.num_free(), 12);
}

TEST(ParameterVectorTest, IdispsOnlyWithFrozenIdispsLeavesNothingFree) {
  const ParameterVector v(StartSet(), {"sine-a"}, {"initial_displacement"}, ParameterBounds{});
  EXPECT_EQ(v.num_free(), 11);  // the 11 tissue parameters
  EXPECT_EQ(v.IdispsOnly().num_free(), 0);
}

TEST(ParameterVectorTest, RejectsUnknownNamesAndStartsOutsideTheBounds) {
  EXPECT_THROW(ParameterVector(StartSet(), {"sine"}, {"k_foo"}, ParameterBounds{}), std::invalid_argument);
  ParameterSet far = StartSet();
  far.initial_displacement = 3e-3;  // beyond idisp_max = 2 mm
  EXPECT_THROW(ParameterVector(far, {"sine"}, {}, ParameterBounds{}), std::invalid_argument);
}

// SetValue sets one parameter in its unit, frozen or free: a trial's own
// iDisp (a parameter-set file's per-trial value) moves that trial's iDisp
// and unknown only (u = iDisp / 1 mm), a stiffness its logarithm.
TEST(ParameterVectorTest, SetValueMovesOneParameterInItsUnit) {
  ParameterVector p(StartSet(), {"sine", "sine2"}, {}, ParameterBounds{});
  p.SetValue("initial_displacement:sine2", 0.25);  // mm
  EXPECT_DOUBLE_EQ(p.Idisp()[0], -0.1e-3);
  EXPECT_DOUBLE_EQ(p.Idisp()[1], 0.25e-3);
  EXPECT_DOUBLE_EQ(p.FreeUnknowns().back(), 0.25);
  p.SetValue("k_theta", 800.0);  // N/mm
  EXPECT_DOUBLE_EQ(p.Tissue().k_theta, 800e3);
  EXPECT_DOUBLE_EQ(p.FreeUnknowns().front(), std::log(800.0));
  ParameterVector frozen(StartSet(), {"sine"}, {"initial_displacement"}, ParameterBounds{});
  frozen.SetValue("initial_displacement:sine", 0.5);
  EXPECT_DOUBLE_EQ(frozen.Idisp()[0], 0.5e-3);
  EXPECT_THROW(p.SetValue("k_foo", 1.0), std::invalid_argument);
  EXPECT_THROW(p.SetValue("initial_displacement:sine", 3.0), std::invalid_argument);  // > 2 mm
  EXPECT_THROW(p.SetValue("k_theta", 400.0 * 31), std::invalid_argument);  // > 30 x the start
}

}  // namespace
}  // namespace tessera
