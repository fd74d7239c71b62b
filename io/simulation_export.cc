#include "io/simulation_export.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "engine/units.h"
#include "io/atomic_file.h"

namespace tessera {

JsonValue EffectSetToJson(const EffectSet& effects) {
  JsonValue out = JsonValue::Array();
  for (const EffectEntry& e : effects.ToEntries()) {
    JsonValue j = JsonValue::Object();
    j.Set("name", e.name);
    JsonValue p = JsonValue::Object();
    for (const auto& [k, v] : e.parameters) p.Set(EffectSet::ParameterKey(e.name, k), v);
    j.Set("parameters", p);
    out.Append(j);
  }
  return out;
}
namespace {

const char* TerminationName(TrialTermination t) {
  switch (t) {
    case TrialTermination::kCompleted: return "completed";
    case TrialTermination::kUnstable: return "unstable";
    case TrialTermination::kFailed: return "failed";
  }
  return "unknown";
}

JsonValue Vector(const Eigen::Vector3d& v) {
  return JsonValue::Numbers({v.x(), v.y(), v.z()});
}

}  // namespace

JsonValue FieldElementParametersToJson(const FieldElementParameters& t) {
  using namespace units;
  const double kN = kNewtonPerMetrePerNewtonPerMillimetre;
  const double kT = kNewtonMetrePerRadianPerNewtonMillimetrePerDegree;
  JsonValue j = JsonValue::Object();
  j.Set("k_theta_N_per_mm", t.k_theta / kN);
  j.Set("k_theta_r_N_per_mm", t.k_theta_r / kN);
  j.Set("k_theta_z_N_per_mm", t.k_theta_z / kN);
  j.Set("k_r_N_per_mm", t.k_r / kN);
  j.Set("k_rz_N_per_mm", t.k_rz / kN);
  j.Set("k_z_N_per_mm", t.k_z / kN);
  j.Set("t_theta_Nmm_per_deg", t.t_theta / kT);
  j.Set("t_r_Nmm_per_deg", t.t_r / kT);
  j.Set("t_z_Nmm_per_deg", t.t_z / kT);
  j.Set("damping_ratio_s", t.damping_ratio);
  j.Set("toe_half_length_mm", MToMm(t.toe_half_length));
  return j;
}

JsonValue ParameterSetToJson(const ParameterSet& p) {
  JsonValue j = FieldElementParametersToJson(p.tissue);
  j.Set("initial_displacement_mm", units::MToMm(p.initial_displacement));
  return j;
}

std::vector<std::string> WriteTrialExport(const std::string& dir, const TrialExport& e,
                                          bool with_poses) {
  MakeDirectories(dir);
  RemoveOrphanedTemporaries(dir);
  const TrialSeries& s = e.result.series;
  const TrialSummary& sum = e.result.summary;
  std::string csv;
  if (e.synthetic) csv += "# synthetic: true\n";
  csv += "# tessera simulate: specimen " + e.specimen + ", trial " + e.trial +
         ", parameters " + e.parameter_set + "\n";
  char line[160];
  if (e.errors) {
    // At the data's sample times; force interpolated from the output grid.
    csv += "time_s,force_N,displacement_mm,measured_displacement_mm,residual_mm\n";
    const ErrorMeasures& m = *e.errors;
    size_t j = 0;
    for (size_t i = 0; i < m.time.size(); ++i) {
      while (j + 2 < s.time.size() && s.time[j + 1] < m.time[i]) ++j;
      const double u = s.time.size() > 1 ? std::clamp((m.time[i] - s.time[j]) /
                                                          (s.time[j + 1] - s.time[j]), 0.0, 1.0)
                                          : 0.0;
      const double f = s.force[j] + u * (s.force[std::min(j + 1, s.force.size() - 1)] - s.force[j]);
      std::snprintf(line, sizeof(line), "%.4f,%.6g,%.9g,%.9g,%.9g\n", m.time[i], f,
                    units::MToMm(m.simulated[i]), units::MToMm(m.measured[i]),
                    units::MToMm(m.simulated[i] - m.measured[i]));
      csv += line;
    }
  } else {
    csv += "time_s,force_N,displacement_mm\n";
    for (size_t i = 0; i < s.time.size(); ++i) {
      std::snprintf(line, sizeof(line), "%.4f,%.6g,%.9g\n", s.time[i], s.force[i],
                    units::MToMm(s.displacement[i]));
      csv += line;
    }
  }
  const std::string csv_path = dir + "/" + e.trial + ".csv";
  WriteFileAtomically(csv_path, csv);

  JsonValue j = JsonValue::Object();
  j.Set("specimen", e.specimen);
  j.Set("trial", e.trial);
  j.Set("synthetic", e.synthetic);
  j.Set("parameter_set", e.parameter_set);
  j.Set("parameters", ParameterSetToJson(e.parameters));
  j.Set("status", TerminationName(sum.termination));
  j.Set("message", sum.message);
  // A trial that did not complete has no maximum or error measures (null),
  // whatever part of its curve it left: not 0.
  const bool completed = sum.ok();
  j.Set("max_displacement_mm", completed ? units::MToMm(sum.max_displacement) : NAN);
  if (e.errors) {
    // The columns of thesis Table 8.
    JsonValue err = JsonValue::Object();
    err.Set("rmse_mm", completed ? units::MToMm(e.errors->rmse) : NAN);
    err.Set("max_measured_displacement_mm", units::MToMm(e.errors->max_measured));
    err.Set("max_simulated_displacement_mm", completed ? units::MToMm(e.errors->max_simulated) : NAN);
    err.Set("nrms", completed ? e.errors->nrms : NAN);
    err.Set("samples", e.errors->samples);
    if (std::isfinite(e.noise_floor)) {
      err.Set("noise_floor_mm", units::MToMm(e.noise_floor));
      err.Set("rmse_over_noise_floor",
              completed && e.noise_floor > 0 ? e.errors->rmse / e.noise_floor : NAN);
    }
    j.Set("errors", err);
    j.Set("preprocessing", e.preprocessing);
    if (e.residual_signature) j.Set("residual_signature", *e.residual_signature);
  }
  j.Set("effects", e.effects);
  j.Set("steps", sum.steps);
  j.Set("time_step_s", sum.time_step);
  j.Set("fold_contact_friction", sum.fold_contact_friction);
  j.Set("contact_friction_disk", sum.contact_friction_disk);
  j.Set("rest_s", sum.rest_duration);
  j.Set("wall_time_s", sum.wall_time);
  j.Set("max_equilibrium_error", sum.max_equilibrium_error);
  j.Set("max_contact_friction_over_mu_fn", sum.max_contact_friction_ratio);
  j.Set("contact_friction_above_disk_steps", static_cast<double>(sum.contact_friction_above_disk_steps));
  j.Set("contact_friction_disk_resolves", static_cast<double>(sum.contact_friction_disk_resolves));
  // Horn reactions at the sample of maximum applied force.
  if (!s.force.empty()) {
    const size_t k = static_cast<size_t>(
        std::max_element(s.force.begin(), s.force.end()) - s.force.begin());
    JsonValue h = JsonValue::Object();
    h.Set("time_s", s.time[k]);
    h.Set("applied_force_N", s.force[k]);
    h.Set("first_horn_on_meniscus_N", Vector(s.horn_reaction_first[k]));
    h.Set("last_horn_on_meniscus_N", Vector(s.horn_reaction_last[k]));
    h.Set("equilibrium_error", s.equilibrium_error[k]);
    j.Set("horn_reactions_at_max_force", h);
  }
  JsonValue a = JsonValue::Object();
  a.Set("criterion_met", e.alignment.criterion_met);
  a.Set("increments", e.alignment.increments);
  a.Set("lowered_mm", units::MToMm(e.alignment.lowered));
  a.Set("peak_force_N", e.alignment.peak_force);
  a.Set("residual_change_N", e.alignment.residual_change);
  a.Set("message", e.alignment.message);
  j.Set("alignment", a);
  JsonValue w = JsonValue::Array();
  for (const std::string& msg : sum.warnings) w.Append(msg);
  j.Set("warnings", w);
  if (with_poses) {
    JsonValue poses = JsonValue::Array();
    if (s.pose_time.size() != s.poses.size())
      throw std::logic_error("WriteTrialExport: " + std::to_string(s.poses.size()) + " poses but " +
                             std::to_string(s.pose_time.size()) + " pose times");
    for (size_t i = 0; i < s.poses.size(); ++i) {
      JsonValue frame = JsonValue::Object();
      frame.Set("time_s", s.pose_time[i]);
      JsonValue segs = JsonValue::Array();
      for (const SegmentPose& p : s.poses[i]) {
        JsonValue seg = JsonValue::Object();
        seg.Set("p_WoSo_W_mm", Vector(p.p_WoSo_W * 1e3));
        seg.Set("q_WS_wxyz",
                JsonValue::Numbers({p.q_WS.w(), p.q_WS.x(), p.q_WS.y(), p.q_WS.z()}));
        segs.Append(seg);
      }
      frame.Set("segments", segs);
      poses.Append(frame);
    }
    const std::string poses_path = dir + "/" + e.trial + ".poses.json";
    WriteFileAtomically(poses_path, poses.Dump(1));
  }
  const std::string json_path = dir + "/" + e.trial + ".json";
  WriteFileAtomically(json_path, j.Dump());
  return {csv_path, json_path};
}

}  // namespace tessera
