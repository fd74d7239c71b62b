#include "calibrate/calibration_batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include "calibrate/fit_options_json.h"
#include "calibrate/fit_report.h"
#include "calibrate/nominal_sets.h"
#include "calibrate/parameter_vector.h"
#include "calibrate/specimen_objective.h"
#include "calibrate/trial_export.h"
#include "io/atomic_file.h"
#include "io/specimen_pipeline.h"
#include "io/specimen_yaml.h"
#include "io/trial_data.h"
#include "io/yaml_file.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

std::string Fmt(double v) { return FormatCell(v); }

// Tables 9 and 10: nominal sets over the fitted specimens (a usable fit:
// fit.json's termination not "failed", and its optimized set), and every
// fitted specimen's trials rerun with each (own x_l and iDisp). Table 9 in
// the thesis's units (N/mm, N*mm/deg, s), as Tables 4-7 and the specimen
// files; nominal.csv holds Table 10, nominal_sets.csv Table 9. With fewer
// than two fitted specimens there are no nominal sets: tables an earlier
// batch wrote here are removed, never left to describe other fits.
template <typename Log>
void WriteNominalTables(const std::vector<SpecimenDescription>& specimens, const BatchOptions& o,
                        Log& log) {
  struct Fitted {
    const SpecimenDescription* d;
    ParameterSetFile set;
  };
  std::vector<Fitted> fitted;
  for (const SpecimenDescription& d : specimens) {
    const fs::path dir = fs::path(o.out_dir) / d.name;
    const fs::path f = dir / "optimized_set.yaml";
    if (!fs::exists(f) || !fs::exists(dir / "fit.json")) continue;
    try {
      const YAML::Node root = LoadYamlFile((dir / "fit.json").string());  // JSON is YAML
      if (!root["termination"] ||
          root["termination"].as<std::string>() == FitTerminationName(FitTermination::kFailed))
        continue;
    } catch (const std::exception&) {
      continue;  // unreadable: not a fit to average
    }
    fitted.push_back({&d, LoadParameterSetYaml(f.string(), d)});
  }
  if (fitted.size() < 2) {
    for (const char* name : {"nominal.md", "nominal.csv", "nominal_sets.csv"}) fs::remove(fs::path(o.out_dir) / name);
    return;
  }
  std::vector<FieldElementParameters> sets;
  for (const Fitted& f : fitted) sets.push_back(f.set.set.tissue);
  const NominalSets nominal = ComputeNominalSets(sets);
  const std::vector<std::pair<std::string, FieldElementParameters>> named = {
      {"Mean", nominal.mean}, {"Median", nominal.median}, {"Average", nominal.average}};
  std::string md = "## Nominal values over " + std::to_string(nominal.specimens) +
                   " fitted specimens (thesis Table 9)\n\n| parameter | Mean | Median | Average |\n|---|---|---|---|\n";
  std::string sets_csv = "parameter,unit,mean,median,average\n";
  const auto& names = FieldElementParameters::Names();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    if (std::string(names[i]) == "toe_half_length") continue;  // no nominal value (5.2.1)
    const double k = ThesisUnitsPerSi(i);
    const std::string mean = Fmt(nominal.mean.ToArray()[i] * k), median = Fmt(nominal.median.ToArray()[i] * k),
                      average = Fmt(nominal.average.ToArray()[i] * k);
    md += std::string("| ") + names[i] + " (" + ThesisUnit(i) + ") | " + mean + " | " + median + " | " + average + " |\n";
    sets_csv += std::string(names[i]) + "," + ThesisUnit(i) + "," + mean + "," + median + "," + average + "\n";
  }
  md += "\nx_l and iDisp have no nominal value: each specimen keeps its own.\n\n"
        "## RMS errors with the nominal sets (thesis Table 10)\n\n| specimen | trial | Mean (mm) | Median (mm) | Average (mm) |\n|---|---|---|---|---|\n";
  std::string csv = "specimen,trial,role,mean_rmse_mm,median_rmse_mm,average_rmse_mm\n";
  for (const Fitted& f : fitted) {
    const PreparedSpecimen p = PrepareSpecimen(*f.d);
    const SpecimenObjective all(p, "", o.fit.rig);
    std::vector<double> idisp;
    for (const ObjectiveTrial& t : all.trials()) idisp.push_back(f.set.InitialDisplacement(*t.description));
    std::vector<std::vector<TrialEvaluation>> ev(named.size());
    for (size_t s = 0; s < named.size(); ++s)
      all.Evaluate(WithOwnToe(named[s].second, f.set.set.tissue), idisp, nullptr, &ev[s]);
    for (int t = 0; t < all.num_trials(); ++t) {
      const std::string trial = all.trials()[t].description->name;
      md += "| " + f.d->name + " | " + trial + " (" + all.trials()[t].description->role + ") |";
      csv += f.d->name + "," + trial + "," + all.trials()[t].description->role;
      for (size_t s = 0; s < named.size(); ++s) {
        const TrialEvaluation& e = ev[s][t];
        const std::string cell = e.ok ? Fmt(e.errors.rmse * 1e3) : "failed";
        md += " " + cell + " |";
        csv += "," + (e.ok ? Fmt(e.errors.rmse * 1e3) : std::string(""));
      }
      md += "\n";
      csv += "\n";
    }
    log(f.d->name + ": rerun with the nominal sets", false);
  }
  WriteFileAtomically(o.out_dir + "/nominal.md", md);
  WriteFileAtomically(o.out_dir + "/nominal.csv", csv);
  WriteFileAtomically(o.out_dir + "/nominal_sets.csv", sets_csv);
}

