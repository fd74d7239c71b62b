#include "calibrate/design_of_experiments.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>
#include <set>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

namespace tessera {
namespace {

// Column of the product of the given factors' columns.
Eigen::VectorXd ProductColumn(const Eigen::MatrixXd& m, const std::vector<int>& factors) {
  Eigen::VectorXd c = Eigen::VectorXd::Ones(m.rows());
  for (int f : factors) c = c.cwiseProduct(m.col(f));
  return c;
}

TEST(DesignOfExperimentsDesign, ScreeningDesignsAreOrthogonalTwoLevelIn32Runs) {
  for (int k = 1; k <= 16; ++k) {
    SCOPED_TRACE(k);
    const TwoLevelDesign d = ScreeningDesign(k);
    EXPECT_EQ(d.factors, k);
    EXPECT_EQ(d.runs, k <= 5 ? (1 << k) : 32);
    ASSERT_EQ(d.matrix.rows(), d.runs);
    ASSERT_EQ(d.matrix.cols(), k);
    EXPECT_EQ(static_cast<int>(d.generators.size()), std::max(0, k - 5));
    for (int r = 0; r < d.runs; ++r)
      for (int j = 0; j < k; ++j) EXPECT_EQ(std::abs(d.matrix(r, j)), 1.0);
    // Balanced columns, orthogonal to each other: X'X = n I.
    const Eigen::MatrixXd xtx = d.matrix.transpose() * d.matrix;
    EXPECT_TRUE(xtx.isApprox(d.runs * Eigen::MatrixXd::Identity(k, k), 1e-12));
    EXPECT_NEAR(d.matrix.colwise().sum().cwiseAbs().maxCoeff(), 0.0, 1e-12);
    // No two runs alike.
    std::set<std::vector<double>> rows;
    for (int r = 0; r < d.runs; ++r) {
      std::vector<double> row(k);
      for (int j = 0; j < k; ++j) row[j] = d.matrix(r, j);
      rows.insert(row);
    }
    EXPECT_EQ(static_cast<int>(rows.size()), d.runs);
  }
}

TEST(DesignOfExperimentsDesign, ScreeningDesignsAreResolutionIV) {
  for (int k = 6; k <= 16; ++k) {
    SCOPED_TRACE(k);
    const TwoLevelDesign d = ScreeningDesign(k);
    // Defining relation: 2^p - 1 words, each a product of columns equal to +1.
    const std::vector<std::vector<int>> words = DefiningRelation(d);
    EXPECT_EQ(static_cast<int>(words.size()), (1 << (k - 5)) - 1);
    int shortest = 100;
    for (const std::vector<int>& w : words) {
      shortest = std::min<int>(shortest, static_cast<int>(w.size()));
      EXPECT_TRUE(ProductColumn(d.matrix, w).isApprox(Eigen::VectorXd::Ones(32)));
    }
    EXPECT_EQ(shortest, k == 6 ? 6 : 4);
    EXPECT_EQ(d.resolution, shortest);
    EXPECT_EQ(Resolution(d), shortest);
    // Directly on the columns: every main effect is orthogonal to (so
    // unaliased with) every other main effect and every two-factor
    // interaction; for k >= 7 some two-factor interactions are aliased with
    // each other (resolution IV, not V).
    bool aliased_2fi = false;
    std::vector<Eigen::VectorXd> two_fi;
    for (int a = 0; a < k; ++a)
      for (int b = a + 1; b < k; ++b) two_fi.push_back(ProductColumn(d.matrix, {a, b}));
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j)
        if (j != i) {
          EXPECT_EQ(d.matrix.col(i).dot(d.matrix.col(j)), 0.0);
        }
      for (const Eigen::VectorXd& c : two_fi) EXPECT_EQ(d.matrix.col(i).dot(c), 0.0) << i;
    }
    for (size_t a = 0; a < two_fi.size(); ++a)
      for (size_t b = a + 1; b < two_fi.size(); ++b)
        if (std::abs(two_fi[a].dot(two_fi[b])) == 32.0) aliased_2fi = true;
    EXPECT_EQ(aliased_2fi, k >= 7);
  }
}

