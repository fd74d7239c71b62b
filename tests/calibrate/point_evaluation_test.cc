#include "calibrate/point_evaluation.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// The CI twin (tests/testing/ci_twin.h: 9 segments, a 10 s sine and a
// 5 s ramp), synthesized once; the objective holds both trials (role ""),
// as a joint fit's does, so a point has two trials to simulate.
class PointEvaluationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() /
                         ("tessera_point_evaluation." + std::to_string(::getpid())));
    ASSERT_TRUE(testing::SynthesizeCiTwin(*root_, 11).ok);
    prepared_ = new PreparedSpecimen(
        PrepareSpecimen(LoadSpecimenYaml((*root_ / "out" / "twin.yaml").string())));
    objective_ = new SpecimenObjective(*prepared_, "", RigOptions{});
    ASSERT_EQ(objective_->num_trials(), 2);
  }
  static void TearDownTestSuite() {
    delete objective_;
    delete prepared_;
    fs::remove_all(*root_);
    delete root_;
  }
  // Every parameter free: 11 tissue unknowns, then the sine's and the
  // ramp's iDisp (unknowns 11 and 12). stiffness_factor_above: the upper
  // bound of every stiffness, start x factor.
  static ParameterVector Parameters(double stiffness_factor_above = 30.0) {
    ParameterBounds bounds;
    bounds.stiffness_factor_above = stiffness_factor_above;
    return ParameterVector(SelectParameterSet(prepared_->description, "initial"),
                           {"twin-sine", "twin-ramp"}, {}, bounds);
  }
  // Residuals at u from one SpecimenObjective::Evaluate (both trials).
  static bool Evaluate(const ParameterVector& parameters, const std::vector<double>& u,
                       std::vector<double>* r) {
    ParameterVector p = parameters;
    p.SetFreeUnknowns(u.data());
    r->assign(objective_->num_residuals(), 0.0);
    return objective_->Evaluate(p.Tissue(), p.Idisp(), r->data(), nullptr);
  }
  static fs::path* root_;
  static PreparedSpecimen* prepared_;
  static SpecimenObjective* objective_;
};
fs::path* PointEvaluationTest::root_ = nullptr;
PreparedSpecimen* PointEvaluationTest::prepared_ = nullptr;
SpecimenObjective* PointEvaluationTest::objective_ = nullptr;

constexpr int kSineIdisp = 11, kRampIdisp = 12;  // unknowns of Parameters()

