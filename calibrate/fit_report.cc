#include "calibrate/fit_report.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibrate/fit_options_json.h"
#include "engine/units.h"
#include "io/simulation_export.h"

namespace tessera {
std::string FormatCell(double v) {
  // Not defined (a failed trial's measures, an NRMS whose data never rise
  // above 0): "-", never "nan" or "inf".
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

namespace {

std::string Fmt(double v) { return FormatCell(v); }

JsonValue Trials(const std::vector<TrialFit>& trials) {
  JsonValue a = JsonValue::Array();
  for (const TrialFit& t : trials) {
    JsonValue j = JsonValue::Object();
    j.Set("trial", t.trial);
    j.Set("role", t.role);
    j.Set("ok", t.ok);
    if (!t.ok) j.Set("message", t.message);
    j.Set("rmse_mm", units::MToMm(t.rmse));
    j.Set("nrms", t.nrms);
    j.Set("max_measured_displacement_mm", units::MToMm(t.max_measured));
    j.Set("max_simulated_displacement_mm", units::MToMm(t.max_simulated));
    // The residuals' own noise (calibrate/noise_floor.h) and the RMSE over
    // it: about 1 where only noise is left.
    j.Set("noise_floor_mm", units::MToMm(t.noise_floor));
    j.Set("rmse_over_noise_floor", t.noise_floor > 0 ? t.rmse / t.noise_floor : NAN);
    // Where the misfit lies (calibrate/residual_signature.h).
    if (t.ok) j.Set("residual_signature", ResidualSignatureToJson(t.signature));
    a.Append(j);
  }
  return a;
}

}  // namespace

const char* FitTerminationName(FitTermination t) {
  switch (t) {
    case FitTermination::kConverged: return "converged";
    case FitTermination::kNoConvergence: return "no_convergence";
    case FitTermination::kFailed: return "failed";
  }
  return "unknown";
}

JsonValue FitSummaryToJson(const std::string& specimen, const FitSummary& s) {
  JsonValue j = JsonValue::Object();
  j.Set("specimen", specimen);
  j.Set("termination", FitTerminationName(s.termination));
  j.Set("message", s.message);
  j.Set("iterations", s.iterations);
  j.Set("simulations", static_cast<double>(s.simulations));
  j.Set("tangent_simulations", static_cast<double>(s.tangent_simulations));
  if (std::isfinite(s.tangent_cost_ratio)) j.Set("tangent_cost_ratio", s.tangent_cost_ratio);
  j.Set("coarse_step_factor", s.options.coarse_step_factor);
  j.Set("coarse_simulations", static_cast<double>(s.coarse_simulations));
  if (std::isfinite(s.coarse_cost_ratio)) j.Set("coarse_cost_ratio", s.coarse_cost_ratio);
  j.Set("wall_time_s", s.wall_time);
  j.Set("seed", JsonValue::Unsigned(s.options.seed));
  j.Set("jacobian", s.options.jacobian);
  j.Set("line_search_gradient", s.options.line_search_gradient);
  j.Set("idisps", s.project_idisps ? "projected" : "fitted");
  j.Set("time_step_s", s.options.rig.time_step);
  j.Set("fold_contact_friction", s.options.rig.fold_contact_friction);
  j.Set("contact_friction_disk", s.options.rig.contact_friction_disk);
  j.Set("freeze_bound_columns", s.options.freeze_bound_columns);
  j.Set("rest_s", s.options.rig.rest_duration);
  j.Set("model_effects", EffectSetToJson(s.options.rig.effects));
  j.Set("options", FitOptionsToJson(s.options));
  j.Set("noise_floor_mm", units::MToMm(s.noise_floor));
  j.Set("extra_starts", s.extra_starts);
  j.Set("initial_cost_mm2", s.initial_cost);
  j.Set("final_cost_mm2", s.final_cost);
  const auto& specs = s.final_parameters.specs();
  const auto& free = s.final_parameters.free_indices();
  JsonValue params = JsonValue::Array();
  for (size_t i = 0; i < specs.size(); ++i) {
    const ParameterSpec& p = specs[i];
    JsonValue q = JsonValue::Object();
    q.Set("name", p.name);
    q.Set("unit", p.unit);
    q.Set("initial", s.initial.specs()[i].value);
    q.Set("optimized", p.value);
    q.Set("lower", p.lower);
    q.Set("upper", p.upper);
    q.Set("frozen", p.frozen);
    q.Set("at_bound", i < s.at_bound.size() && s.at_bound[i]);
    // Standard error and 95 % interval from the covariance of the unknowns:
    // log-scaled p: p exp(+-1.96 sigma_u); linear: p +- 1.96 sigma_u.
    for (size_t k = 0; k < free.size() && k < s.standard_error.size(); ++k) {
      if (free[k] != static_cast<int>(i)) continue;
      const double su = s.standard_error[k];
      if (p.log_scaled) {
        // An interval wider than a factor e^700 is (0, unbounded): its high
        // end overflows (null in JSON) and its low end is 0, not the
        // denormal the product underflows to.
        const bool unbounded = !(1.96 * su < 700.0);
        q.Set("relative_standard_error", su);
        q.Set("ci95_low", unbounded ? 0.0 : p.value * std::exp(-1.96 * su));
        q.Set("ci95_high", unbounded ? INFINITY : p.value * std::exp(1.96 * su));
      } else {
        q.Set("standard_error", su);
        q.Set("ci95_low", p.value - 1.96 * su);
        q.Set("ci95_high", p.value + 1.96 * su);
      }
    }
    // The linearity check at the interval's ends (FitOptions::linearity_factor).
    for (size_t k = 0; k < free.size() && k < s.linearity_low.size(); ++k) {
      if (free[k] != static_cast<int>(i)) continue;
      if (!std::isnan(s.linearity_low[k])) q.Set("linearity_ratio_low", s.linearity_low[k]);
      if (!std::isnan(s.linearity_high[k])) q.Set("linearity_ratio_high", s.linearity_high[k]);
    }
    // Spread over the near-optimal starts.
    for (size_t k = 0; k < free.size(); ++k) {
      if (free[k] != static_cast<int>(i) || s.near_optimal_starts < 2) continue;
      q.Set("near_optimal_min", s.near_optimal_min[k]);
      q.Set("near_optimal_max", s.near_optimal_max[k]);
    }
    params.Append(q);
  }
  j.Set("parameters", params);
  j.Set("trials_initial", Trials(s.initial_trials));
  j.Set("trials", Trials(s.trials));
  JsonValue idf = JsonValue::Object();
  idf.Set("covariance_ok", s.covariance_ok);
  if (!s.covariance_message.empty()) idf.Set("covariance_message", s.covariance_message);
  idf.Set("algorithm", "ceres::Covariance DENSE_SVD, null_space_rank -1, scaled by 2 cost / (m - n) "
                       "and by the residual autocorrelation factor");
  idf.Set("variance_inflation", s.variance_inflation);
  idf.Set("confirming_starts", s.confirming_starts);
  if (s.near_optimal_starts < s.confirming_starts)
    idf.Set("caveat",
            "fewer near-optimal starts than confirming_starts: the intervals come from the local "
            "curvature, which cannot see other minima at the same cost, so no parameter is called "
            "determined (\"unconfirmed\"); --multistart N compares starts");
  else if (s.near_optimal_starts < 2)
    idf.Set("caveat",
            "one start only: the intervals come from the local curvature and can understate "
            "trade-offs between distant near-optimal solutions; --multistart N compares starts");
  JsonValue names = JsonValue::Array();
  for (int k : free) names.Append(specs[k].name);
  idf.Set("free_parameters", names);
  std::vector<double> sv(s.singular_values.data(), s.singular_values.data() + s.singular_values.size());
  idf.Set("jacobian_singular_values", JsonValue::Numbers(sv));
  JsonValue flat = JsonValue::Array();
  for (const std::string& f : s.flat_directions) flat.Append(f);
  idf.Set("flat_directions", flat);
  JsonValue pairs = JsonValue::Array();
  for (const std::string& p : s.correlated_pairs) pairs.Append(p);
  idf.Set("correlated_pairs", pairs);
  JsonValue und = JsonValue::Array();
  for (const std::string& u : s.undetermined) und.Append(u);
  idf.Set("undetermined", und);
  JsonValue reasons = JsonValue::Object();
  for (size_t k = 0; k < s.undetermined.size() && k < s.undetermined_reason.size(); ++k)
    reasons.Set(s.undetermined[k], s.undetermined_reason[k]);
  idf.Set("undetermined_reasons", reasons);
  {
    JsonValue v = JsonValue::Object();
    v.Set("fit_rmse_over_noise_floor", s.fit_noise_ratio);
    v.Set("validation_rmse_over_noise_floor", s.validation_noise_ratio);
    v.Set("limit", s.validation_ratio_limit);
    v.Set("consistent", s.validation_consistent);
    v.Set("held_out_trials", s.held_out_trials);
    if (!s.held_out_trials)
      v.Set("finding",
            "no validation trial was held out of the fit (none with data, or fitted jointly): "
            "the check does not apply, and the intervals are the local curvature's alone");
    else if (!s.validation_consistent)
      v.Set("finding",
            "the validation trials' RMSE / noise floor exceeds limit x the fit trials' (at least "
            "1): the fitted set is one of several minima of the fit trials' cost, so the "
            "intervals (local curvature) bound no parameter; fit the validation trials too, or "
            "compare starts (--multistart)");
    idf.Set("validation", v);
  }
  if (s.covariance_ok) {
    JsonValue corr = JsonValue::Array();
    for (int r = 0; r < s.correlation.rows(); ++r) {
      std::vector<double> row(s.correlation.cols());
      for (int c = 0; c < s.correlation.cols(); ++c) row[c] = s.correlation(r, c);
      corr.Append(JsonValue::Numbers(row));
    }
    idf.Set("correlation", corr);
  }
  j.Set("identifiability", idf);
  if (!s.profile_cost.empty()) {
    JsonValue pr = JsonValue::Object();
    pr.Set("k_theta_factor", JsonValue::Numbers(s.profile_k_theta_factor));
    pr.Set("t_z_factor", JsonValue::Numbers(s.profile_t_z_factor));
    pr.Set("cost_mm2", JsonValue::Numbers(s.profile_cost));
    j.Set("k_theta_t_z_profile", pr);
  }
  JsonValue starts = JsonValue::Array();
  for (const StartResult& r : s.starts) {
    JsonValue st = JsonValue::Object();
    st.Set("cost_mm2", r.cost);
    st.Set("iterations", r.iterations);
    st.Set("passes", r.passes);
    st.Set("successful_steps", r.successful_steps);
    st.Set("unsuccessful_steps", r.unsuccessful_steps);
    st.Set("residual_evaluations", static_cast<double>(r.residual_evaluations));
    st.Set("jacobian_evaluations", static_cast<double>(r.jacobian_evaluations));
    st.Set("secant_evaluations", static_cast<double>(r.secant_evaluations));
    st.Set("directional_evaluations", static_cast<double>(r.directional_evaluations));
    st.Set("jacobian_cache_hits", static_cast<double>(r.jacobian_cache_hits));
    st.Set("residual_cache_hits", static_cast<double>(r.residual_cache_hits));
    st.Set("tangent_fallbacks", static_cast<double>(r.tangent_fallbacks));
    st.Set("probe_retries", static_cast<double>(r.probe_retries));
    st.Set("frozen_columns", static_cast<double>(r.frozen_columns));
    st.Set("tangent_jacobian_evaluations", static_cast<double>(r.tangent_jacobians));
    st.Set("coarse_simulations", static_cast<double>(r.coarse_simulations));
    st.Set("coarse_iterations", r.coarse_iterations);
    st.Set("offset_pass_simulations", static_cast<double>(r.offset_simulations));
    st.Set("offset_pass_iterations", r.offset_iterations);
    if (std::isfinite(r.offset_cost)) st.Set("offset_pass_cost_mm2", r.offset_cost);
    if (std::isfinite(r.coarse_cost)) st.Set("coarse_cost_mm2", r.coarse_cost);
    st.Set("simulations", static_cast<double>(r.simulations));
    st.Set("message", r.message);
    starts.Append(st);
  }
  j.Set("starts", starts);
  j.Set("near_optimal_starts", s.near_optimal_starts);
  return j;
}

FitTableColumn MakeFitTableColumn(const std::string& specimen, const FitSummary& s) {
  FitTableColumn c;
  c.specimen = specimen;
  auto add = [&](const std::string& label, const std::string& a, const std::string& b) {
    c.labels.push_back(label);
    c.initial.push_back(a);
    c.optimized.push_back(b);
  };
  const auto& init = s.initial.specs();
  const auto& fin = s.final_parameters.specs();
  for (size_t i = 0; i < fin.size(); ++i) {
    const bool bound = i < s.at_bound.size() && s.at_bound[i];
    const std::string label = i < static_cast<size_t>(FieldElementParameters::kCount)
                                  ? fin[i].name + " (" + fin[i].unit + ")"
                                  : "iDisp " + fin[i].name.substr(fin[i].name.find(':') + 1) + " (mm)";
    add(label, Fmt(init[i].value), Fmt(fin[i].value) + (bound ? "*" : ""));
  }
  // A failed fit's "optimized" column is its start set: said so here.
  add("termination", "", FitTerminationName(s.termination));
  if (std::isfinite(s.validation_noise_ratio))
    add("validation check (RMSE / noise floor: validation vs fit)", "",
        Fmt(s.validation_noise_ratio) + " vs " + Fmt(s.fit_noise_ratio) +
            (s.validation_consistent ? ": consistent" : ": inconsistent, no parameter determined"));
  if (!s.options.rig.effects.empty()) {
    // The effects the model had (--effect): the fit is of that model.
    std::string effects;
    for (const EffectEntry& e : s.options.rig.effects.ToEntries()) {
      effects += (effects.empty() ? "" : "; ") + e.name;
      for (const auto& [k, v] : e.parameters)
        effects += " " + EffectSet::ParameterKey(e.name, k) + "=" + Fmt(v);
    }
    add("effects in the model", effects, effects);
  }
  add("simulations", "", std::to_string(s.simulations));
  add("wall time (s)", "", Fmt(s.wall_time));
  for (size_t t = 0; t < s.trials.size(); ++t) {
    const std::string name = s.trials[t].trial + " (" + (s.trials[t].role == "fit" ? "fit" : "validation") + ")";
    add(name + " RMSE (mm)", Fmt(units::MToMm(s.initial_trials[t].rmse)), Fmt(units::MToMm(s.trials[t].rmse)));
    add(name + " max disp. (mm)", Fmt(units::MToMm(s.initial_trials[t].max_simulated)),
        Fmt(units::MToMm(s.trials[t].max_simulated)));
    add(name + " NRMS", Fmt(s.initial_trials[t].nrms), Fmt(s.trials[t].nrms));
    const double floor = s.trials[t].noise_floor;
    add(name + " RMSE / noise floor", "", floor > 0 ? Fmt(s.trials[t].rmse / floor) : "");
  }
  return c;
}

std::string FitTableColumnToText(const FitTableColumn& c) {
  std::string out;
  for (size_t i = 0; i < c.labels.size(); ++i)
    out += c.labels[i] + "\t" + c.initial[i] + "\t" + c.optimized[i] + "\n";
  return out;
}

FitTableColumn FitTableColumnFromText(const std::string& specimen, const std::string& text) {
  FitTableColumn c;
  c.specimen = specimen;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t end = text.find('\n', pos);
    const std::string line = text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    pos = end == std::string::npos ? text.size() : end + 1;
    const size_t a = line.find('\t'), b = line.find('\t', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    c.labels.push_back(line.substr(0, a));
    c.initial.push_back(line.substr(a + 1, b - a - 1));
    c.optimized.push_back(line.substr(b + 1));
  }
  return c;
}

namespace {

// Rows in order of first appearance over the columns.
std::vector<std::string> AllLabels(const std::vector<FitTableColumn>& columns) {
  std::vector<std::string> labels;
  for (const FitTableColumn& c : columns)
    for (const std::string& l : c.labels)
      if (std::find(labels.begin(), labels.end(), l) == labels.end()) labels.push_back(l);
  return labels;
}

std::pair<std::string, std::string> Cells(const FitTableColumn& c, const std::string& label) {
  for (size_t i = 0; i < c.labels.size(); ++i)
    if (c.labels[i] == label) return {c.initial[i], c.optimized[i]};
  return {"", ""};
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

}  // namespace

std::string FitTableCsv(const std::vector<FitTableColumn>& columns) {
  std::string out = "parameter";
  for (const FitTableColumn& c : columns)
    out += "," + CsvCell(c.specimen + " initial") + "," + CsvCell(c.specimen + " optimized");
  out += "\n";
  for (const std::string& l : AllLabels(columns)) {
    out += CsvCell(l);
    for (const FitTableColumn& c : columns) {
      const auto cells = Cells(c, l);
      out += "," + CsvCell(cells.first) + "," + CsvCell(cells.second);
    }
    out += "\n";
  }
  return out;
}

std::string FitTableMarkdown(const std::vector<FitTableColumn>& columns) {
  std::string out = "| Parameters |", rule = "|---|";
  for (const FitTableColumn& c : columns) {
    out += " " + c.specimen + " initial | " + c.specimen + " optimized |";
    rule += "---|---|";
  }
  out += "\n" + rule + "\n";
  for (const std::string& l : AllLabels(columns)) {
    out += "| " + l + " |";
    for (const FitTableColumn& c : columns) {
      const auto cells = Cells(c, l);
      out += " " + cells.first + " | " + cells.second + " |";
    }
    out += "\n";
  }
  out += "\n`*`: the optimized value sits at its bound (as the thesis marks T_z of Table 4).\n";
  return out;
}

std::string FitHistoryTsv(const FitSummary& s) {
  std::string out =
      "start\titeration\taccepted\tcost_mm2\trmse_mm\tsimulations\ttangent_simulations\t"
      "simulation_equivalents\tcoarse_simulations\tcoarse\n";
  const double weight = kTangentSimulationWeight;
  const double coarse_weight = std::isfinite(s.coarse_cost_ratio) ? s.coarse_cost_ratio : 1.0;
  char buf[200];
  for (size_t k = 0; k < s.starts.size(); ++k) {
    const StartResult& r = s.starts[k];
    for (size_t i = 0; i < r.history_cost.size(); ++i) {
      const double rmse = s.fit_residuals > 0 ? std::sqrt(2.0 * r.history_cost[i] / s.fit_residuals) : NAN;
      const int accepted = i < r.history_accepted.size() ? r.history_accepted[i] : 1;
      const long sims = r.history_simulations[i];
      const long tangent =
          i < r.history_tangent_simulations.size() ? r.history_tangent_simulations[i] : 0;
      const long coarse_sims = i < r.history_coarse_simulations.size() ? r.history_coarse_simulations[i] : 0;
      const int coarse = i < r.history_coarse.size() ? r.history_coarse[i] : 0;
      // A candidate whose simulation failed has no cost (Ceres holds it as
      // the largest double): "failed" in both columns, not 1.8e308 and inf.
      const bool failed = IsFailedCandidateCost(r.history_cost[i]);
      char cost_cell[32], rmse_cell[32];
      std::snprintf(cost_cell, sizeof(cost_cell), failed ? "failed" : "%.10g", r.history_cost[i]);
      std::snprintf(rmse_cell, sizeof(rmse_cell), failed ? "failed" : "%.10g", rmse);
      std::snprintf(buf, sizeof(buf), "%zu\t%zu\t%d\t%s\t%s\t%ld\t%ld\t%.6g\t%ld\t%d\n", k + 1, i,
                    accepted, cost_cell, rmse_cell, sims, tangent,
                    static_cast<double>(sims - tangent) + weight * static_cast<double>(tangent) +
                        coarse_weight * static_cast<double>(coarse_sims),
                    coarse_sims, coarse);
      out += buf;
    }
  }
  return out;
}

SimulationsReached SimulationsToReach(const std::string& history_tsv, double rmse_mm) {
  std::istringstream in(history_tsv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream row(line);
    long start = 0, iteration = 0, simulations = 0;
    int accepted = 0;
    double cost = 0.0, rmse = 0.0;
    if (!(row >> start >> iteration >> accepted >> cost >> rmse >> simulations)) continue;
    SimulationsReached r;
    r.simulations = simulations;
    long tangent = 0, coarse_sims = 0;
    int coarse = 0;
    double equivalents = 0.0;
    if (row >> tangent >> equivalents) {
      r.tangent_simulations = tangent;
      r.equivalents = equivalents;
      if (row >> coarse_sims >> coarse) r.coarse_simulations = coarse_sims;
    } else {
      r.equivalents = static_cast<double>(simulations);
    }
    // A coarse pass's cost is the coarse model's, not the fit's.
    if (accepted == 1 && coarse == 0 && rmse <= rmse_mm) return r;
  }
  return {};
}

}  // namespace tessera
