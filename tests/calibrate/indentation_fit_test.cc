#include "calibrate/indentation_fit.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "engine/cartilage_grid.h"

namespace tessera {
namespace {

// The 2 mm indenter's command (3.1.3), held a second so the run ends at rest.
LoadProfile RampAndHold() {
  LoadProfile p;
  p.shape = LoadShape::kRamp;
  p.preload = 0.01;
  p.rate = 9.45 / 5.0;
  p.force_max = 9.45;
  p.duration = 6.0;
  return p;
}

// The stiffness that holds the fixed grid at rest at depth delta under P
// (fixtures/spherical_indenter.h): P = k sum_i d_i^e (R - delta) / (R - d_i),
// d_i = R - sqrt(rho_i^2 + (R - delta)^2), so k = P / that sum.
double ClosedFormStiffness(const IndentationRig& rig, double delta, double P) {
  const CartilageGrid grid = BuildCartilageGrid(rig.grid);
  const double R = rig.indenter_radius, a = 0.5 * grid.piece_size, e = rig.contact.exponent;
  double sum = 0.0;
  for (const TissueSegment& s : grid.tissue.segments) {
    const double dx = std::max(0.0, std::abs(s.mass.p_center_of_mass.x()) - a);
    const double dy = std::max(0.0, std::abs(s.mass.p_center_of_mass.y()) - a);
    const double d = R - std::sqrt(dx * dx + dy * dy + (R - delta) * (R - delta));
    if (d > 0.0) sum += std::pow(d, e) * (R - delta) / (R - d);
  }
  return P / sum;
}

TEST(IndentationFitTest, FixedPiecesGiveTheClosedFormStiffness) {
  // Target 0.25 mm (Table 11's range) from Table 1's k, 5000 N/mm^2.25.
  // The search stops within 1e-6 of the depth; the run's depth at rest is the
  // closed form's to 1e-10 m (tests/fixtures/indentation_rig_test.cc), and
  // F ~ k delta^(e + 1) turns a relative depth error x into (e + 1) x = 3.25 x
  // of k: kStiffnessTolerance covers 1e-6 of depth with room.
  constexpr double kStiffnessTolerance = 1e-5;  // relative
  const IndentationRig rig;
  const double target = 0.25e-3;
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, RampAndHold(), target);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.final_depth, target, 1e-6 * target);
  const double expected = ClosedFormStiffness(rig, target, 9.45);
  EXPECT_NEAR(s.stiffness / expected, 1.0, kStiffnessTolerance);
  // Far softer than Table 1's law: about 25 N/mm^2.25.
  const double k_mm = s.stiffness * std::pow(1e-3, rig.contact.exponent);
  EXPECT_GT(k_mm, 10.0);
  EXPECT_LT(k_mm, 100.0);
  EXPECT_GT(s.simulations, 2);
  EXPECT_EQ(s.exponent, rig.contact.exponent);
}

TEST(IndentationFitTest, TheTargetIsTheDepthAtTheProfilesEnd) {
  // calibrate/indentation_fit.h: the fit puts the depth at the end of the
  // profile at the target, also where the profile does not end on the
  // output grid. Held at 4.725 N to 6.0 s, raised to 9.45 N by 6.05 s and
  // held to 6.95 s, on a 1 s grid whose last time, 6.0 s, is at rest under
  // half the end's load: the answer is the closed form's k at 9.45 N (at
  // 4.725 N, the grid's last row, it would be half that).
  constexpr double kStiffnessTolerance = 1e-5;  // relative, as above
  LoadProfile load;
  load.shape = LoadShape::kRecorded;
  load.times = {0.0, 2.5, 6.0, 6.05, 6.95};
  load.forces = {0.01, 4.725, 4.725, 9.45, 9.45};
  load.duration = 6.95;
  IndentationFitOptions o;
  o.simulation.output_period = 1.0;
  const IndentationRig rig;
  const double target = 0.25e-3;
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, load, target, o);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.final_depth, target, 1e-6 * target);
  EXPECT_NEAR(s.stiffness / ClosedFormStiffness(rig, target, 9.45), 1.0, kStiffnessTolerance);
}

