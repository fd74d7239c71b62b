#include "calibrate/nominal_sets.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr double kTolerance = 1e-12;  // relative; exact arithmetic on small sets

TEST(NominalSetsTest, MeanMedianAndTheirAverage) {
  // K_theta of Tables 4-7 (N/mm): 1093, 5780, 600, 307. Mean 1945, median
  // (600 + 1093)/2 = 846.5, their average 1395.75 -- Table 9 prints 1945,
  // 847 and 1396.
  std::vector<FieldElementParameters> sets(4);
  const double k[] = {1093e3, 5780e3, 600e3, 307e3};
  for (int i = 0; i < 4; ++i) sets[i].k_theta = k[i];
  const NominalSets n = ComputeNominalSets(sets);
  EXPECT_NEAR(n.mean.k_theta, 1945e3, kTolerance * 1945e3);
  EXPECT_NEAR(n.median.k_theta, 846.5e3, kTolerance * 846.5e3);
  EXPECT_NEAR(n.average.k_theta, 1395.75e3, kTolerance * 1395.75e3);
  EXPECT_EQ(n.specimens, 4);
  // An odd count takes the middle value.
  sets.pop_back();
  EXPECT_NEAR(ComputeNominalSets(sets).median.k_theta, 1093e3, kTolerance * 1093e3);
  EXPECT_THROW(ComputeNominalSets({}), std::invalid_argument);
}

TEST(NominalSetsTest, OwnToeIsKept) {
  FieldElementParameters nominal, own;
  nominal.toe_half_length = 1e-5;
  own.toe_half_length = 9.22e-5;
  EXPECT_EQ(WithOwnToe(nominal, own).toe_half_length, 9.22e-5);
}

}  // namespace
}  // namespace tessera