TEST(DesignOfExperimentsDesign, TwelveFactorDesignUsesTheTabulatedGenerators) {
  const TwoLevelDesign d = ScreeningDesign(12);
  EXPECT_EQ(d.name, "2^(12-7) IV");
  const std::vector<std::string> expected = {"F=ABC", "G=ABD", "H=ABE", "J=ACD",
                                             "K=ACE", "L=ADE", "M=BCD"};
  EXPECT_EQ(d.generators, expected);
  // F = ABC, column by column.
  EXPECT_TRUE(d.matrix.col(5).isApprox(ProductColumn(d.matrix, {0, 1, 2})));
  EXPECT_TRUE(d.matrix.col(11).isApprox(ProductColumn(d.matrix, {1, 2, 3})));
  EXPECT_EQ(ScreeningDesign(5).resolution, 0);
  EXPECT_THROW(ScreeningDesign(0), std::invalid_argument);
  EXPECT_THROW(ScreeningDesign(17), std::invalid_argument);
  EXPECT_EQ(FactorLetter(8), "J");
}

TEST(DesignOfExperimentsDesign, CentralCompositeDesignPointCounts) {
  for (int k = 1; k <= 6; ++k) {
    SCOPED_TRACE(k);
    double alpha = 0.0;
    const Eigen::MatrixXd f = CentralCompositeDesign(k, CcdType::kFaceCentred, 2, &alpha);
    EXPECT_EQ(alpha, 1.0);
    EXPECT_EQ(f.rows(), (1 << k) + 2 * k + 2);
    EXPECT_EQ(f.cols(), k);
    EXPECT_LE(f.cwiseAbs().maxCoeff(), 1.0);
    const Eigen::MatrixXd r = CentralCompositeDesign(k, CcdType::kRotatable, 3, &alpha);
    EXPECT_NEAR(alpha, std::pow(1 << k, 0.25), 1e-15);
    EXPECT_EQ(r.rows(), (1 << k) + 2 * k + 3);
    int axial = 0, center = 0;
    for (int i = 0; i < r.rows(); ++i) {
      const double norm = r.row(i).norm();
      if (norm == 0.0) ++center;
      else if (std::abs(norm - alpha) < 1e-12 && (r.row(i).array() != 0.0).count() == 1) ++axial;
    }
    EXPECT_EQ(center, 3);
    EXPECT_EQ(axial, 2 * k);
  }
  // The 5-factor face-centred CCD of the default options: 32 + 10 + 2.
  EXPECT_EQ(CentralCompositeDesign(5, CcdType::kFaceCentred, 2).rows(), 44);
  // Rotatable: the fourth-moment condition sum x_i^4 = 3 sum x_i^2 x_j^2.
  const Eigen::MatrixXd r = CentralCompositeDesign(3, CcdType::kRotatable, 0);
  const double s4 = r.col(0).array().pow(4).sum();
  const double s22 = (r.col(0).array().square() * r.col(1).array().square()).sum();
  EXPECT_NEAR(s4, 3.0 * s22, 1e-9);
}

