// Issue 4's "every parameter the identifiability report calls determined
// lies within its 95 % interval of the truth", on the noise-only twins where
// the report determines any (nightly: 17.4 min for both at once on 2 cores,
// session 13: 2907 and 2262 simulations; session 26: 2218 and 2280).
//
// A twin: the shipped truth of the specimen (specimens/truths/) with its
// withheld effects removed, synthesized with the truth's own noise seed, and
// fitted from the thesis's initial set with the default options and more
// starts, so that near-optimal starts can confirm each other
// (FitOptions::confirming_starts). Measured (session 13, docs/benchmarks.md):
//  - 2R lateral wide, 5 starts: K_theta, T_z, x_l, DR and iDisp determined,
//    all holding the truth; K_rz (121 N/mm against 7.5) and K_theta_r are
//    called "nonlinear" by the linearity check (FitOptions::
//    linearity_factor), without which K_rz was determined and missed.
//  - 14L lateral narrow, 3 starts: K_theta determined and holding the
//    truth; K_theta_z (55 against 2.5) and T_r (0.40 against 4.67) are
//    "nonlinear", T_r by a margin of 1 %.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibrate/fit.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

// Fits the noise-only twin of `specimen` with `starts` starts and checks every
// determined parameter against the truth; returns how many were determined.
int DeterminedHoldingTheTruth(const std::string& specimen, int starts) {
  const fs::path root =
      fs::temp_directory_path() / ("tessera_determined_truth." + specimen + "." + std::to_string(::getpid()));
  fs::create_directories(root);
  TruthDescription truth = LoadTruthYaml(std::string(TESSERA_SOURCE_DIR) + "/specimens/truths/" + specimen +
                                         ".truth.yaml");
  truth.effects.clear();  // noise only
  const SynthesisSummary synthesized = Synthesize(truth, (root / "out").string());
  EXPECT_TRUE(synthesized.ok) << synthesized.message;
  if (!synthesized.ok) return -1;
  const PreparedSpecimen prepared = PrepareSpecimen(LoadSpecimenYaml(synthesized.specimen_yaml));
  FitOptions o;
  o.threads = 1;  // two twins at once on the two cores
  o.multistart = starts;
  o.profile_points = 0;
  const FitSummary fit = FitSpecimen(prepared, o);
  EXPECT_TRUE(fit.IsSolutionUsable()) << fit.message;
  EXPECT_TRUE(fit.covariance_ok) << fit.covariance_message;
  std::vector<std::string> fitted;
  for (const TrialFit& t : fit.trials)
    if (t.role == "fit") fitted.push_back(t.trial);
  const ParameterVector truth_vector(SelectParameterSet(prepared.description, truth.parameter_set), fitted, {},
                                     ParameterBounds{});
  const auto& specs = fit.final_parameters.specs();
  const auto& free = fit.final_parameters.free_indices();
  int determined = 0;
  for (size_t k = 0; k < free.size() && k < fit.standard_error.size(); ++k) {
    const ParameterSpec& p = specs[free[k]];
    const double t = truth_vector.specs()[free[k]].value;
    const double se = fit.standard_error[k];
    const bool called_determined =
        std::find(fit.undetermined.begin(), fit.undetermined.end(), p.name) == fit.undetermined.end();
    const bool inside = p.log_scaled ? std::abs(std::log(t / p.value)) <= 1.96 * se
                                     : std::abs(t - p.value) <= 1.96 * se;
    std::printf("%s %s: %.5g (truth %.5g, se %.3g)%s%s\n", specimen.c_str(), p.name.c_str(), p.value, t, se,
                called_determined ? " determined" : "", inside ? "" : " outside");
    if (!called_determined) continue;
    ++determined;
    EXPECT_TRUE(inside) << specimen << " " << p.name << " = " << p.value << ", truth " << t;
  }
  std::printf("%s: %ld simulations, %d near-optimal starts, validation %s, %d determined\n", specimen.c_str(),
              fit.simulations, fit.near_optimal_starts, fit.validation_consistent ? "consistent" : "fails",
              determined);
  fs::remove_all(root);
  return determined;
}

// Both twins, fitted at once (one thread each, as a batch of two): every
// parameter called determined holds the truth (checked inside), and the
// report is not vacuous: it determines some parameter on at least one twin.
// Not on each: a twin whose best sine minimum the ramps reject has every
// parameter undetermined ("validation"), which is the report being right
// (session 26, multistart spread 2: 2R lateral wide's five starts end with
// one near-optimal start at K_theta 3768 N/mm against 5780, rejected by its
// ramps; 14L determines K_theta, K_r and T_z, all holding the truth).
TEST(DeterminedTruthTest, TwoRLateralWideWithFiveStartsAndFourteenLLateralNarrowWithThree) {
  int wide = -1, narrow = -1;
  std::thread a([&] { wide = DeterminedHoldingTheTruth("2R-lateral-wide", 5); });
  std::thread b([&] { narrow = DeterminedHoldingTheTruth("14L-lateral-narrow", 3); });
  a.join();
  b.join();
  EXPECT_GE(wide, 0);  // -1: the twin could not be synthesized
  EXPECT_GE(narrow, 0);
  EXPECT_GE(std::max(wide, 0) + std::max(narrow, 0), 1) << "nothing determined on either twin";
}

}  // namespace
}  // namespace tessera