TEST(IndentationFitTest, BondedPiecesNeedAStifferContactForTheSameDepth) {
  // The bonds add compliance in series, so the contact must give less.
  // Small enough for the CI tier: a 2 mm patch (49 pieces; the contact
  // reaches about sqrt(2 R delta) = 1 mm, and the nearest edge piece's face
  // lies 1.27 mm off the axis: at 1.5 mm one at 0.79 mm would end the runs
  // as out of range), 2 ms steps, and the bonded fit started from the
  // fixed one's answer.
  IndentationRig fixed;
  fixed.grid.patch_radius = 2e-3;
  IndentationFitOptions o;
  o.simulation.time_step = 2e-3;
  const double target = 0.25e-3;
  const IndentationFitSummary a = FitContactStiffnessToDepth(fixed, RampAndHold(), target, o);
  ASSERT_TRUE(a.ok()) << a.message;
  IndentationRig bonded = fixed;
  FieldElementParameters bond;
  bond.toe_half_length = 0.0;
  bond.k_z = 20e3;  // N/m: soft enough to matter at 0.5 mm pieces
  bonded.bond = bond;
  bonded.contact.stiffness = a.stiffness;
  const IndentationFitSummary b = FitContactStiffnessToDepth(bonded, RampAndHold(), target, o);
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_NEAR(b.final_depth, target, 1e-6 * target);
  EXPECT_GT(b.stiffness, a.stiffness);
}

TEST(IndentationFitTest, ATargetBeyondTheBoundsIsAStatus) {
  // A floor of 1000 N/mm^2.25 cannot reach 0.25 mm (about 25 are needed):
  // the search walks down to the floor, reports that, and keeps the
  // floor's run (the best one) as its answer.
  IndentationFitOptions o;
  o.stiffness_min_N_per_mm_pow = 1000.0;
  o.stiffness_max_N_per_mm_pow = 1e4;
  const IndentationFitSummary s =
      FitContactStiffnessToDepth(IndentationRig(), RampAndHold(), 0.25e-3, o);
  EXPECT_EQ(s.termination, IndentationFitTermination::kOutOfBounds) << s.message;
  EXPECT_NEAR(s.stiffness * std::pow(1e-3, 2.25) / 1000.0, 1.0, 1e-9);
  EXPECT_LT(s.final_depth, 0.25e-3);
}

TEST(IndentationFitTest, ATargetNextToTheModelsRangeIsReached) {
  // 0.497 mm in a 0.5 mm layer (the review's case): runs a little softer
  // than the answer reach the bone and count as too soft, and the bracket
  // closes in on the answer from both sides.
  IndentationRig rig;
  rig.grid.thickness = 0.5e-3;
  const double target = 0.497e-3;
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, RampAndHold(), target);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.final_depth, target, 1e-6 * target);
  EXPECT_LT(s.simulations, 40);
}

TEST(IndentationFitTest, AStartThatFailsIsOnlyTooSoft) {
  // A start so soft that its run reaches the bone: the search steps
  // stiffer from there and converges as from any other start.
  IndentationRig rig;
  rig.contact.stiffness = 1e-2 * std::pow(1e3, rig.contact.exponent);  // 0.01 N/mm^2.25
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, RampAndHold(), 0.25e-3);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.final_depth, 0.25e-3, 1e-6 * 0.25e-3);
  EXPECT_NEAR(s.stiffness / ClosedFormStiffness(rig, 0.25e-3, 9.45), 1.0, 1e-5);
}

