#include "calibrate/idisp_projection.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibrate/specimen_objective.h"
#include "engine/units.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// Rounding of sums of a few hundred values of order 1 mm.
constexpr double kRounding = 1e-12;

double SumOfSquares(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return s;
}

TEST(ProjectTrialResidualsTest, ShiftsToTheBestOffsetInsideTheBounds) {
  // r_i = a_i + c with mean(a) = 0: at the iDisp d_s = 0.3 mm the mean
  // residual is c = 0.25 mm, so the best iDisp is d* = d_s - c = 0.05 mm and
  // the projected residuals are a_i, of zero mean.
  const std::vector<double> a = {0.1, -0.2, 0.05, 0.15, -0.1};
  std::vector<double> r;
  for (double v : a) r.push_back(v + 0.25);
  const ProjectedIdisp p = ProjectTrialResiduals(0.3, -2.0, 2.0, static_cast<int>(r.size()), r.data());
  EXPECT_NEAR(p.idisp, 0.05, kRounding);
  EXPECT_FALSE(p.clamped);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(r[i], a[i], kRounding);
}

TEST(ProjectTrialResidualsTest, NoOtherIdispGivesALowerSumOfSquares) {
  // The sum of squares of r + delta is |r|^2 + 2 delta sum(r) + m delta^2,
  // a parabola in delta with its minimum at delta = -mean(r): the
  // projection's. Any other iDisp d (residuals r* + (d - d*)) is higher by
  // m (d - d*)^2.
  std::vector<double> r = {0.4, 0.1, -0.3, 0.8, 0.2, 0.05};
  const double m = static_cast<double>(r.size());
  const double d_s = -0.1;
  std::vector<double> projected = r;
  const ProjectedIdisp p = ProjectTrialResiduals(d_s, -2.0, 2.0, 6, projected.data());
  const double best = SumOfSquares(projected);
  for (double d : {-1.0, -0.3, p.idisp - 1e-3, p.idisp + 1e-3, 0.5, 1.7}) {
    std::vector<double> other = r;
    for (double& v : other) v += d - d_s;
    EXPECT_NEAR(SumOfSquares(other), best + m * (d - p.idisp) * (d - p.idisp), 1e-12);
    EXPECT_GT(SumOfSquares(other), best);
  }
}

TEST(ProjectTrialResidualsTest, ClampsTheOffsetToItsBounds) {
  // Mean residual -3 mm at d_s = 0: the unconstrained best iDisp, 3 mm, is
  // beyond the upper bound 2 mm, so d* = 2 mm and every residual moves by
  // +2 mm (mean -1 mm left: the bound holds the curve short).
  std::vector<double> r = {-3.5, -2.5, -3.0};
  const ProjectedIdisp p = ProjectTrialResiduals(0.0, -2.0, 2.0, 3, r.data());
  EXPECT_DOUBLE_EQ(p.idisp, 2.0);
  EXPECT_TRUE(p.clamped);
  EXPECT_NEAR(r[0], -1.5, kRounding);
  EXPECT_NEAR(r[1], -0.5, kRounding);
  EXPECT_NEAR(r[2], -1.0, kRounding);
}

TEST(ProjectTrialResidualsTest, LeavesFailedAndEmptyTrialsAlone) {
  std::vector<double> r = {0.1, std::numeric_limits<double>::quiet_NaN(), 0.3};
  const ProjectedIdisp p = ProjectTrialResiduals(0.2, -2.0, 2.0, 3, r.data());
  EXPECT_DOUBLE_EQ(p.idisp, 0.2);
  EXPECT_FALSE(p.clamped);
  EXPECT_DOUBLE_EQ(r[0], 0.1);
  EXPECT_DOUBLE_EQ(r[2], 0.3);
  const ProjectedIdisp none = ProjectTrialResiduals(0.2, -2.0, 2.0, 0, nullptr);
  EXPECT_DOUBLE_EQ(none.idisp, 0.2);
  EXPECT_THROW(ProjectTrialResiduals(0.0, 1.0, -1.0, 3, r.data()), std::invalid_argument);
}

