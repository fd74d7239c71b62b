// The fit's convergence history (calibrate/fit_report.h): written per Ceres
// iteration, and read back for the DOE comparison's "simulations until Ceres
// matched the DOE".
#include "calibrate/fit_report.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace tessera {
namespace {

FitSummary TwoStartSummary() {
  FitSummary s{ParameterVector(ParameterSet{}, {"a"}, {}, ParameterBounds{})};
  s.fit_residuals = 200;
  s.tangent_cost_ratio = 1.5;  // measured; the history weighs kTangentSimulationWeight
  StartResult first, second;
  first.history_cost = {100.0, 1.0, 0.0004, 0.01};
  first.history_accepted = {1, 1, 0, 1};  // a rejected candidate below the target
  first.history_simulations = {1, 14, 15, 27};
  second.history_cost = {50.0, 0.0025};
  second.history_accepted = {1, 1};
  second.history_simulations = {28, 41};
  second.history_tangent_simulations = {0, 3};  // a tangent start
  s.coarse_cost_ratio = 0.5;
  StartResult third;  // a coarse pass of two iterations, then a fine one
  third.history_cost = {20.0, 0.0001, 0.0016};
  third.history_accepted = {1, 1, 1};
  third.history_simulations = {41, 41, 54};
  third.history_coarse_simulations = {10, 20, 20};
  third.history_coarse = {1, 1, 0};
  s.starts = {first, second, third};
  return s;
}

TEST(FitReport, HistoryHasOneLinePerIterationWithTheRmseOfTheCost) {
  const std::string tsv = FitHistoryTsv(TwoStartSummary());
  // RMSE = sqrt(2 cost / m): cost 0.01 mm^2 over m = 200 residuals gives
  // sqrt(1e-4) = 0.01 mm; cost 100 gives 1 mm. A start without recorded
  // tangent counts has none; the tangent start's 3 tangent simulations
  // weigh kTangentSimulationWeight = 2 each (not the measured 1.5): 41 - 3
  // + 3 * 2 = 44 equivalents. The third start's
  // coarse simulations weigh 0.5 each: 41 + 0.5 * 10 = 46, 41 + 0.5 * 20 =
  // 51, 54 + 0.5 * 20 = 64; its rows carry the coarse flag of their pass.
  EXPECT_EQ(tsv,
            "start\titeration\taccepted\tcost_mm2\trmse_mm\tsimulations\ttangent_simulations\t"
            "simulation_equivalents\tcoarse_simulations\tcoarse\n"
            "1\t0\t1\t100\t1\t1\t0\t1\t0\t0\n"
            "1\t1\t1\t1\t0.1\t14\t0\t14\t0\t0\n"
            "1\t2\t0\t0.0004\t0.002\t15\t0\t15\t0\t0\n"
            "1\t3\t1\t0.01\t0.01\t27\t0\t27\t0\t0\n"
            "2\t0\t1\t50\t0.7071067812\t28\t0\t28\t0\t0\n"
            "2\t1\t1\t0.0025\t0.005\t41\t3\t44\t0\t0\n"
            "3\t0\t1\t20\t0.4472135955\t41\t0\t46\t10\t1\n"
            "3\t1\t1\t0.0001\t0.001\t41\t0\t51\t20\t1\n"
            "3\t2\t1\t0.0016\t0.004\t54\t0\t64\t20\t0\n");
}

TEST(FitReport, AFailedCandidateIsWrittenFailedNotAsTheLargestDouble) {
  // Ceres holds a candidate whose simulation failed at the largest double;
  // sqrt(2 x 1.8e308 / m) is inf. The row says "failed" in both columns and
  // SimulationsToReach passes over it.
  FitSummary s = TwoStartSummary();
  s.starts[0].history_cost[2] = std::numeric_limits<double>::max();
  const std::string tsv = FitHistoryTsv(s);
  EXPECT_NE(tsv.find("1\t2\t0\tfailed\tfailed\t15\t0\t15\t0\t0\n"), std::string::npos) << tsv;
  EXPECT_EQ(tsv.find("inf"), std::string::npos) << tsv;
  EXPECT_EQ(tsv.find("e+308"), std::string::npos) << tsv;
  EXPECT_EQ(SimulationsToReach(tsv, 0.05).simulations, 27);
}

TEST(FitReport, SimulationsToReachIsTheFirstIterationAtOrBelowTheTarget) {
  const std::string tsv = FitHistoryTsv(TwoStartSummary());
  EXPECT_EQ(SimulationsToReach(tsv, 2.0).simulations, 1);     // the start already
  EXPECT_EQ(SimulationsToReach(tsv, 0.1).simulations, 14);    // equal counts as reached
  EXPECT_EQ(SimulationsToReach(tsv, 0.05).simulations, 27);   // not the rejected candidate at 15
  const SimulationsReached second = SimulationsToReach(tsv, 0.006);  // only the second start
  EXPECT_EQ(second.simulations, 41);
  EXPECT_EQ(second.tangent_simulations, 3);
  EXPECT_DOUBLE_EQ(second.equivalents, 44.0);
  // The coarse pass's 0.001 mm is the coarse model's: not reached there,
  // but at the third start's fine iteration.
  EXPECT_EQ(SimulationsToReach(tsv, 0.001).simulations, -1);  // never by a fine pass
  const SimulationsReached third = SimulationsToReach(tsv, 0.0045);
  EXPECT_EQ(third.simulations, 54);
  EXPECT_EQ(third.coarse_simulations, 20);
  EXPECT_DOUBLE_EQ(third.equivalents, 64.0);
  EXPECT_EQ(SimulationsToReach("", 1.0).simulations, -1);
  EXPECT_EQ(SimulationsToReach("header\nnot a row\n", 1.0).simulations, -1);
  // A history of the six earlier columns: no tangents, equivalents = simulations.
  const SimulationsReached old = SimulationsToReach("h\n1\t0\t1\t1\t0.5\t7\n", 1.0);
  EXPECT_EQ(old.simulations, 7);
  EXPECT_EQ(old.tangent_simulations, 0);
  EXPECT_DOUBLE_EQ(old.equivalents, 7.0);
}

TEST(FitReport, JsonAndTableCarryTheValidationCheckAndTheReasons) {
  FitSummary s = TwoStartSummary();
  s.termination = FitTermination::kConverged;
  s.fit_noise_ratio = 0.98;
  s.validation_noise_ratio = 8.5;
  s.validation_ratio_limit = 1.5;
  s.validation_consistent = false;
  s.undetermined = {"k_theta"};
  s.undetermined_reason = {"correlated, validation"};
  const std::string json = FitSummaryToJson("x", s).Dump();
  const size_t reasons = json.find("\"undetermined_reasons\": {");
  ASSERT_NE(reasons, std::string::npos) << json;
  EXPECT_NE(json.find("\"k_theta\": \"correlated, validation\"", reasons), std::string::npos) << json;
  EXPECT_NE(json.find("\"validation_rmse_over_noise_floor\": 8.5"), std::string::npos) << json;
  EXPECT_NE(json.find("\"consistent\": false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"finding\""), std::string::npos) << json;
  const std::string table = FitTableColumnToText(MakeFitTableColumn("x", s));
  EXPECT_NE(table.find("8.5 vs 0.98: inconsistent, no parameter determined"), std::string::npos) << table;
  // Without validation trials the check has nothing to say: no row.
  s.validation_noise_ratio = NAN;
  s.validation_consistent = true;
  EXPECT_EQ(FitTableColumnToText(MakeFitTableColumn("x", s)).find("validation check"), std::string::npos);
}

// Each completed trial carries where its misfit lies; a failed one does not.
TEST(FitReport, JsonCarriesEachCompletedTrialsResidualSignature) {
  FitSummary s = TwoStartSummary();
  std::vector<double> t(100), sim(100), meas(100);
  for (int i = 0; i < 100; ++i)
    t[i] = 0.0628 * i, sim[i] = 1e-3 * std::sin(t[i]), meas[i] = sim[i] - 2e-6;  // a cycle
  TrialFit ok, failed;
  ok.trial = "sine";
  ok.ok = true;
  ok.signature = ComputeResidualSignature(t, sim, meas);
  failed.trial = "ramp";
  s.trials = {ok, failed};
  const std::string json = FitSummaryToJson("x", s).Dump();
  const size_t sine = json.find("\"trial\": \"sine\"");
  const size_t ramp = json.find("\"trial\": \"ramp\"");
  ASSERT_NE(sine, std::string::npos) << json;
  ASSERT_NE(ramp, std::string::npos) << json;
  const size_t signature = json.find("\"residual_signature\"", sine);
  ASSERT_LT(signature, ramp) << json;
  EXPECT_NE(json.find("\"offset_mm\": 0.002", signature), std::string::npos) << json;
  EXPECT_EQ(json.find("\"residual_signature\"", ramp), std::string::npos) << json;
}

TEST(FitReport, JsonRecordsTheEffectsInTheModel) {
  FitSummary s = TwoStartSummary();
  EXPECT_NE(FitSummaryToJson("x", s).Dump().find("\"model_effects\": []"), std::string::npos);
  s.options.rig.effects.viscoelastic_relaxation = ViscoelasticRelaxation{0.25, 3.0};
  const std::string json = FitSummaryToJson("x", s).Dump();
  EXPECT_NE(json.find("\"viscoelastic_relaxation\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"relaxation_time_s\": 3"), std::string::npos) << json;
  EXPECT_NE(json.find("\"stiffness_ratio\": 0.25"), std::string::npos) << json;
  // The table says so too (and not for a model without effects).
  const std::string table = FitTableColumnToText(MakeFitTableColumn("x", s));
  EXPECT_NE(table.find("effects in the model\tviscoelastic_relaxation relaxation_time_s=3 stiffness_ratio=0.25"),
            std::string::npos)
      << table;
  EXPECT_EQ(FitTableColumnToText(MakeFitTableColumn("x", TwoStartSummary())).find("effects in the model"),
            std::string::npos);
}

TEST(FitReport, JsonRecordsTheBoundsActiveSetAndEachStartsFrozenColumns) {
  FitSummary s = TwoStartSummary();
  EXPECT_NE(FitSummaryToJson("x", s).Dump().find("\"freeze_bound_columns\": false"), std::string::npos);
  s.options.freeze_bound_columns = true;
  s.starts[1].frozen_columns = 17;
  const std::string json = FitSummaryToJson("x", s).Dump();
  EXPECT_NE(json.find("\"freeze_bound_columns\": true"), std::string::npos) << json;
  EXPECT_NE(json.find("\"frozen_columns\": 17"), std::string::npos) << json;
  EXPECT_NE(json.find("\"frozen_columns\": 0"), std::string::npos) << json;  // the first start's
}

TEST(FitReport, JsonRecordsTheOptionsTheFitRanWith) {
  // Every key of the object: FitOptionsJsonTest (calibrate/fit_options_json.h).
  FitSummary s = TwoStartSummary();
  s.options.multistart_spread = 1.25;
  const std::string json = FitSummaryToJson("x", s).Dump();
  const size_t at = json.find("\"options\": {");
  ASSERT_NE(at, std::string::npos) << json;
  EXPECT_NE(json.find("\"multistart_spread\": 1.25", at), std::string::npos) << json;
}

TEST(FitReport, JsonCarriesTheLinearityRatiosWhereChecked) {
  // Checked (k_theta, the first unknown): both ends written; unchecked
  // (NAN) or one end at a bound: nothing for that end.
  FitSummary s = TwoStartSummary();
  const int n = s.final_parameters.num_free();
  ASSERT_GE(n, 2);
  s.linearity_low.assign(n, NAN);
  s.linearity_high.assign(n, NAN);
  s.linearity_low[0] = 0.25;
  s.linearity_high[0] = 5.5;
  s.linearity_high[1] = 1.125;
  s.undetermined = {"k_theta"};
  s.undetermined_reason = {"nonlinear"};
  const std::string json = FitSummaryToJson("x", s).Dump();
  const size_t k_theta = json.find("\"name\": \"k_theta\"");
  const size_t k_theta_r = json.find("\"name\": \"k_theta_r\"");
  ASSERT_NE(k_theta, std::string::npos) << json;
  ASSERT_NE(k_theta_r, std::string::npos) << json;
  EXPECT_LT(json.find("\"linearity_ratio_low\": 0.25", k_theta), k_theta_r) << json;
  EXPECT_LT(json.find("\"linearity_ratio_high\": 5.5", k_theta), k_theta_r) << json;
  const size_t next = json.find("\"name\"", k_theta_r + 1);
  EXPECT_LT(json.find("\"linearity_ratio_high\": 1.125", k_theta_r), next) << json;
  EXPECT_EQ(json.find("\"linearity_ratio_low\"", k_theta_r), std::string::npos) << json;
  EXPECT_NE(json.find("\"k_theta\": \"nonlinear\""), std::string::npos) << json;
}

}  // namespace
}  // namespace tessera
