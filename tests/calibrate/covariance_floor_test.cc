#include "calibrate/covariance_floor.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr double kCondition = 1e-14;  // fit.cc's min_reciprocal_condition_number
constexpr double kRelativeTolerance = 1e-9;

// Residuals r = J u (m x 2), the Jacobian fixed: what the fit hands
// ceres::Covariance at the optimum.
class LinearCost : public ceres::SizedCostFunction<3, 2> {
 public:
  explicit LinearCost(const Eigen::Matrix<double, 3, 2>& J) : J_(J) {}
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    const Eigen::Vector2d u(x[0][0], x[0][1]);
    Eigen::Map<Eigen::Vector3d> out(r);
    out = J_ * u;
    if (jac != nullptr && jac[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 2, Eigen::RowMajor>> jm(jac[0]);
      jm = J_;
    }
    return true;
  }

 private:
  Eigen::Matrix<double, 3, 2> J_;
};

// Ceres's DENSE_SVD covariance of u for J, as fit.cc computes it.
Eigen::Matrix2d CeresCovariance(const Eigen::Matrix<double, 3, 2>& J) {
  double u[2] = {0.0, 0.0};
  ceres::Problem problem;
  problem.AddResidualBlock(new LinearCost(J), nullptr, u);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = kCondition;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{u, u}};
  EXPECT_TRUE(covariance.Compute(blocks, &problem));
  Eigen::Matrix<double, 2, 2, Eigen::RowMajor> c;
  covariance.GetCovarianceBlock(u, u, c.data());
  return c;
}

void Floor(const Eigen::Matrix<double, 3, 2>& J, double scale, std::vector<double>* se) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(J), Eigen::ComputeThinV);
  ApplyDroppedDirectionFloor(svd.singularValues(), svd.matrixV(), kCondition, scale, se);
}

// Orthogonal columns of norms A = 5 and 1e-9 A: sigma = (A, 1e-9 A), V = I.
// sigma_2^2 / sigma_1^2 = 1e-18 < 1e-14, so Ceres gives u_2 variance 0 (and
// u_1 1 / A^2). Its true variance is scale / (1e-9 A)^2; the floor is
// scale / sigma_c^2 with sigma_c = 1e-7 A: SE_2 >= sqrt(scale) / (1e-7 A).
TEST(CovarianceFloorTest, AParameterAlongADroppedDirectionGetsTheFloorNotZero) {
  const double A = 5.0, scale = 4e-6;
  Eigen::Matrix<double, 3, 2> J;
  J << 3.0, 0.0, 4.0, 0.0, 0.0, 1e-9 * A;
  const Eigen::Matrix2d c = CeresCovariance(J);
  EXPECT_NEAR(c(0, 0), 1.0 / (A * A), kRelativeTolerance / (A * A));
  EXPECT_EQ(c(1, 1), 0.0);  // what the floor corrects
  std::vector<double> se = {std::sqrt(scale * c(0, 0)), std::sqrt(scale * c(1, 1))};
  Floor(J, scale, &se);
  EXPECT_NEAR(se[0], std::sqrt(scale) / A, kRelativeTolerance * se[0]);  // kept direction: unchanged
  const double expected = std::sqrt(scale) / (1e-7 * A);
  EXPECT_NEAR(se[1], expected, kRelativeTolerance * expected);
}

// Equal columns a, |a| = A: sigma = (sqrt(2) A, 0), the dropped direction
// (1, -1) / sqrt(2). Each parameter's share is 1 / sqrt(2) and sigma_c =
// 1e-7 sqrt(2) A, so both floors are sqrt(scale) / (2e-7 A).
TEST(CovarianceFloorTest, ACollinearPairSharesTheFloor) {
  const double A = 2.0, scale = 1e-4;
  Eigen::Matrix<double, 3, 2> J;
  J << 2.0, 2.0, 0.0, 0.0, 0.0, 0.0;
  std::vector<double> se = {0.0, 0.0};
  Floor(J, scale, &se);
  const double expected = std::sqrt(scale) / (2e-7 * A);
  EXPECT_NEAR(se[0], expected, kRelativeTolerance * expected);
  EXPECT_NEAR(se[1], expected, kRelativeTolerance * expected);
}

// A well-conditioned J (sigma ratio 0.5): nothing is dropped, the
// pseudo-inverse's standard errors stay as they are.
TEST(CovarianceFloorTest, NothingChangesWhenNoDirectionIsDropped) {
  Eigen::Matrix<double, 3, 2> J;
  J << 2.0, 0.0, 0.0, 1.0, 0.0, 0.0;
  std::vector<double> se = {0.25, 0.5};
  Floor(J, 1.0, &se);
  EXPECT_EQ(se[0], 0.25);
  EXPECT_EQ(se[1], 0.5);
}

TEST(CovarianceFloorTest, MismatchedSizesAndConditionsAreRejected) {
  const Eigen::VectorXd s = Eigen::VectorXd::Ones(2);
  const Eigen::MatrixXd V = Eigen::MatrixXd::Identity(2, 2);
  std::vector<double> one = {0.0}, two = {0.0, 0.0};
  EXPECT_THROW(ApplyDroppedDirectionFloor(s, V, kCondition, 1.0, &one), std::invalid_argument);
  EXPECT_THROW(ApplyDroppedDirectionFloor(s, Eigen::MatrixXd::Identity(3, 3), kCondition, 1.0, &two),
               std::invalid_argument);
  EXPECT_THROW(ApplyDroppedDirectionFloor(s, V, 0.0, 1.0, &two), std::invalid_argument);
  EXPECT_THROW(ApplyDroppedDirectionFloor(s, V, 1.0, 1.0, &two), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
