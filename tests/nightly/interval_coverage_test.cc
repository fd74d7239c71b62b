// Coverage of the fit's 95 % intervals over noise seeds (nightly: about
// 2.5 min on 2 cores). The CI twin (tests/data/twin-base.yaml, 4 free
// parameters) is synthesized with kSeeds noise seeds and fitted from its
// initial set with the defaults (one start); for each free parameter the
// test counts the seeds whose 95 % interval holds the truth.
//
// Criterion: at least kMinCovered of kSeeds. If the intervals were exact
// 95 % intervals the misses would be Binomial(16, 0.05): P(0..3 misses) =
// 0.440 + 0.371 + 0.146 + 0.036 = 0.993, so 4 or more misses of 16 happen by
// chance with probability 0.7 % per parameter. Measured (session 6): K_theta
// 13, T_z 14, DR 14, iDisp 16 of 16; with the fit's own forward-difference
// Jacobian (covariance_step = 0) K_theta 11, T_z 12, DR 13, iDisp 15, which
// fails it.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibrate/fit.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"
#include "tests/testing/ci_twin.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

constexpr int kSeeds = 16;
constexpr int kMinCovered = 13;

TEST(IntervalCoverageTest, TruthInsideThe95PercentIntervalsOverNoiseSeeds) {
  const fs::path root =
      fs::temp_directory_path() / ("tessera_interval_coverage." + std::to_string(::getpid()));
  fs::create_directories(root);
  std::ofstream(root / "base.yaml") << testing::CiTwinBaseYaml();
  FitOptions o;
  o.frozen = {"k_theta_r", "k_theta_z", "k_r", "k_rz", "k_z", "t_theta", "t_r", "toe_half_length"};
  o.profile_points = 0;
  std::map<std::string, int> covered, seen;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const fs::path dir = root / ("seed" + std::to_string(seed));
    fs::create_directories(dir);
    const fs::path truth_file = dir / "twin.truth.yaml";
    std::ofstream(truth_file) << "schema_version: 1\ntruth: twin\nspecimen: ../base.yaml\nseed: "
                              << seed << "\n";
    const SynthesisSummary s = Synthesize(LoadTruthYaml(truth_file.string()), (dir / "out").string());
    ASSERT_TRUE(s.ok) << s.message;
    const PreparedSpecimen prepared =
        PrepareSpecimen(LoadSpecimenYaml((dir / "out" / "twin.yaml").string()));
    const FitSummary fit = FitSpecimen(prepared, o);
    ASSERT_TRUE(fit.covariance_ok) << "seed " << seed << ": " << fit.covariance_message;
    const ParameterSet truth = SelectParameterSet(prepared.description, "optimized");
    const ParameterVector truth_vector(truth, {"twin-sine"}, {}, ParameterBounds{});
    const auto& specs = fit.final_parameters.specs();
    const auto& free = fit.final_parameters.free_indices();
    std::printf("seed %2d:", seed);
    for (size_t k = 0; k < free.size(); ++k) {
      const ParameterSpec& p = specs[free[k]];
      const double t = truth_vector.specs()[free[k]].value;
      const double se = fit.standard_error[k];
      // Log-scaled: the truth within exp(+-1.96 se) of the estimate.
      const bool inside = p.log_scaled ? std::abs(std::log(t / p.value)) <= 1.96 * se
                                       : std::abs(t - p.value) <= 1.96 * se;
      const std::string name = p.name.substr(0, p.name.find(':'));
      covered[name] += inside ? 1 : 0;
      ++seen[name];
      std::printf("  %s %.4g (truth %.4g, se %.3g)%s", name.c_str(), p.value, t, se,
                  inside ? "" : " MISS");
    }
    std::printf("\n");
  }
  for (const auto& [name, n] : seen) {
    std::printf("%s: truth inside for %d of %d seeds\n", name.c_str(), covered[name], n);
    EXPECT_GE(covered[name], kMinCovered) << name;
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace tessera