TEST(IndentationFitTest, AFitWhoseRunsAllLeaveTheRangeSaysWhy) {
  // A 0.5 mm patch under the 2 mm indenter: the centre piece's four
  // neighbours, all on the grid's edge, start 0.25 mm off the axis and are
  // touched from delta = R - sqrt(R^2 - 0.25^2 mm^2) = 0.0157 mm on. With
  // the centre piece alone carrying 9.45 N = k d^2.25, a k up to the
  // bound 1e4 N/mm^2.25 sinks at least (9.45 / 1e4)^(1 / 2.25) mm = 0.045
  // mm, so every run stops "out of range" and counts as too soft: the
  // search walks from Table 1's 5000 up to the bound (2 runs). Its message
  // names the bound and carries the runs' own reason.
  IndentationRig rig;
  rig.grid.patch_radius = 0.5e-3;
  IndentationFitOptions o;
  o.stiffness_max_N_per_mm_pow = 1e4;
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, RampAndHold(), 0.25e-3, o);
  EXPECT_EQ(s.termination, IndentationFitTermination::kOutOfBounds) << s.message;
  EXPECT_EQ(s.simulations, 2);
  EXPECT_NE(s.message.find("above stiffness_max; 2 of 2 runs did not complete (the last, at k = 1e+04 N/mm^2.25: "
                           "a piece on the grid's edge came into contact"),
            std::string::npos)
      << s.message;
  EXPECT_NE(s.message.find("give a larger patch_radius"), std::string::npos) << s.message;
  EXPECT_TRUE(std::isnan(s.final_depth));
}

TEST(IndentationFitTest, AFitBetweenCompletedAndFailedRunsSaysWhy) {
  // The same patch with the default bounds: the stiffest runs stay on the
  // centre piece (at 1e6 N/mm^2.25, (9.45 / 1e6)^(1 / 2.25) mm = 0.0058 mm,
  // short of 0.0157) and complete too shallow, the softer ones reach the
  // edge. The 0.25 mm target lies among the failures, so the bracket
  // closes on the border between the two until max_simulations; the
  // message says how many runs failed and why.
  IndentationRig rig;
  rig.grid.patch_radius = 0.5e-3;
  const IndentationFitSummary s = FitContactStiffnessToDepth(rig, RampAndHold(), 0.25e-3);
  EXPECT_EQ(s.termination, IndentationFitTermination::kNoConvergence) << s.message;
  EXPECT_NE(s.message.find("max_simulations reached; "), std::string::npos) << s.message;
  EXPECT_NE(s.message.find(" of 80 runs did not complete"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("give a larger patch_radius"), std::string::npos) << s.message;
}

TEST(IndentationFitTest, BadInputThrows) {
  const IndentationRig rig;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, RampAndHold(), 0.0), std::invalid_argument);
  EXPECT_THROW(FitContactStiffnessToDepth(rig, RampAndHold(), 3e-3), std::invalid_argument);
  IndentationFitOptions o;
  o.depth_tolerance = 0.0;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, RampAndHold(), 0.2e-3, o), std::invalid_argument);
  o = IndentationFitOptions();
  o.stiffness_min_N_per_mm_pow = 2.0;
  o.stiffness_max_N_per_mm_pow = 1.0;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, RampAndHold(), 0.2e-3, o), std::invalid_argument);
  // A profile that ends unloaded (a sine back at 0 N after a whole period)
  // measures no stiffness.
  LoadProfile sine;
  sine.shape = LoadShape::kSine;
  sine.frequency = 1.0;
  sine.force_min = 0.0;
  sine.force_max = 2.0;
  sine.duration = 1.0;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, sine, 0.2e-3), std::invalid_argument);
  // A load the rig rejects throws before any run.
  LoadProfile pull = RampAndHold();
  pull.preload = -1.0;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, pull, 0.2e-3), std::invalid_argument);
  o = IndentationFitOptions();
  o.simulation.time_step = 1.0;
  EXPECT_THROW(FitContactStiffnessToDepth(rig, RampAndHold(), 0.2e-3, o), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
