#include "io/indentation_export.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "engine/units.h"
#include "fixtures/indentation_moduli.h"
#include "io/atomic_file.h"
#include "io/json_writer.h"
#include "io/simulation_export.h"

namespace tessera {
namespace {

constexpr double kMpaPerPa = 1e-6;

// The moduli of (load, depth) on the site, null where a modulus is not
// defined (a depth of 0 or beyond the sphere).
JsonValue ModuliJson(const IndentationSiteDescription& site, double load, double depth) {
  IndentationPoint p;
  p.load = load;
  p.depth = depth;
  p.indenter_radius = site.rig.indenter_radius;
  p.thickness = site.rig.grid.thickness;
  JsonValue j = JsonValue::Object();
  j.Set("load_N", load);
  j.Set("depth_mm", units::MToMm(depth));
  const bool defined = load > 0.0 && depth > 0.0 && depth < 2.0 * p.indenter_radius;
  j.Set("hertz_MPa", defined ? HertzModulus(p) * kMpaPerPa : NAN);
  j.Set("waters_MPa", defined ? WatersModulus(p) * kMpaPerPa : NAN);
  return j;
}

JsonValue LawJson(const PenaltyContactLaw& law) {
  JsonValue j = JsonValue::Object();
  j.Set("stiffness_N_per_mm_pow", units::ContactStiffnessToNPerMmPow(law.stiffness, law.exponent));
  j.Set("exponent", law.exponent);
  j.Set("damping_N_s_per_m", law.damping);
  j.Set("dmax_mm", units::MToMm(law.dmax));
  j.Set("mu_static", law.mu_static);
  j.Set("mu_dynamic", law.mu_dynamic);
  j.Set("stiction_velocity_mm_per_s", units::MToMm(law.stiction_velocity));
  j.Set("friction_velocity_mm_per_s", units::MToMm(law.friction_velocity));
  return j;
}

}  // namespace

const char* IndentationTerminationName(IndentationTermination t) {
  switch (t) {
    case IndentationTermination::kCompleted:
      return "completed";
    case IndentationTermination::kUnstable:
      return "unstable";
    case IndentationTermination::kFailed:
      return "failed";
    case IndentationTermination::kOutOfRange:
      return "out of range";
  }
  return "failed";
}

std::vector<std::string> WriteIndentationExport(const std::string& dir,
                                                const IndentationSiteDescription& site,
                                                const IndentationTrialDescription& trial,
                                                const IndentationOptions& options,
                                                const IndentationResult& result,
                                                const std::vector<std::pair<std::string, JsonValue>>&
                                                    extra_sections) {
  MakeDirectories(dir);
  RemoveOrphanedTemporaries(dir);
  const IndentationSeries& s = result.series;
  const IndentationSummary& sum = result.summary;
  std::string csv = "# tessera indent: site " + site.name + ", trial " + trial.name + "\n";
  csv += "time_s,force_N,depth_mm,reaction_N,contacts\n";
  char line[160];
  // Times to 0.1 ms (the output grid's), unless that would print a row's
  // time as its predecessor's (an end state a fraction of 0.1 ms after the
  // last grid time, with steps down to 1e-5 s): then to 9 digits, so the
  // column always increases.
  char previous[32] = "", time[32];
  for (size_t i = 0; i < s.time.size(); ++i) {
    std::snprintf(time, sizeof(time), "%.4f", s.time[i]);
    if (i > 0 && std::strcmp(time, previous) == 0) std::snprintf(time, sizeof(time), "%.9g", s.time[i]);
    std::snprintf(line, sizeof(line), "%s,%.6g,%.9g,%.9g,%d\n", time, s.force[i], units::MToMm(s.depth[i]),
                  s.reaction[i], s.contacts[i]);
    csv += line;
    std::snprintf(previous, sizeof(previous), "%s", time);
  }
  const std::string csv_path = dir + "/" + trial.name + ".csv";
  WriteFileAtomically(csv_path, csv);

  const IndentationRig& rig = site.rig;
  JsonValue j = JsonValue::Object();
  j.Set("site", site.name);
  j.Set("trial", trial.name);
  j.Set("source_file", site.source_file);
  JsonValue layer = JsonValue::Object();
  layer.Set("thickness_mm", units::MToMm(rig.grid.thickness));
  layer.Set("piece_size_mm", units::MToMm(rig.grid.piece_size));
  layer.Set("patch_radius_mm", units::MToMm(rig.grid.patch_radius));
  layer.Set("pieces", sum.pieces);
  layer.Set("pieces_fixed_to_bone", !rig.bond.has_value());
  j.Set("layer", layer);
  if (rig.bond) j.Set("bond", FieldElementParametersToJson(*rig.bond));  // the site file's keys
  j.Set("indenter_radius_mm", units::MToMm(rig.indenter_radius));
  j.Set("contact", LawJson(rig.contact));
  j.Set("time_step_s", options.time_step);
  j.Set("settle_s", options.settle_duration);
  j.Set("status", IndentationTerminationName(sum.termination));
  j.Set("message", sum.message);
  const bool completed = sum.ok();
  j.Set("max_depth_mm", completed ? units::MToMm(sum.max_depth) : NAN);
  // The end state (the profile's end, IndentationSummary::end_*), which is
  // the CSV's last row.
  j.Set("final_depth_mm", completed ? units::MToMm(sum.end_depth) : NAN);
  j.Set("max_contacts", sum.max_contacts);
  j.Set("final_equilibrium_error", completed ? sum.final_equilibrium_error : NAN);
  j.Set("steps", sum.steps);
  j.Set("wall_time_s", sum.wall_time);
  if (completed) {
    JsonValue moduli = JsonValue::Object();
    moduli.Set("model", ModuliJson(site, sum.end_force, sum.end_depth));
    if (trial.thesis_depth) moduli.Set("thesis", ModuliJson(site, sum.end_force, *trial.thesis_depth));
    j.Set("moduli", moduli);
  }
  for (const auto& [key, value] : extra_sections) j.Set(key, value);
  const std::string json_path = dir + "/" + trial.name + ".json";
  WriteFileAtomically(json_path, j.Dump() + "\n");
  return {csv_path, json_path};
}

}  // namespace tessera
