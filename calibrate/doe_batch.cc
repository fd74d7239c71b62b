#include "calibrate/doe_batch.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "calibrate/fit_report.h"
#include "calibrate/specimen_objective.h"
#include "engine/units.h"
#include "io/atomic_file.h"
#include "io/json_writer.h"
#include "io/simulation_export.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

std::string Fmt(double v) { return FormatCell(v); }

double Rms(const std::vector<TrialEvaluation>& ev) {
  double s = 0.0;
  int n = 0;
  for (const TrialEvaluation& e : ev) {
    s += e.errors.rmse * e.errors.rmse * e.errors.samples;
    n += e.errors.samples;
  }
  return n ? std::sqrt(s / n) : NAN;
}

// A value from a table column written by `tessera calibrate` (label match).
std::string CeresCell(const fs::path& dir, const std::string& suffix) {
  std::ifstream in(dir / "table_column.tsv");
  std::string line;
  while (std::getline(in, line)) {
    const size_t a = line.find('\t'), b = line.rfind('\t');
    if (a == std::string::npos || a == b) continue;
    const std::string label = line.substr(0, a);
    if (label.size() >= suffix.size() && label.compare(label.size() - suffix.size(), suffix.size(), suffix) == 0)
      return line.substr(b + 1);
  }
  return "";
}

}  // namespace