TEST(DesignOfExperimentsDesign, CcdCubesAreResolutionVOrthogonalFractions) {
  // Expected runs: the full 2^k up to k = 5, then the tabulated fractions.
  const int runs[] = {0, 2, 4, 8, 16, 32, 32, 64, 64, 128, 128};
  for (int k = 1; k <= 10; ++k) {
    SCOPED_TRACE(k);
    const TwoLevelDesign d = CcdFactorialDesign(k);
    EXPECT_EQ(d.runs, runs[k]);
    ASSERT_EQ(d.matrix.rows(), d.runs);
    // Orthogonal, balanced columns: X'X = n I.
    EXPECT_TRUE((d.matrix.transpose() * d.matrix).isApprox(d.runs * Eigen::MatrixXd::Identity(k, k), 1e-12));
    // Every defining word is a product column equal to +1, and the shortest
    // has >= 5 letters: no two-factor interaction is aliased with a main
    // effect or another two-factor interaction, so the CCD's quadratic
    // model is estimable.
    for (const std::vector<int>& w : DefiningRelation(d))
      EXPECT_TRUE(ProductColumn(d.matrix, w).isApprox(Eigen::VectorXd::Ones(d.runs)));
    if (k > 5) {
      EXPECT_GE(d.resolution, 5);
    }
    // Directly: the columns of the two-factor interactions are orthogonal to
    // each other and to the main effects.
    Eigen::MatrixXd x(d.runs, k + k * (k - 1) / 2);
    x.leftCols(k) = d.matrix;
    int c = k;
    for (int i = 0; i < k; ++i)
      for (int j = i + 1; j < k; ++j) x.col(c++) = d.matrix.col(i).cwiseProduct(d.matrix.col(j));
    const Eigen::MatrixXd xtx = x.transpose() * x;
    EXPECT_TRUE(xtx.isApprox(d.runs * Eigen::MatrixXd::Identity(x.cols(), x.cols()), 1e-12));
  }
  EXPECT_THROW(CcdFactorialDesign(11), std::invalid_argument);
  // The thesis's 155-run CCD: 10 factors on the 2^(10-3) V cube, 20 axial
  // points and 7 centre runs.
  EXPECT_EQ(CentralCompositeDesign(10, CcdType::kFaceCentred, 7, nullptr, CcdFactorial::kResolutionV).rows(), 155);
  // Its quadratic model (66 terms) is determined by the design.
  const Eigen::MatrixXd ccd = CentralCompositeDesign(10, CcdType::kFaceCentred, 7, nullptr,
                                                     CcdFactorial::kResolutionV);
  Eigen::MatrixXd terms(ccd.rows(), QuadraticSurface::NumTerms(10));
  for (int r = 0; r < ccd.rows(); ++r) terms.row(r) = QuadraticSurface::Terms(ccd.row(r).transpose());
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(terms);
  EXPECT_EQ(qr.rank(), QuadraticSurface::NumTerms(10));
}

TEST(DesignOfExperimentsStatistics, IncompleteBetaKnownValues) {
  EXPECT_NEAR(RegularizedIncompleteBeta(1.0, 1.0, 0.3), 0.3, 1e-14);
  EXPECT_NEAR(RegularizedIncompleteBeta(2.5, 1.0, 0.4), std::pow(0.4, 2.5), 1e-14);
  EXPECT_NEAR(RegularizedIncompleteBeta(1.0, 3.0, 0.2), 1.0 - std::pow(0.8, 3.0), 1e-14);
  EXPECT_NEAR(RegularizedIncompleteBeta(7.0, 7.0, 0.5), 0.5, 1e-14);
  // I_x(2, 3) = 6x^2 - 8x^3 + 3x^4.
  const double x = 0.35;
  EXPECT_NEAR(RegularizedIncompleteBeta(2.0, 3.0, x), 6 * x * x - 8 * x * x * x + 3 * std::pow(x, 4), 1e-14);
  // Symmetry I_x(a, b) = 1 - I_{1-x}(b, a).
  EXPECT_NEAR(RegularizedIncompleteBeta(3.3, 0.7, 0.9), 1.0 - RegularizedIncompleteBeta(0.7, 3.3, 0.1), 1e-14);
  EXPECT_EQ(RegularizedIncompleteBeta(2.0, 2.0, 0.0), 0.0);
  EXPECT_EQ(RegularizedIncompleteBeta(2.0, 2.0, 1.0), 1.0);
  EXPECT_THROW(RegularizedIncompleteBeta(0.0, 1.0, 0.5), std::invalid_argument);
}

