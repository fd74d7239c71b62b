#include "calibrate/ceres_logging.h"

#include <string>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

namespace tessera {
namespace {

// r(x) = x, evaluated fine without a Jacobian and failing with one: the
// minimizer's first Jacobian fails, and Ceres ends the solve with FAILURE
// and "Residual and Jacobian evaluation failed." (the way an unstable
// finite-difference probe ends a fit's start).
class FailingJacobian : public ceres::SizedCostFunction<1, 1> {
 public:
  bool Evaluate(double const* const* x, double* r, double** jacobians) const override {
    r[0] = x[0][0];
    return jacobians == nullptr;
  }
};

// Solves the failing problem silently (logging_type SILENT, as the fit
// does) and returns what reached stderr.
std::string StderrOfAFailingSolve(ceres::Solver::Summary* summary) {
  double x = 1.0;
  ceres::Problem problem;
  problem.AddResidualBlock(new FailingJacobian, nullptr, &x);
  ceres::Solver::Options options;
  options.logging_type = ceres::SILENT;
  testing::internal::CaptureStderr();
  ceres::Solve(options, &problem, summary);
  return testing::internal::GetCapturedStderr();
}

TEST(CeresLoggingTest, CeresLogsAFailedSolveDespiteSilentLogging) {
  // Why SetCeresLogging exists: with glog's default level the failure
  // reaches stderr although the solve was asked to be silent.
  SetCeresLogging(true);
  ceres::Solver::Summary summary;
  const std::string err = StderrOfAFailingSolve(&summary);
  EXPECT_EQ(summary.termination_type, ceres::FAILURE);
  EXPECT_NE(err.find("Residual and Jacobian evaluation failed"), std::string::npos) << err;
}

TEST(CeresLoggingTest, SwitchedOffNothingReachesStderrAndTheSummaryKeepsTheReason) {
  SetCeresLogging(false);
  ceres::Solver::Summary summary;
  const std::string err = StderrOfAFailingSolve(&summary);
  EXPECT_EQ(err, "");
  EXPECT_EQ(summary.termination_type, ceres::FAILURE);
  EXPECT_NE(summary.message.find("Residual and Jacobian evaluation failed"), std::string::npos)
      << summary.message;
  SetCeresLogging(true);
}

}  // namespace
}  // namespace tessera