DoeBatchSummary RunDoeBatch(const std::vector<std::string>& files, const DoeBatchOptions& o) {
  std::string error;
  if (!o.doe.IsValid(&error)) throw std::invalid_argument("DOE options: " + error);
  if (!o.rig.IsValid(&error)) throw std::invalid_argument("DOE options: rig: " + error);
  std::vector<SpecimenDescription> specimens;
  for (const std::string& f : files) specimens.push_back(LoadSpecimenYaml(f));
  // Bad data or geometry is bad input before the first design runs.
  for (const SpecimenDescription& d : specimens) CheckSpecimenInputs(d);
  MakeDirectories(o.out_dir);
  RemoveOrphanedTemporaries(o.out_dir);
  DoeBatchSummary summary;
  std::string table =
      "| specimen | DOE sine RMSE (mm) | DOE ramp RMSE (mm) | DOE simulations | Ceres sine RMSE (mm) | "
      "Ceres ramp RMSE (mm) | Ceres simulations | Ceres simulations to the DOE's RMSE | DOE / Ceres |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  for (const SpecimenDescription& d : specimens) {
    auto log = [&](const std::string& s) {
      if (o.log) o.log(d.name + ": " + s);
    };
    bool has_fit = false, has_validate = false;
    for (const TrialDescription& t : d.trials) {
      has_fit |= t.role == "fit" && t.data.has_value();
      has_validate |= t.role == "validate" && t.data.has_value();
    }
    if (!has_fit) {
      ++summary.skipped;
      log("no fit (sine) trial with data, skipped");
      continue;
    }
    try {
      const PreparedSpecimen p = PrepareSpecimen(d);
      const SpecimenObjective fit(p, "fit", o.rig);
      std::vector<std::string> names;
      for (const ObjectiveTrial& t : fit.trials()) names.push_back(t.description->name);
      const ParameterVector start(SelectParameterSet(d, "initial"), names, {}, ParameterBounds{});
      DoeOptions doe = o.doe;
      doe.progress = [&](int round, const std::string& stage, long evaluations, double best) {
        log("round " + std::to_string(round) + " " + stage + ", " + std::to_string(evaluations) +
            " evaluations, best RMS " + Fmt(best) + " mm");
      };
      const DoeSummary s = RunThesisDoe(fit, start, doe);
      std::vector<TrialEvaluation> fit_ev, val_ev;
      fit.Evaluate(s.final_parameters.Tissue(), s.final_parameters.Idisp(), nullptr, &fit_ev);
      long simulations = s.simulations;
      if (has_validate) {
        const SpecimenObjective val(p, "validate", o.rig);
        std::vector<double> idisp(val.num_trials(), s.final_parameters.Idisp().front());
        val.Evaluate(s.final_parameters.Tissue(), idisp, nullptr, &val_ev);
        simulations += val.simulations();
      }
      JsonValue j = JsonValue::Object();
      j.Set("specimen", d.name);
      j.Set("termination", ToString(s.termination));
      j.Set("message", s.message);
      j.Set("initial_rms_mm", s.initial_rms);
      j.Set("final_rms_mm", s.final_rms);
      j.Set("sine_rmse_mm", units::MToMm(Rms(fit_ev)));
      j.Set("ramp_rmse_mm", has_validate ? units::MToMm(Rms(val_ev)) : NAN);
      j.Set("simulations", static_cast<double>(simulations));
      j.Set("doe_simulations", static_cast<double>(s.simulations));
      j.Set("evaluations", static_cast<double>(s.evaluations));
      j.Set("failures", static_cast<double>(s.failures));
      j.Set("wall_time_s", s.wall_time);
      j.Set("time_step_s", o.rig.time_step);
      j.Set("fold_contact_friction", o.rig.fold_contact_friction);
      j.Set("contact_friction_disk", o.rig.contact_friction_disk);
      j.Set("rest_s", o.rig.rest_duration);
      j.Set("model_effects", EffectSetToJson(o.rig.effects));
      JsonValue params = JsonValue::Array();
      for (size_t i = 0; i < s.final_parameters.specs().size(); ++i) {
        const ParameterSpec& q = s.final_parameters.specs()[i];
        JsonValue v = JsonValue::Object();
        v.Set("name", q.name);
        v.Set("unit", q.unit);
        v.Set("initial", s.initial.specs()[i].value);
        v.Set("optimized", q.value);
        params.Append(v);
      }
      j.Set("parameters", params);
      JsonValue rounds = JsonValue::Array();
      for (const DoeRound& r : s.rounds) {
        JsonValue rr = JsonValue::Object();
        rr.Set("round", r.round);
        rr.Set("screening_design", r.screening_design);
        rr.Set("screening_runs", r.screening_runs);
        rr.Set("ccd_design", r.ccd_design);
        rr.Set("ccd_runs", r.ccd_runs);
        JsonValue sig = JsonValue::Array();
        for (const DoeEffect& e : r.effects)
          if (e.significant) sig.Append(e.name + " (p = " + Fmt(e.p) + ")");
        rr.Set("significant", sig);
        rr.Set("rms_before_mm", r.rms_before);
        rr.Set("rms_after_mm", r.rms_after);
        rr.Set("best_from", r.best_from);
        rounds.Append(rr);
      }
      j.Set("rounds", rounds);
      const fs::path dir = fs::path(o.out_dir) / d.name;
      MakeDirectories(dir.string());
      RemoveOrphanedTemporaries(dir.string());
      WriteFileAtomically((dir / "doe.json").string(), j.Dump());
      ++summary.done;
      log("DOE " + std::string(ToString(s.termination)) + ", RMS " + Fmt(s.initial_rms) + " -> " +
          Fmt(s.final_rms) + " mm, " + std::to_string(simulations) + " simulations");
      // Ceres's simulations until its fit RMSE first matched the DOE's final
      // one (the thesis baseline: at most 1/5 of the DOE's), from the
      // calibration's history.tsv.
      std::string to_reach = "- | -";
      if (fs::exists(dir / "history.tsv")) {
        const SimulationsReached n =
            SimulationsToReach(ReadFileText((dir / "history.tsv").string()), s.final_rms);
        if (n.simulations > 0) {
          // Tangent simulations count at their measured cost.
          char cell[96];
          if (n.tangent_simulations > 0)
            std::snprintf(cell, sizeof(cell), "%ld (%ld with tangents: %.0f equivalents) | %.1f",
                          n.simulations, n.tangent_simulations, n.equivalents,
                          static_cast<double>(s.simulations) / n.equivalents);
          else
            std::snprintf(cell, sizeof(cell), "%ld | %.1f", n.simulations,
                          static_cast<double>(s.simulations) / n.equivalents);
          to_reach = cell;
        } else {
          to_reach = "never | -";
        }
      }
      table += "| " + d.name + " | " + Fmt(units::MToMm(Rms(fit_ev))) + " | " +
               (has_validate ? Fmt(units::MToMm(Rms(val_ev))) : "-") + " | " +
               std::to_string(simulations) + " | " + CeresCell(dir, "(fit) RMSE (mm)") + " | " +
               CeresCell(dir, "(validation) RMSE (mm)") + " | " + CeresCell(dir, "simulations") +
               " | " + to_reach + " |\n";
    } catch (const std::exception& e) {
      ++summary.failed;
      summary.failed_specimens.push_back(d.name);
      log(std::string("FAILED: ") + e.what());
    }
  }
  WriteFileAtomically(o.out_dir + "/doe_vs_ceres.md",
                      table + "\nCeres columns from DIR/<specimen>/table_column.tsv of "
                              "`tessera calibrate --out DIR` (empty when it has not run there). "
                              "With several trials per role, the first one's value.\n");
  return summary;
}

}  // namespace tessera