TEST(DesignOfExperimentsStatistics, StudentTKnownValues) {
  // Tables / R: 2 * pt(-|t|, dof).
  EXPECT_NEAR(StudentTTwoSidedP(2.0, 10), 0.07338803, 1e-7);
  EXPECT_NEAR(StudentTTwoSidedP(-2.0, 10), 0.07338803, 1e-7);
  EXPECT_NEAR(StudentTTwoSidedP(2.228138851986, 10), 0.05, 1e-9);
  EXPECT_NEAR(StudentTTwoSidedP(12.70620473617, 1), 0.05, 1e-9);
  EXPECT_NEAR(StudentTTwoSidedP(2.079613844728, 21), 0.05, 1e-9);
  EXPECT_NEAR(StudentTTwoSidedP(3.169272672617, 10), 0.01, 1e-9);
  EXPECT_NEAR(StudentTTwoSidedP(1.0, 1), 0.5, 1e-14);  // Cauchy: 1 - 2 atan(t) / pi
  EXPECT_NEAR(StudentTTwoSidedP(3.0, 1), 1.0 - 2.0 * std::atan(3.0) / std::acos(-1.0), 1e-14);
  // dof = 2: p = 1 - t / sqrt(t^2 + 2).
  EXPECT_NEAR(StudentTTwoSidedP(1.5, 2), 1.0 - 1.5 / std::sqrt(1.5 * 1.5 + 2.0), 1e-14);
  // Large dof tends to the normal: 1.959964 -> 0.05.
  EXPECT_NEAR(StudentTTwoSidedP(1.959963985, 1e7), 0.05, 1e-6);
  EXPECT_EQ(StudentTTwoSidedP(0.0, 5), 1.0);
  EXPECT_EQ(StudentTTwoSidedP(INFINITY, 5), 0.0);
  EXPECT_NEAR(StudentTCdf(2.0, 10), 1.0 - 0.07338803 / 2, 1e-7);
  EXPECT_NEAR(StudentTCdf(-2.0, 10), 0.07338803 / 2, 1e-7);
  EXPECT_NEAR(StudentTCdf(0.0, 3), 0.5, 1e-15);
}

TEST(DesignOfExperimentsStatistics, MainEffectsMatchHandComputedTTests) {
  // 2^3 full factorial + 2 centre points, y = 1 + 2 A - 0.5 C + a known
  // residual pattern orthogonal to the model.
  TwoLevelDesign d = ScreeningDesign(3);
  Eigen::MatrixXd x(10, 3);
  x.topRows(8) = d.matrix;
  x.bottomRows(2).setZero();
  Eigen::VectorXd e(10);
  e << 0.1, -0.1, -0.1, 0.1, -0.1, 0.1, 0.1, -0.1, 0.05, -0.05;  // ABC column, +-centre
  Eigen::VectorXd y = Eigen::VectorXd::Ones(10) + 2.0 * x.col(0) - 0.5 * x.col(2) + e;
  const MainEffects m = FitMainEffects(x, y);
  ASSERT_TRUE(m.ok);
  EXPECT_EQ(m.dof, 6);
  EXPECT_NEAR(m.coefficients(0), 1.0, 1e-12);
  EXPECT_NEAR(m.coefficients(1), 2.0, 1e-12);
  EXPECT_NEAR(m.coefficients(2), 0.0, 1e-12);
  EXPECT_NEAR(m.coefficients(3), -0.5, 1e-12);
  const double s2 = e.squaredNorm() / 6.0;
  EXPECT_NEAR(m.residual_variance, s2, 1e-14);
  const double se = std::sqrt(s2 / 8.0);  // (X'X)^-1 = 1/8 for a main effect
  EXPECT_NEAR(m.standard_errors(1), se, 1e-12);
  EXPECT_NEAR(m.t(1), 2.0 / se, 1e-9);
  EXPECT_NEAR(m.p(3), StudentTTwoSidedP(-0.5 / se, 6), 1e-12);
  EXPECT_LT(m.p(1), 0.05);
  EXPECT_LT(m.p(3), 0.05);
  EXPECT_NEAR(m.p(2), 1.0, 1e-9);
}

