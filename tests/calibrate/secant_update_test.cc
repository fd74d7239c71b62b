#include "calibrate/secant_update.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace tessera {
namespace {

// Round-off of a few products of O(1) numbers.
constexpr double kTolerance = 1e-12;

TEST(SecantUpdateTest, MeetsTheSecantConditionAndKeepsTheOrthogonalComplement) {
  // Residuals r(u) = A u + b sin(u_0): any J, one step s. After the update
  // J+ s = r(u1) - r(u0) (the secant condition) and J+ v = J v for v _|_ s.
  Eigen::MatrixXd A(4, 3);
  A << 1, 2, 0, -1, 0.5, 3, 0, 1, 1, 2, -2, 0.25;
  const Eigen::Vector4d b(0.3, -0.1, 0.7, 0.2);
  auto r = [&](const Eigen::Vector3d& u) -> Eigen::VectorXd { return A * u + b * std::sin(u(0)); };
  const Eigen::Vector3d u0(0.1, -0.2, 0.3), u1(0.4, 0.1, 0.2);
  RowMajorMatrix J = RowMajorMatrix::Constant(4, 3, 0.5);
  const RowMajorMatrix J_before = J;
  ASSERT_TRUE(SecantUpdate(u0, r(u0), u1, r(u1), J));
  const Eigen::Vector3d s = u1 - u0;
  EXPECT_LT((J * s - (r(u1) - r(u0))).norm(), kTolerance);
  // A vector orthogonal to s.
  const Eigen::Vector3d v = s.cross(Eigen::Vector3d(0, 0, 1));
  ASSERT_GT(v.norm(), 0.1);
  EXPECT_LT((J * v - J_before * v).norm(), kTolerance);
}

TEST(SecantUpdateTest, RecoversALinearMapAfterSpanningSteps) {
  // For r = A u the update is exact along each step; after n steps along
  // mutually orthogonal directions J = A (each update fixes its direction
  // and keeps the earlier, orthogonal ones).
  Eigen::MatrixXd A(3, 3);
  A << 2, -1, 0.5, 0, 3, 1, 1, 1, -4;
  RowMajorMatrix J = RowMajorMatrix::Zero(3, 3);
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  const Eigen::Vector3d steps[3] = {{1, 1, 0}, {1, -1, 0}, {0, 0, 2}};
  for (const Eigen::Vector3d& s : steps) {
    const Eigen::Vector3d u1 = u + s;
    ASSERT_TRUE(SecantUpdate(u, A * u, u1, A * u1, J));
    u = u1;
  }
  EXPECT_LT((J - RowMajorMatrix(A)).norm(), kTolerance);
}

TEST(SecantUpdateTest, ZeroStepAndBadSizes) {
  RowMajorMatrix J = RowMajorMatrix::Identity(2, 2);
  const Eigen::Vector2d u(1, 2), r(3, 4);
  EXPECT_FALSE(SecantUpdate(u, r, u, r, J));
  EXPECT_EQ(J, RowMajorMatrix::Identity(2, 2));
  EXPECT_THROW(SecantUpdate(Eigen::Vector3d::Zero(), r, Eigen::Vector3d::Ones(), r, J),
               std::invalid_argument);
}

}  // namespace
}  // namespace tessera