TEST(ProjectTrialJacobianTest, IsTheDerivativeOfTheProjectedResiduals) {
  // Residuals affine in two unknowns, r(x) = b + A x, simulated at d_s. The
  // projected residuals are r(x) - mean(r(x)) (unclamped), whose derivative
  // is A with each column's mean removed; a forward difference of the
  // projected residuals (exact for an affine r, to rounding over the step
  // 1e-3: kDifference) must equal ProjectTrialJacobian's.
  constexpr double kDifference = 1e-9;
  const int m = 4, n = 2;
  const double A[m][n] = {{1.0, 0.5}, {2.0, -0.5}, {0.5, 0.25}, {-1.0, 1.5}};
  const double b[m] = {0.3, -0.2, 0.1, 0.05};
  auto residuals = [&](const double* x, std::vector<double>* r) {
    r->resize(m);
    for (int i = 0; i < m; ++i) (*r)[i] = b[i] + A[i][0] * x[0] + A[i][1] * x[1];
  };
  const double x0[n] = {0.2, -0.1};
  std::vector<double> r0;
  residuals(x0, &r0);
  const ProjectedIdisp p0 = ProjectTrialResiduals(0.0, -2.0, 2.0, m, r0.data());
  ASSERT_FALSE(p0.clamped);
  std::vector<double> jacobian(m * n);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < n; ++k) jacobian[i * n + k] = A[i][k];
  ProjectTrialJacobian(p0, m, n, jacobian.data());
  const double h = 1e-3;
  for (int k = 0; k < n; ++k) {
    double x[n] = {x0[0], x0[1]};
    x[k] += h;
    std::vector<double> r;
    residuals(x, &r);
    ProjectTrialResiduals(0.0, -2.0, 2.0, m, r.data());
    double column_sum = 0.0;
    for (int i = 0; i < m; ++i) {
      EXPECT_NEAR((r[i] - r0[i]) / h, jacobian[i * n + k], kDifference) << i << ", " << k;
      column_sum += jacobian[i * n + k];
    }
    // A projected column moves the curve without moving its mean.
    EXPECT_NEAR(column_sum, 0.0, kRounding);
  }
  // Clamped: the iDisp is fixed at its bound, so the derivative is A's.
  ProjectedIdisp clamped = p0;
  clamped.clamped = true;
  std::vector<double> unchanged(m * n, 1.0);
  ProjectTrialJacobian(clamped, m, n, unchanged.data());
  for (double v : unchanged) EXPECT_EQ(v, 1.0);
}

// The law the projection rests on, on the CI twin (tests/testing/ci_twin.h):
// under force control a rigid shift of the vises shifts the whole rig, so a
// trial simulated with iDisp d + delta has the residuals of d, each moved by
// delta. Measured on the shipped specimens, an iDisp's finite-difference
// column is 1 +- 4e-6 (docs/benchmarks.md); kShiftLaw allows 1e-4 mm per
// mm of shift: far below the surviving noise (0.002 mm) a projection
// leaves.
TEST(IdispProjectionLawTest, AnIdispShiftMovesEveryResidualByTheShift) {
  constexpr double kShiftLaw = 1e-4;
  const fs::path root = fs::temp_directory_path() / ("tessera_idisp_projection." + std::to_string(::getpid()));
  ASSERT_TRUE(testing::SynthesizeCiTwin(root, 11).ok);
  const PreparedSpecimen prepared =
      PrepareSpecimen(LoadSpecimenYaml((root / "out" / "twin.yaml").string()));
  const SpecimenObjective objective(prepared, "", RigOptions{});
  const FieldElementParameters tissue = SelectParameterSet(prepared.description, "initial").tissue;
  for (int t = 0; t < objective.num_trials(); ++t) {
    const int m = objective.trials()[t].residual_count;
    std::vector<double> r0(m), r1(m);
    TrialEvaluation ev;
    const double d0 = units::MmToM(-0.1), delta_mm = 0.6;
    ASSERT_TRUE(objective.EvaluateTrial(t, tissue, d0, nullptr, r0.data(), nullptr, &ev)) << ev.message;
    ASSERT_TRUE(objective.EvaluateTrial(t, tissue, d0 + units::MmToM(delta_mm), nullptr, r1.data(), nullptr, &ev))
        << ev.message;
    double worst = 0.0;
    for (int i = 0; i < m; ++i) worst = std::max(worst, std::abs(r1[i] - r0[i] - delta_mm));
    EXPECT_LT(worst, kShiftLaw * delta_mm) << objective.trials()[t].description->name;
    // So the projection from either simulation gives the same iDisp and
    // the same residuals.
    std::vector<double> p0 = r0, p1 = r1;
    const ProjectedIdisp a = ProjectTrialResiduals(-0.1, -2.0, 2.0, m, p0.data());
    const ProjectedIdisp b = ProjectTrialResiduals(-0.1 + delta_mm, -2.0, 2.0, m, p1.data());
    EXPECT_NEAR(a.idisp, b.idisp, kShiftLaw * delta_mm);
    for (int i = 0; i < m; ++i) EXPECT_NEAR(p0[i], p1[i], 2.0 * kShiftLaw * delta_mm);
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace tessera