TEST(DesignOfExperimentsStatistics, QuadraticSurfaceRecoversAKnownQuadraticExactly) {
  for (CcdType type : {CcdType::kFaceCentred, CcdType::kRotatable}) {
    const int k = 4;
    const Eigen::MatrixXd x = CentralCompositeDesign(k, type, 2);
    Eigen::VectorXd truth(QuadraticSurface::NumTerms(k));
    for (int i = 0; i < truth.size(); ++i) truth(i) = std::sin(1.0 + 0.7 * i);  // arbitrary
    Eigen::VectorXd y(x.rows());
    for (int r = 0; r < x.rows(); ++r) y(r) = QuadraticSurface::Terms(x.row(r).transpose()).dot(truth);
    QuadraticSurface s;
    std::string error;
    ASSERT_TRUE(FitQuadraticSurface(x, y, &s, &error)) << error;
    EXPECT_LT((s.coefficients - truth).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::VectorXd p = Eigen::VectorXd::LinSpaced(k, -0.3, 0.8);
    EXPECT_NEAR(s.Value(p), QuadraticSurface::Terms(p).dot(truth), 1e-12);
    // Gradient by central differences.
    for (int i = 0; i < k; ++i) {
      Eigen::VectorXd a = p, b = p;
      a(i) += 1e-5;
      b(i) -= 1e-5;
      EXPECT_NEAR(s.Gradient(p)(i), (s.Value(a) - s.Value(b)) / 2e-5, 1e-8);
    }
  }
  // Too few runs: not determined.
  QuadraticSurface s;
  EXPECT_FALSE(FitQuadraticSurface(ScreeningDesign(3).matrix, Eigen::VectorXd::Zero(8), &s));
}

QuadraticSurface MakeSurface(const Eigen::MatrixXd& h, const Eigen::VectorXd& g, double c) {
  const int k = static_cast<int>(g.size());
  QuadraticSurface s;
  s.k = k;
  s.coefficients.resize(QuadraticSurface::NumTerms(k));
  int n = 0;
  s.coefficients(n++) = c;
  for (int i = 0; i < k; ++i) s.coefficients(n++) = g(i);
  for (int i = 0; i < k; ++i) s.coefficients(n++) = 0.5 * h(i, i);
  for (int i = 0; i < k; ++i)
    for (int j = i + 1; j < k; ++j) s.coefficients(n++) = h(i, j);
  return s;
}

TEST(DesignOfExperimentsStatistics, QuadraticMinimumOnTheBox) {
  Eigen::Matrix2d h;
  h << 2.0, 0.5, 0.5, 1.0;
  const Eigen::Vector2d lo(-1, -1), hi(1, 1);
  // Interior minimum: -H^-1 g.
  const Eigen::Vector2d xm(0.3, -0.4);
  bool stationary = false;
  Eigen::VectorXd x = MinimizeQuadraticOnBox(MakeSurface(h, -h * xm, 0.0), lo, hi, Eigen::Vector2d(1, 1), &stationary);
  EXPECT_TRUE(stationary);
  EXPECT_LT((x - xm).norm(), 1e-12);
  // Outside: the constrained minimum (KKT) of this convex quadratic, checked
  // against a fine grid.
  const Eigen::Vector2d far(2.5, 0.2);
  const QuadraticSurface s = MakeSurface(h, -h * far, 0.0);
  x = MinimizeQuadraticOnBox(s, lo, hi, Eigen::Vector2d(0, 0), &stationary);
  EXPECT_FALSE(stationary);
  double best = INFINITY;
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) best = std::min(best, s.Value(Eigen::Vector2d(-1 + i / 200.0, -1 + j / 200.0)));
  EXPECT_NEAR(x(0), 1.0, 1e-12);
  EXPECT_LE(s.Value(x), best + 1e-9);
  // Saddle: a corner or edge point, no worse than the start or any corner.
  Eigen::Matrix2d saddle;
  saddle << 2.0, 0.0, 0.0, -1.0;
  const QuadraticSurface t = MakeSurface(saddle, Eigen::Vector2d(0.2, 0.1), 0.0);
  x = MinimizeQuadraticOnBox(t, lo, hi, Eigen::Vector2d(0, 0), &stationary);
  EXPECT_FALSE(stationary);
  EXPECT_NEAR(std::abs(x(1)), 1.0, 1e-12);
  EXPECT_NEAR(x(0), -0.1, 1e-12);
}

// A cheap analytic stand-in for the specimen: an RMS-like response with a
// floor of 0.1, minimum at `m`, mildly coupled.
struct ShiftedQuadratic {
  std::vector<double> m, w;
  double floor = 0.1;
  double operator()(const std::vector<double>& u) const {
    double s = floor;
    for (size_t i = 0; i < u.size(); ++i) s += w[i] * (u[i] - m[i]) * (u[i] - m[i]);
    for (size_t i = 0; i + 1 < u.size(); ++i) s += 0.05 * (u[i] - m[i]) * (u[i + 1] - m[i + 1]);
    return s;
  }
};