// What a fit.json says about a resumed batch's specimen.
enum class EarlierFit {
  kNone,          // no fit.json, unreadable, or failed: fit (again)
  kFinished,      // finished with these inputs: skip
  kUnfingerprinted,  // finished, written before fingerprints: skip, said so
  kStale,         // finished with other inputs: fit again
};

// Whether `fit_json` holds a finished fit for a resumed batch: written (last
// and atomically, so whole), not failed, and made from the same inputs
// (its inputs_fingerprint, InputsFingerprint). A failed fit (an unusable
// solution: termination "failed") is fitted again, as a specimen whose fit
// threw (error.txt, no fit.json) is.
EarlierFit FinishedFit(const fs::path& fit_json, const std::string& fingerprint) {
  if (!fs::exists(fit_json)) return EarlierFit::kNone;
  try {
    const YAML::Node root = LoadYamlFile(fit_json.string());  // JSON is YAML
    if (!root["termination"] || root["termination"].as<std::string>() == FitTerminationName(FitTermination::kFailed))
      return EarlierFit::kNone;
    const YAML::Node f = root["inputs_fingerprint"];
    if (!f) return EarlierFit::kUnfingerprinted;
    return f.as<std::string>() == fingerprint ? EarlierFit::kFinished : EarlierFit::kStale;
  } catch (const std::exception&) {
    return EarlierFit::kNone;  // unreadable: fit again
  }
}

// FNV-1a (64 bit) of bytes, continued from h.
std::uint64_t Fnv1a(std::uint64_t h, const std::string& bytes) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