TEST_F(PointEvaluationTest, AnIdispProbeSimulatesOnlyItsTrialWithEvaluatesResidualsToTheBit) {
  const ParameterVector parameters = Parameters();
  ASSERT_EQ(parameters.num_free(), 13);
  const std::vector<double> u = parameters.FreeUnknowns();
  // A finite-difference Jacobian's probes: the point, a tissue probe
  // (K_theta + 1 %) and each trial's iDisp probe (+- 10 um).
  std::vector<std::vector<double>> points(4, u);
  points[1][0] += 0.01;
  points[2][kSineIdisp] += 0.01;
  points[3][kRampIdisp] -= 0.01;
  std::vector<std::vector<double>> r;
  std::vector<char> ok;
  const long before = objective_->simulations();
  EvaluateAtPoints(*objective_, parameters, points, 0, false, 2, &r, &ok);
  // Both trials of the point and of the tissue probe, one of each iDisp
  // probe: 2 + 2 + 1 + 1, where one Evaluate per point takes 8.
  EXPECT_EQ(objective_->simulations() - before, 6);
  ASSERT_EQ(r.size(), 4u);
  for (int p = 0; p < 4; ++p) {
    ASSERT_TRUE(ok[p]) << p;
    std::vector<double> expected;
    ASSERT_TRUE(Evaluate(parameters, points[p], &expected));
    // Bit for bit: a copied trial's residuals are the reference's, and a
    // simulation is a function of its inputs.
    ASSERT_EQ(r[p].size(), expected.size());
    for (size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(r[p][i], expected[i]) << p << " " << i;
  }
  // The probes' columns: the ramp's rows of the sine's iDisp column are
  // exactly zero, and its sine rows are not (iDisp shifts the curve).
  const ObjectiveTrial& sine = objective_->trials()[0];
  const ObjectiveTrial& ramp = objective_->trials()[1];
  for (int i = 0; i < ramp.residual_count; ++i)
    ASSERT_EQ(r[2][ramp.residual_offset + i], r[0][ramp.residual_offset + i]);
  EXPECT_NE(r[2][sine.residual_offset], r[0][sine.residual_offset]);
}

TEST_F(PointEvaluationTest, AKnownReferenceIsNotSimulated) {
  const ParameterVector parameters = Parameters();
  const std::vector<double> u = parameters.FreeUnknowns();
  std::vector<double> at_u;
  ASSERT_TRUE(Evaluate(parameters, u, &at_u));
  std::vector<std::vector<double>> points{u, u};
  points[1][kRampIdisp] += 0.01;
  std::vector<std::vector<double>> r{at_u};
  std::vector<char> ok;
  const long before = objective_->simulations();
  EvaluateAtPoints(*objective_, parameters, points, 0, true, 2, &r, &ok);
  EXPECT_EQ(objective_->simulations() - before, 1);  // the ramp of the probe
  EXPECT_TRUE(ok[0] && ok[1]);
  EXPECT_EQ(r[0], at_u);  // kept as given
  std::vector<double> expected;
  ASSERT_TRUE(Evaluate(parameters, points[1], &expected));
  EXPECT_EQ(r[1], expected);
}

TEST_F(PointEvaluationTest, WithoutAReferenceEveryPairRuns) {
  const ParameterVector parameters = Parameters();
  const std::vector<double> u = parameters.FreeUnknowns();
  // Two equal points: with no reference neither copies the other.
  const std::vector<std::vector<double>> points{u, u};
  std::vector<std::vector<double>> r;
  std::vector<char> ok;
  const long before = objective_->simulations();
  EvaluateAtPoints(*objective_, parameters, points, -1, false, 2, &r, &ok);
  EXPECT_EQ(objective_->simulations() - before, 4);
  EXPECT_TRUE(ok[0] && ok[1]);
  EXPECT_EQ(r[0], r[1]);
}

TEST_F(PointEvaluationTest, AFailedTrialFailsItsPointAndEveryPointThatCopiesIt) {
  // K_theta_r x 1000 (bounds widened to allow it): 2250 N/mm against
  // sqrt(K_theta K_r) = sqrt(960 x 55.6) = 231 N/mm, so the translational
  // block is indefinite and no trial is simulated (FieldElementParameters::
  // IsValid).
  const ParameterVector parameters = Parameters(1000.0);
  const std::vector<double> u = parameters.FreeUnknowns();
  std::vector<std::vector<double>> points(3, u);
  for (auto& p : points) p[1] += std::log(1000.0);  // k_theta_r, the second tissue unknown
  points[1][kSineIdisp] += 0.01;  // copies the reference's ramp: fails with it
  points[2] = u;                  // a valid point
  std::vector<std::vector<double>> r;
  std::vector<char> ok;
  const long before = objective_->simulations();
  EvaluateAtPoints(*objective_, parameters, points, 0, false, 2, &r, &ok);
  EXPECT_FALSE(ok[0]);
  EXPECT_FALSE(ok[1]);
  EXPECT_TRUE(ok[2]);
  EXPECT_EQ(objective_->simulations() - before, 2);  // the valid point's two trials
}

TEST_F(PointEvaluationTest, RejectsAReferenceOutOfRangeOrOfTheWrongSize) {
  const ParameterVector parameters = Parameters();
  const std::vector<std::vector<double>> points{parameters.FreeUnknowns()};
  std::vector<std::vector<double>> r;
  std::vector<char> ok;
  EXPECT_THROW(EvaluateAtPoints(*objective_, parameters, points, 1, false, 1, &r, &ok),
               std::invalid_argument);
  EXPECT_THROW(EvaluateAtPoints(*objective_, parameters, points, -1, true, 1, &r, &ok),
               std::invalid_argument);
  r = {std::vector<double>(3)};
  EXPECT_THROW(EvaluateAtPoints(*objective_, parameters, points, 0, true, 1, &r, &ok),
               std::invalid_argument);
}

TEST(SameTrialInputsTest, EveryTissueValueAndTheIdispMatter) {
  const FieldElementParameters a;
  EXPECT_TRUE(SameTrialInputs(a, 1e-4, a, 1e-4));
  EXPECT_FALSE(SameTrialInputs(a, 1e-4, a, std::nextafter(1e-4, 1.0)));
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    auto values = a.ToArray();
    values[i] = std::nextafter(values[i], 1e9);
    EXPECT_FALSE(SameTrialInputs(a, 0.0, FieldElementParameters::FromArray(values), 0.0)) << i;
  }
}

}  // namespace
}  // namespace tessera