TEST(DesignOfExperimentsLoop, ConvergesOnAShiftedQuadraticAndStopsByTheFivePercentRule) {
  for (int n : {6, 8, 12}) {
    SCOPED_TRACE(n);
    ShiftedQuadratic f;
    DoeProblem p;
    for (int i = 0; i < n; ++i) {
      f.m.push_back(0.6 * std::sin(1.3 * i + 0.4));  // within about one half-width
      f.w.push_back(1.0 + 0.5 * (i % 3));
      p.start.push_back(0.0);
      p.lower.push_back(-5.0);
      p.upper.push_back(5.0);
      p.half_width.push_back(0.5);
      p.names.push_back("x" + std::to_string(i));
    }
    std::atomic<long> calls{0};
    DoeOptions o;
    o.max_rounds = 10;
    std::vector<std::string> stages;
    o.progress = [&](int, const std::string& stage, long, double) { stages.push_back(stage); };
    const DoeResult r = RunDoe(
        [&](const std::vector<double>& u) {
          ++calls;
          return f(u);
        },
        p, o);
    ASSERT_FALSE(r.rounds.empty());
    EXPECT_EQ(r.termination, DoeTermination::kConverged) << r.message;
    EXPECT_LT(r.rounds.back().improvement, 0.05);
    for (size_t i = 0; i + 1 < r.rounds.size(); ++i) EXPECT_GE(r.rounds[i].improvement, 0.05);
    EXPECT_EQ(r.evaluations, calls.load());
    EXPECT_EQ(r.failures, 0);
    EXPECT_GT(r.repeated, 0);  // the replicated centre points
    EXPECT_DOUBLE_EQ(r.initial_response, f(p.start));
    EXPECT_DOUBLE_EQ(r.final_response, f(r.final_unknowns));
    // Near the minimum: most of the excess removed.
    const double excess0 = r.initial_response - f.floor, excess = r.final_response - f.floor;
    EXPECT_LT(excess, 0.1 * excess0) << r.initial_response << " -> " << r.final_response;
    // Round bookkeeping.
    long evaluations = 1;  // the start
    for (const DoeRound& round : r.rounds) {
      EXPECT_EQ(round.screening_runs, (n <= 5 ? (1 << n) : 32) + o.center_points);
      EXPECT_EQ(static_cast<int>(round.effects.size()), n);
      EXPECT_GE(round.ccd_factors.size(), 1u);
      EXPECT_LE(static_cast<int>(round.ccd_factors.size()), o.max_ccd_factors);
      const int kc = static_cast<int>(round.ccd_factors.size());
      EXPECT_EQ(round.ccd_runs, (1 << kc) + 2 * kc + o.ccd_center_points);
      EXPECT_TRUE(round.surface_ok);
      EXPECT_LE(round.rms_after, round.rms_before);
      evaluations += round.evaluations;
    }
    EXPECT_EQ(evaluations, r.evaluations);
    // Rounds after the first reuse the carried centre: at most
    // screening + CCD + optimum new points each.
    EXPECT_GE(stages.size(), 4u);
    EXPECT_EQ(stages.front(), "start");
    // The first round's screening finds the factors with the largest offsets
    // significant.
    const DoeRound& first = r.rounds.front();
    int strongest = 0;
    for (int i = 1; i < n; ++i)
      if (std::abs(f.w[i] * f.m[i]) > std::abs(f.w[strongest] * f.m[strongest])) strongest = i;
    EXPECT_TRUE(first.effects[strongest].significant);
    EXPECT_EQ(first.ccd_factors.front(), strongest);
  }
}

TEST(DesignOfExperimentsLoop, DeterministicAcrossThreadCounts) {
  ShiftedQuadratic f;
  DoeProblem p;
  for (int i = 0; i < 7; ++i) {
    f.m.push_back(0.4 * std::cos(0.9 * i));
    f.w.push_back(1.0);
    p.start.push_back(0.1);
    p.lower.push_back(-0.5);  // some design points clamp at the bounds
    p.upper.push_back(1.0);
    p.half_width.push_back(0.5);
  }
  DoeOptions o;
  o.threads = 1;
  const DoeResult a = RunDoe(f, p, o);
  o.threads = 3;
  const DoeResult b = RunDoe(f, p, o);
  EXPECT_EQ(a.final_unknowns, b.final_unknowns);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.rounds.size(), b.rounds.size());
  for (double v : a.final_unknowns) {
    EXPECT_GE(v, -0.5);
    EXPECT_LE(v, 1.0);
  }
}