std::string InputsFingerprint(const SpecimenDescription& d, const FitOptions& options) {
  // Each part's length before its bytes, so no two different inputs
  // concatenate to the same stream.
  std::uint64_t h = 14695981039346656037ull;
  auto add = [&](const std::string& bytes) {
    h = Fnv1a(h, std::to_string(bytes.size()) + ":");
    h = Fnv1a(h, bytes);
  };
  add(ReadFileText(d.source_file));
  if (d.stl) add(ReadFileText(d.stl->path));
  for (const TrialDescription& t : d.trials)
    if (t.data) add(ReadFileText(t.data->file));
  add(FitOptionsToJson(options).Dump());
  char text[32];
  std::snprintf(text, sizeof(text), "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return text;
}

namespace {

// Every trial of the specimen simulated at the fit's optimum with the fit's
// rig options, as `tessera simulate SPECIMEN --params optimized_set.yaml`
// writes it when given the same --time-step, --rest, --fold-friction and
// --effect (the same parameters and iDisps, read back from the file):
// <trials_dir>/<trial>.csv and .json, for `tessera report`. The folder is
// replaced whole, so no curve of an earlier fit stays beside this one's.
void WriteOptimumTrials(const PreparedSpecimen& prepared, const std::string& optimized_set_file,
                        const RigOptions& rig, const std::string& trials_dir) {
  const SpecimenDescription& d = prepared.description;
  const ParameterSetFile chosen = LoadParameterSetYaml(optimized_set_file, d);
  const AlignmentSummary aligned =
      AlignInVBlock(prepared.rig, SelectParameterSet(d, "initial").tissue, rig);
  fs::remove_all(trials_dir);
  if (!aligned.ok) return;  // the fit aligned the same way; nothing to draw if not
  for (const TrialDescription& t : d.trials) {
    std::optional<MeasuredTrial> measured;
    if (t.data) measured = LoadMeasuredTrial(*t.data);
    const TrialExport e = SimulateTrialExport(prepared, t, measured ? &*measured : nullptr,
                                              aligned, chosen, rig);
    WriteTrialExport(trials_dir, e, false);
  }
}

}  // namespace

BatchSummary RunCalibrationBatch(const std::vector<std::string>& files, const BatchOptions& o) {
  std::string error;
  if (!o.fit.IsValid(&error)) throw std::invalid_argument("fit options: " + error);
  if (o.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw std::invalid_argument("--shard K/N needs 1 <= K <= N");
  const bool sharded = o.shard_count > 1;
  std::vector<SpecimenDescription> specimens;
  for (const std::string& f : files) {
    specimens.push_back(LoadSpecimenYaml(f));
    SelectParameterSet(specimens.back(), o.fit.start_set);
  }
  // A single trial's iDisp to hold ("initial_displacement:<trial>") must be
  // a fit trial of every specimen that has one: bad input now, not a failed fit.
  const std::string per_trial = "initial_displacement:";
  for (const std::string& f : o.fit.frozen) {
    if (f.rfind(per_trial, 0) != 0) continue;
    const std::string trial = f.substr(per_trial.size());
    for (const SpecimenDescription& d : specimens) {
      auto fitted = [](const TrialDescription& t) { return t.role == "fit" && t.data.has_value(); };
      const bool has_fit = std::any_of(d.trials.begin(), d.trials.end(), fitted);
      const bool found = std::any_of(d.trials.begin(), d.trials.end(),
                                     [&](const TrialDescription& t) { return fitted(t) && t.name == trial; });
      if (has_fit && !found)
        throw std::invalid_argument(d.source_file + ": frozen '" + f + "': no fit trial '" + trial + "'");
    }
  }
  // Every data file is read and preprocessed now, so a bad file is bad input
  // (file, row and column in the message) before any fit starts.
  // So is the geometry (segmentation, v-block) each specimen's fit builds.
  for (const SpecimenDescription& d : specimens) CheckSpecimenInputs(d);
  for (size_t i = 0; i < specimens.size(); ++i)
    for (size_t j = i + 1; j < specimens.size(); ++j)
      if (specimens[i].name == specimens[j].name)
        throw std::invalid_argument(specimens[j].source_file + ": specimen name '" +
                                    specimens[j].name + "' is also used by " +
                                    specimens[i].source_file);
  MakeDirectories(o.out_dir);
  // What a killed run was writing when it died (its summary tables) goes;
  // each specimen's folder is cleaned when its fit starts.
  RemoveOrphanedTemporaries(o.out_dir);
  BatchSummary summary;
  std::mutex mutex;
  const auto t0 = std::chrono::steady_clock::now();
  auto log = [&](const std::string& line, bool transient) {
    if (o.log) o.log(line, transient);
  };
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::atomic<size_t> next{0};
  const size_t n = specimens.size();
  // The batch's cores (jobs x threads per fit) are shared among the fits
  // still running: a fit alone at the end of a batch uses them all.
  const int cores = o.jobs * std::max(1, o.fit.threads);
  std::atomic<int> running{0};
  struct Running {
    std::atomic<int>* count;
    explicit Running(std::atomic<int>* c) : count(c) { ++*count; }
    ~Running() { --*count; }
  };
  auto worker = [&] {
    for (size_t i = next++; i < n; i = next++) {
      const SpecimenDescription& d = specimens[i];
      if (static_cast<int>(i % o.shard_count) != o.shard_index) {
        std::lock_guard<std::mutex> lock(mutex);
        ++summary.other_shards;
        continue;
      }
      const fs::path dir = fs::path(o.out_dir) / d.name;
      bool has_fit_trial = false;
      for (const TrialDescription& t : d.trials) has_fit_trial |= t.role == "fit" && t.data.has_value();
      if (!has_fit_trial) {
        std::lock_guard<std::mutex> lock(mutex);
        ++summary.skipped;
        summary.messages.push_back(d.name + ": no fit (sine) trial with data, nothing to calibrate");
        log("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + d.name +
                ": no fit (sine) trial with data, skipped",
            false);
        continue;
      }
      const std::string fingerprint = InputsFingerprint(d, o.fit);
      const EarlierFit earlier = o.force ? EarlierFit::kNone : FinishedFit(dir / "fit.json", fingerprint);
      if (earlier == EarlierFit::kFinished || earlier == EarlierFit::kUnfingerprinted) {
        std::lock_guard<std::mutex> lock(mutex);
        ++summary.skipped;
        log("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + d.name +
                (earlier == EarlierFit::kFinished
                     ? ": fit.json exists, skipped (--force refits; a failed fit is fitted again)"
                     : ": fit.json exists (written before inputs were fingerprinted, so not checked "
                       "against the inputs), skipped (--force refits)"),
            false);
        continue;
      }
      if (earlier == EarlierFit::kStale) {
        std::lock_guard<std::mutex> lock(mutex);
        ++summary.refitted_stale;
        log("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + d.name +
                ": fit.json was made from other inputs (the specimen file, its data or geometry, or the "
                "fit options changed): fitted again",
            false);
      }
      try {
        MakeDirectories(dir.string());
        RemoveOrphanedTemporaries(dir.string());
        // A refit (--force, or an earlier fit that failed) first removes
        // the marker of a finished fit and the earlier fit's curves: a run
        // killed or failing before the new fit.json leaves a folder that
        // counts as unfinished, never the old fit.json beside new files.
        fs::remove(dir / "fit.json");
        fs::remove(dir / "optimized_set.yaml");
        fs::remove_all(dir / "trials");
        const PreparedSpecimen prepared = PrepareSpecimen(d);
        const Running counted(&running);
        FitOptions fo = o.fit;
        if (!fo.threads_now)
          fo.threads_now = [&] { return std::max(o.fit.threads, cores / std::max(1, running.load())); };
        fo.progress = [&, i](int start, int iteration, double cost, long simulations) {
          char buf[256], cost_text[32];
          // A candidate whose simulation failed has no cost (Ceres: the largest double).
          std::snprintf(cost_text, sizeof(cost_text), IsFailedCandidateCost(cost) ? "failed" : "%.6g mm^2", cost);
          std::snprintf(buf, sizeof(buf), "[%zu/%zu] %s start %d iteration %d cost %s simulations %ld elapsed %.0f s",
                        i + 1, n, d.name.c_str(), start + 1, iteration, cost_text, simulations, elapsed());
          std::lock_guard<std::mutex> lock(mutex);
          log(buf, true);
        };
        const FitSummary fit = FitSpecimen(prepared, fo);
        const FitTableColumn column = MakeFitTableColumn(d.name, fit);
        // The table column first, fit.json last: fit.json marks the
        // specimen finished for a resumed batch.
        WriteFileAtomically((dir / "table_column.tsv").string(), FitTableColumnToText(column));
        std::vector<std::string> fitted_trials;
        for (const TrialFit& t : fit.trials)
          if (t.role == "fit") fitted_trials.push_back(t.trial);
        // A failed fit has no optimized set (its end point is its start):
        // no optimized_set.yaml, so nothing reruns or averages it as one.
        // The curves are a by-product: a failure to write them is logged
        // and the finished fit is kept (fit.json below).
        std::string curves_error;
        if (fit.IsSolutionUsable()) {
          WriteFileAtomically(
              (dir / "optimized_set.yaml").string(),
              ParameterSetToYaml(d.name, fit.FittedSet(0), fitted_trials, fit.final_parameters.Idisp(),
                                 "Written by `tessera calibrate`: the optimized set of " + d.name +
                                     " (the fit's end point; fit.json has its errors and intervals).\n"
                                     "Rerun it: tessera simulate " + d.source_file +
                                     " --params <this file> --out DIR"));
          try {
            WriteOptimumTrials(prepared, (dir / "optimized_set.yaml").string(), fo.rig,
                               (dir / "trials").string());
          } catch (const std::exception& e) {
            curves_error = e.what();
            std::error_code ignored;
            fs::remove_all(dir / "trials", ignored);
          }
        }
        WriteFileAtomically((dir / "history.tsv").string(), FitHistoryTsv(fit));
        JsonValue fit_json = FitSummaryToJson(d.name, fit);
        fit_json.Set("inputs_fingerprint", fingerprint);
        WriteFileAtomically((dir / "fit.json").string(), fit_json.Dump());
        fs::remove(dir / "error.txt");
        std::lock_guard<std::mutex> lock(mutex);
        char buf[256];
        // A cost no simulation gave (every start failed) is said so, not "nan".
        const std::string cost = std::isfinite(fit.initial_cost) && std::isfinite(fit.final_cost)
                                     ? "cost " + FormatCell(fit.initial_cost) + " -> " + FormatCell(fit.final_cost) + " mm^2"
                                     : "no usable cost";
        std::snprintf(buf, sizeof(buf), "[%zu/%zu] %s: %s, %s, %ld simulations, %.1f s", i + 1, n, d.name.c_str(),
                      FitTerminationName(fit.termination), cost.c_str(), fit.simulations, fit.wall_time);
        log(buf, false);
        if (!curves_error.empty()) {
          summary.messages.push_back(d.name + ": the curves at the optimum were not written: " + curves_error);
          log("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + d.name +
                  ": the curves at the optimum (trials/) were not written: " + curves_error,
              false);
        }
        // Each specimen is counted once: fitted, or failed (no usable solution).
        if (fit.IsSolutionUsable()) {
          ++summary.fitted;
        } else {
          ++summary.failed;
          summary.failed_specimens.push_back(d.name);
        }
      } catch (const std::exception& e) {
        // The fit's error is what the summary reports; a folder where even
        // error.txt cannot be written (a file in its place, a full disk)
        // adds to it, and the other specimens go on.
        std::string message = e.what();
        try {
          WriteFileAtomically((dir / "error.txt").string(), message + "\n");
        } catch (const std::exception& w) {
          message += " (and error.txt was not written: " + std::string(w.what()) + ")";
        }
        std::lock_guard<std::mutex> lock(mutex);
        ++summary.failed;
        summary.failed_specimens.push_back(d.name);
        summary.messages.push_back(d.name + ": " + message);
        log("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + d.name + ": FAILED: " + message,
            false);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < std::min<int>(o.jobs, static_cast<int>(n)); ++j) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();

  // A shard leaves the tables to the run without shards after the last.
  if (sharded) return summary;
  // The table over every specimen of this batch that has a fit.
  std::vector<FitTableColumn> columns;
  for (const SpecimenDescription& d : specimens) {
    const fs::path dir = fs::path(o.out_dir) / d.name;
    if (fs::exists(dir / "fit.json") && fs::exists(dir / "table_column.tsv"))
      columns.push_back(FitTableColumnFromText(d.name, ReadFileText((dir / "table_column.tsv").string())));
  }
  if (!columns.empty()) {
    WriteFileAtomically(o.out_dir + "/summary.csv", FitTableCsv(columns));
    WriteFileAtomically(o.out_dir + "/summary.md", FitTableMarkdown(columns));
  }
  if (o.nominal) WriteNominalTables(specimens, o, log);
  return summary;
}

}  // namespace tessera
