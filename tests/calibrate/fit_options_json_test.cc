// FitOptions to fit.json's "options" and back (calibrate/fit_options_json.h).
#include "calibrate/fit_options_json.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "io/specimen_yaml.h"

namespace tessera {
namespace {
namespace fs = std::filesystem;

// Every recorded option away from its default (FitOptions::IsValid still
// holds), so that a key written from, or read into, the wrong member shows.
FitOptions EveryOptionChanged() {
  FitOptions o;
  o.start_set = "optimized";
  o.frozen = {"k_z", "t_r"};
  o.fit_validation_trials = true;
  o.bounds.stiffness_factor_below = 40;
  o.bounds.stiffness_factor_above = 20;
  o.bounds.damping_ratio_min = 0.03;
  o.bounds.damping_ratio_max = 1.5;
  o.bounds.toe_min = 2e-4;
  o.bounds.toe_max = 0.4;
  o.bounds.idisp_min = -1.5;
  o.bounds.idisp_max = 1.25;
  o.rig.time_step = 0.01;
  o.rig.output_period = 0.02;
  o.rig.idisp_duration = 0.5;
  o.rig.rest_duration = 4;
  o.rig.rest_time_step = 0.04;
  o.rig.max_speed = 5;
  o.rig.fold_contact_friction = true;
  o.rig.contact_friction_disk = true;
  o.rig.effects.grip_slip = GripSlip{15.0, 2e4};
  o.max_iterations = 42;
  o.bounds_line_search_steps = 7;
  o.line_search_interpolation = "quadratic";
  o.line_search_gradient = "full";
  o.restarts = 3;
  o.restart_min_gain = 0.02;
  o.restart_only_above_noise = false;
  o.nonmonotonic_steps = false;
  o.function_tolerance_window = 4;
  o.function_tolerance = 2.5e-5;
  o.function_tolerance_variance = 0.5;
  o.function_tolerance_autocorrelation = false;
  o.gradient_tolerance = 1e-9;
  o.parameter_tolerance = 1e-7;
  o.finite_difference_step = 0.02;
  o.covariance_step = 0.05;
  o.jacobian = "secant";
  o.tangent_handover_ratio = 8;
  o.secant_columns = 3;
  o.secant_min_gain = 0.2;
  o.coarse_step_factor = 2;
  o.offset_pass_iterations = 5;
  o.project_idisps = true;
  o.freeze_bound_columns = true;
  o.multistart = 4;
  o.extra_starts = 5;
  o.extra_start_noise_ratio = 1.05;
  o.validation_noise_ratio = 1.7;
  o.confirming_starts = 3;
  o.linearity_factor = 2.5;
  o.multistart_spread = 1.25;
  o.multistart_from = "best";
  o.seed = 18446744073709551557ULL;  // 64 bits, more than a double holds
  o.near_optimal_factor = 1.2;
  o.compute_covariance = false;
  o.profile_points = 3;
  return o;
}

// "key": value pairs of a dump whose value is a number, bool or string.
std::map<std::string, std::string> Leaves(const std::string& json) {
  std::map<std::string, std::string> out;
  const std::regex pair("\"([a-z_]+)\": ([^\\[{\\n,]+)");
  for (std::sregex_iterator it(json.begin(), json.end(), pair), end; it != end; ++it)
    out[(*it)[1]] = (*it)[2];
  return out;
}

class FitOptionsJsonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera_fit_options_json." + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  // The error ReadFitOptionsJson throws for `text`.
  SpecimenYamlError ErrorFor(const std::string& text) {
    const std::string path = Write("bad.json", text);
    try {
      ReadFitOptionsJson(path, FitOptions{});
    } catch (const SpecimenYamlError& e) {
      return e;
    }
    ADD_FAILURE() << "no error for " << text;
    return SpecimenYamlError(path, 0, 0, "", "");
  }
  fs::path dir_;
};

TEST_F(FitOptionsJsonTest, EveryLeafOfTheTestSetDiffersFromTheDefaults) {
  // The premise of the round trip below: each key's value changed.
  const auto defaults = Leaves(FitOptionsToJson(FitOptions{}).Dump());
  const auto changed = Leaves(FitOptionsToJson(EveryOptionChanged()).Dump());
  EXPECT_EQ(defaults.size(), 54u);  // 56 options less the two lists (frozen, effects)
  for (const auto& [key, value] : defaults) {
    ASSERT_TRUE(changed.count(key)) << key;
    EXPECT_NE(changed.at(key), value) << key;
  }
}

TEST_F(FitOptionsJsonTest, ReadBackTheOptionsAreThoseWritten) {
  const FitOptions o = EveryOptionChanged();
  JsonValue file = JsonValue::Object();
  file.Set("specimen", "x");
  file.Set("options", FitOptionsToJson(o));
  const FitOptions r = ReadFitOptionsJson(Write("fit.json", file.Dump()), FitOptions{});
  EXPECT_EQ(FitOptionsToJson(r).Dump(), FitOptionsToJson(o).Dump());
  EXPECT_EQ(r.seed, o.seed);
  ASSERT_TRUE(r.rig.effects.grip_slip.has_value());
  EXPECT_EQ(r.rig.effects.grip_slip->slip_force, 15.0);
  EXPECT_EQ(r.frozen, o.frozen);
}

TEST_F(FitOptionsJsonTest, AbsentKeysKeepTheBasesValues) {
  FitOptions base;
  base.multistart = 3;
  base.rig.rest_duration = 2;
  const FitOptions r = ReadFitOptionsJson(
      Write("some.json", "{\"options\": {\"seed\": 5, \"rig\": {\"time_step_s\": 0.01}}}"), base);
  EXPECT_EQ(r.seed, 5u);
  // Decimal with leading zeros (yaml-cpp's own conversion read 0100 as 64).
  EXPECT_EQ(ReadFitOptionsJson(Write("zeros.json", "{\"options\": {\"seed\": 0100}}"), base).seed, 100u);
  EXPECT_EQ(r.rig.time_step, 0.01);
  EXPECT_EQ(r.multistart, 3);
  EXPECT_EQ(r.rig.rest_duration, 2);
}

TEST_F(FitOptionsJsonTest, AFitJsonFromBeforeTheEffectiveVariancesRerunsWithout) {
  // Fits before session 30 counted the window's variances uncorrected and
  // wrote every option but function_tolerance_autocorrelation: rerunning
  // one keeps that law whatever the base says. A file that has the key
  // keeps its value; a hand-written one naming neither keeps the base's.
  FitOptions base;
  ASSERT_TRUE(base.function_tolerance_autocorrelation);
  EXPECT_FALSE(ReadFitOptionsJson(Write("old.json", "{\"options\": {\"seed\": 1, \"function_tolerance_window\": 3}}"),
                                  base)
                   .function_tolerance_autocorrelation);
  EXPECT_TRUE(ReadFitOptionsJson(Write("new.json", "{\"options\": {\"function_tolerance_window\": 3, "
                                                   "\"function_tolerance_autocorrelation\": true}}"),
                                 base)
                  .function_tolerance_autocorrelation);
  EXPECT_TRUE(ReadFitOptionsJson(Write("hand.json", "{\"options\": {\"seed\": 7}}"), base)
                  .function_tolerance_autocorrelation);
  // "options" not an object: refused with its key, as before the check.
  EXPECT_EQ(ErrorFor("{\"options\": 3}").key(), "options");
  EXPECT_EQ(ErrorFor("{\"options\": \"x\"}").key(), "options");
}

TEST_F(FitOptionsJsonTest, BadFilesNameTheFileTheLineAndTheKey) {
  // An unknown key (a unit left off), on line 3.
  SpecimenYamlError e = ErrorFor("{\"options\": {\n  \"rig\": {\n    \"time_step\": 0.01}}}");
  EXPECT_EQ(e.key(), "options.rig.time_step");
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("bad.json:3:"), std::string::npos) << e.what();
  EXPECT_EQ(ErrorFor("{\"options\": {\"max_iterations\": \"ten\"}}").key(), "options.max_iterations");
  EXPECT_EQ(ErrorFor("{\"options\": {\"max_iterations\": 2.5}}").key(), "options.max_iterations");
  // Strings, quoted or tagged !!str, are not numbers or truth values.
  EXPECT_EQ(ErrorFor("{\"options\": {\"max_iterations\": !!str 10}}").key(), "options.max_iterations");
  EXPECT_EQ(ErrorFor("{\"options\": {\"function_tolerance\": !!str 1e-3}}").key(), "options.function_tolerance");
  EXPECT_EQ(ErrorFor("{\"options\": {\"seed\": \"7\"}}").key(), "options.seed");
  EXPECT_EQ(ErrorFor("{\"options\": {\"project_idisps\": \"true\"}}").key(), "options.project_idisps");
  EXPECT_EQ(ErrorFor("{\"options\": {\"seed\": -1}}").key(), "options.seed");
  EXPECT_EQ(ErrorFor("{\"options\": {\"seed\": 1e3}}").key(), "options.seed");
  EXPECT_EQ(ErrorFor("{\"options\": {\"jacobian\": 3}}").key(), "options.jacobian");
  EXPECT_EQ(ErrorFor("{\"options\": {\"project_idisps\": 1}}").key(), "options.project_idisps");
  EXPECT_EQ(ErrorFor("{\"options\": {\"frozen\": \"k_z\"}}").key(), "options.frozen");
  EXPECT_EQ(ErrorFor("{\"options\": {\"bounds\": 3}}").key(), "options.bounds");
  EXPECT_EQ(ErrorFor("{\"options\": {\"rig\": {\"effects\": [{\"name\": \"grip_slip\", \"parameters\": "
                     "{\"slip_force\": 20}}]}}}")
                .key(),
            "options.rig.effects[0].parameters.slip_force");
  // Values each of the right type, but options the fit refuses.
  e = ErrorFor("{\"options\": {\"multistart_from\": \"worst\"}}");
  EXPECT_EQ(e.key(), "options");
  EXPECT_NE(std::string(e.what()).find("multistart_from"), std::string::npos) << e.what();
  // The rig's and the bounds' ranges (RigOptions::IsValid, FitOptions::
  // IsValid): a tiny step had crashed the run, the others had failed it (exit 1).
  for (const char* bad : {"{\"options\": {\"rig\": {\"time_step_s\": 1e-12}}}",
                          "{\"options\": {\"rig\": {\"time_step_s\": 0}}}",
                          "{\"options\": {\"rig\": {\"time_step_s\": 10}}}",
                          "{\"options\": {\"rig\": {\"output_period_s\": 0}}}",
                          "{\"options\": {\"rig\": {\"rest_duration_s\": -1}}}",
                          "{\"options\": {\"function_tolerance\": -1}}",
                          "{\"options\": {\"bounds\": {\"damping_ratio_min_s\": 5}}}"}) {
    e = ErrorFor(bad);
    EXPECT_EQ(e.key(), "options") << bad;
  }
  EXPECT_NE(std::string(ErrorFor("{\"options\": {\"rig\": {\"time_step_s\": 0}}}").what()).find("rig: time_step"),
            std::string::npos);
  EXPECT_EQ(ErrorFor("{\"specimen\": \"x\"}").key(), "options");
  EXPECT_EQ(ErrorFor("[1, 2]").key(), "(root)");
  EXPECT_EQ(ErrorFor("{\"options\": {").key(), "(root)");  // not JSON
  EXPECT_THROW(ReadFitOptionsJson((dir_ / "none.json").string(), FitOptions{}), SpecimenYamlError);
}

}  // namespace
}  // namespace tessera