TEST(DesignOfExperimentsLoop, FailuresArePenalisedCountedAndNeverChosen) {
  // Fails (NaN, or throws) in the corner u0 > 0.3, u1 > 0.3 (a quarter of
  // the screening runs); the minimum (u0 = 0.6, u1 = 0.5) is inside it, so
  // the DOE must stop short of it.
  ShiftedQuadratic f;
  DoeProblem p;
  for (int i = 0; i < 6; ++i) {
    f.m.push_back(i == 0 ? 0.6 : i == 1 ? 0.5 : -0.4);
    f.w.push_back(1.0);
    p.start.push_back(0.0);
    p.lower.push_back(-2.0);
    p.upper.push_back(2.0);
    p.half_width.push_back(0.5);
  }
  DoeOptions o;
  o.failure_penalty = 5.0;
  const DoeResult r = RunDoe(
      [&](const std::vector<double>& u) {
        if (u[0] > 0.3 && u[1] > 0.3 && u[2] > 0.0) throw std::runtime_error("unstable");
        return u[0] > 0.3 && u[1] > 0.3 ? NAN : f(u);
      },
      p, o);
  EXPECT_GT(r.failures, 0);
  EXPECT_FALSE(r.final_unknowns[0] > 0.3 && r.final_unknowns[1] > 0.3);
  EXPECT_TRUE(std::isfinite(r.final_response));
  EXPECT_LT(r.final_response, r.initial_response);
  long failures = 0;
  for (const DoeRound& round : r.rounds) failures += round.failures;
  EXPECT_EQ(failures, r.failures);
}

TEST(DesignOfExperimentsLoop, ThesisFirstRoundRunsTheCcdOnTheNamedFactors) {
  // Twelve unknowns named as RunThesisDoe names them; the response is a
  // shifted quadratic, so round 1's 10-factor CCD (128 + 20 + 1 distinct
  // centre) recovers its minimum in those 10 factors exactly.
  const std::vector<std::string> names = {"k_theta", "k_theta_r", "k_theta_z", "k_r",
                                          "k_rz",    "k_z",       "t_theta",   "t_r",
                                          "t_z",     "toe_half_length", "damping_ratio",
                                          "initial_displacement:a"};
  ShiftedQuadratic f;
  DoeProblem p;
  for (int i = 0; i < 12; ++i) {
    f.m.push_back(0.3 * std::cos(0.7 * i));
    f.w.push_back(1.0);
    p.start.push_back(0.0);
    p.lower.push_back(-5.0);
    p.upper.push_back(5.0);
    p.half_width.push_back(0.5);
    p.names.push_back(names[i]);
  }
  DoeOptions o = DoeOptions::Thesis();
  o.max_rounds = 1;
  std::atomic<long> calls{0};
  const DoeResult r = RunDoe([&](const std::vector<double>& u) { ++calls; return f(u); }, p, o);
  ASSERT_EQ(r.rounds.size(), 1u);
  const DoeRound& round = r.rounds[0];
  ASSERT_EQ(round.ccd_factors.size(), 10u);
  for (int j = 0; j < 10; ++j) EXPECT_EQ(p.names[round.ccd_factors[j]], o.first_ccd_factors[j]);
  EXPECT_EQ(round.ccd_runs, 155);
  // Distinct simulations: start 1, screening 32 (+ the centre again), CCD
  // 128 + 20 (its 7 centre runs repeat the start), the predicted optimum 1.
  EXPECT_EQ(r.evaluations, 1 + 32 + 148 + 1);
  EXPECT_EQ(calls.load(), r.evaluations);
  EXPECT_TRUE(round.surface_ok);
  ASSERT_EQ(round.surface_optimum.size(), 12u);
  // The surface is the response itself in the CCD factors (a quadratic is
  // fitted exactly by a resolution-V CCD), the other two held at the
  // centre u_o = 0. f = floor + (u - m)^T H (u - m) / 2 with H = 2 on the
  // diagonal and 0.05 beside it, so the restricted minimum solves
  //     H_cc (u_c - m_c) + H_co (0 - m_o) = 0,  u_c = m_c + H_cc^-1 H_co m_o,
  // which differs from m_c by up to 0.0087, inside the cube |u| <= 0.5.
  // Exact but for the least-squares fit's rounding (measured 8e-16).
  constexpr double kTolerance = 1e-10;
  const std::vector<int>& c = round.ccd_factors;
  std::vector<int> held;
  for (int i = 0; i < 12; ++i)
    if (std::find(c.begin(), c.end(), i) == c.end()) held.push_back(i);
  ASSERT_EQ(held.size(), 2u);
  auto hessian = [](int i, int j) { return i == j ? 2.0 : (std::abs(i - j) == 1 ? 0.05 : 0.0); };
  Eigen::MatrixXd H_cc(10, 10), H_co(10, 2);
  Eigen::VectorXd m_c(10), m_o(2);
  for (int a = 0; a < 10; ++a) {
    m_c(a) = f.m[c[a]];
    for (int b = 0; b < 10; ++b) H_cc(a, b) = hessian(c[a], c[b]);
    for (int b = 0; b < 2; ++b) H_co(a, b) = hessian(c[a], held[b]);
  }
  for (int b = 0; b < 2; ++b) m_o(b) = f.m[held[b]];
  const Eigen::VectorXd u_c = m_c + H_cc.ldlt().solve(H_co * m_o);
  EXPECT_GT((u_c - m_c).cwiseAbs().maxCoeff(), 1e-3);  // the coupling is seen
  for (int j = 0; j < 10; ++j)
    EXPECT_NEAR(round.surface_optimum[c[j]], u_c(j), kTolerance) << names[c[j]];
  EXPECT_NE(round.ccd_design.find("2^(10-3) V"), std::string::npos) << round.ccd_design;

  // Later rounds: 4 screened factors plus the damping ratio.
  o.max_rounds = 2;
  o.min_improvement = 0.0;  // never stop by the 5 % rule here
  const DoeResult r2 = RunDoe(f, p, o);
  ASSERT_EQ(r2.rounds.size(), 2u);
  EXPECT_LE(r2.rounds[1].ccd_factors.size(), 5u);
  EXPECT_EQ(p.names[r2.rounds[1].ccd_factors.front()], "damping_ratio");
  o.first_ccd_factors = {"k_theta", "nope"};
  EXPECT_THROW(RunDoe(f, p, o), std::invalid_argument);
}

TEST(DesignOfExperimentsLoop, AlwaysIncludeAndValidation) {
  ShiftedQuadratic f;
  DoeProblem p;
  for (int i = 0; i < 6; ++i) {
    f.m.push_back(i == 5 ? 0.0 : 0.5);  // x5 has no effect at the start
    f.w.push_back(1.0);
    p.start.push_back(0.0);
    p.lower.push_back(-1.0);
    p.upper.push_back(1.0);
    p.half_width.push_back(0.5);
    p.names.push_back(i == 5 ? "damping_ratio" : "k" + std::to_string(i));
  }
  DoeOptions o;
  o.always_include = {"damping_ratio"};
  o.max_rounds = 1;
  const DoeResult r = RunDoe(f, p, o);
  ASSERT_EQ(r.rounds.size(), 1u);
  EXPECT_EQ(r.rounds[0].ccd_factors.front(), 5);
  EXPECT_FALSE(r.rounds[0].effects[5].significant);
  EXPECT_EQ(r.termination, DoeTermination::kMaxRounds);

  o.always_include = {"nope"};
  EXPECT_THROW(RunDoe(f, p, o), std::invalid_argument);
  o.always_include.clear();
  o.max_rounds = 0;
  EXPECT_THROW(RunDoe(f, p, o), std::invalid_argument);
  o.max_rounds = 4;
  DoeProblem big = p;
  big.start.assign(17, 0.0);
  big.lower.assign(17, -1.0);
  big.upper.assign(17, 1.0);
  big.half_width.assign(17, 0.5);
  big.names.clear();
  EXPECT_THROW(RunDoe(f, big, o), std::invalid_argument);
  DoeProblem outside = p;
  outside.start[0] = 3.0;
  EXPECT_THROW(RunDoe(f, outside, o), std::invalid_argument);
  // A start that cannot be evaluated.
  const DoeResult failed = RunDoe([](const std::vector<double>&) { return NAN; }, p, o);
  EXPECT_EQ(failed.termination, DoeTermination::kFailed);
  EXPECT_EQ(failed.evaluations, 1);
}

}  // namespace
}  // namespace tessera
