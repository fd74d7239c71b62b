#pragma once
// Batch calibration of specimen files (`tessera calibrate`): specimens run in
// parallel up to `jobs`, each fit writes DIR/<specimen>/fit.json and its
// table column atomically, a failure is isolated (written to
// DIR/<specimen>/error.txt; the others finish), and a rerun resumes: a
// specimen whose fit.json exists is skipped unless `force` (a refit first
// removes the old fit.json and trials/, so a refit killed midway leaves the
// specimen unfinished, never an old fit.json beside new files). Each
// usable fit also writes its trials' curves at the optimum to
// DIR/<specimen>/trials/ (before fit.json; a failure to write them is a
// message in the summary, and the fit is kept). After the batch,
// DIR/summary.csv and DIR/summary.md hold the table of thesis Tables 4-8 over
// every specimen with a fit (this run's and earlier ones'), unless the run
// is one shard of several (BatchOptions::shard_count). Specimens without
// a fit (sine) trial with data are skipped with a message. With two or more
// fitted specimens, DIR/nominal.md holds Tables 9 and 10 (nominal_sets.csv
// Table 9, nominal.csv Table 10).
#include <functional>
#include <string>
#include <vector>

#include "calibrate/fit.h"

namespace tessera {

struct BatchOptions {
  std::string out_dir;
  int jobs = 1;                 // specimens in parallel
  bool force = false;           // refit specimens that have a fit.json
  // A cluster's array job (docs/cluster.md): this process fits the
  // specimens whose 0-based position i among the files given has
  // i % shard_count == shard_index; every file is still loaded and checked
  // (bad input is refused by every shard alike). A shard writes its
  // specimens' folders only, never the tables over the batch (summary,
  // nominal sets): a run without shards after the last shard resumes (every
  // finished fit skipped) and writes them.
  int shard_index = 0;          // in [0, shard_count)
  int shard_count = 1;          // 1: no sharding
  // Per specimen; fit.threads: per-fit FD threads, while `jobs` fits run
  // (the batch's jobs x threads cores are shared among the running fits).
  FitOptions fit;
  // After the fits: nominal sets over the fitted specimens (mean, median,
  // average; thesis Table 9) and every fitted specimen rerun with each
  // (Table 10): DIR/nominal.md, nominal_sets.csv and nominal.csv.
  bool nominal = true;
  // Progress lines; called from worker threads under a lock.
  std::function<void(const std::string& line, bool transient)> log;
};

struct BatchSummary {
  // Each specimen is counted once: fitted (a usable solution, fit.json
  // written), skipped (finished before, resumed), or failed (its fit threw or
  // found no usable solution; fit.json of the latter says "failed").
  int fitted = 0, skipped = 0, failed = 0;
  int other_shards = 0;         // specimens left to the other shards
  // Of the fitted or failed: those whose earlier fit.json had been made
  // from other inputs (InputsFingerprint), so were fitted again.
  int refitted_stale = 0;
  std::vector<std::string> failed_specimens;
  std::vector<std::string> messages;
};

// What a finished fit was made from, written into its fit.json
// ("inputs_fingerprint") so that a resumed batch refits a specimen whose
// inputs changed instead of keeping a stale result: FNV-1a (64 bit) over
// the specimen file's bytes, its STL's, each trial's data file's (in trial
// order) and the fit options as fit.json writes them (FitOptionsToJson; no
// thread count). Any byte counts, a comment in the YAML too. A fit.json
// without the key (written before session 31) is kept, and the log says
// it was not checked. "fnv1a64:" and 16 hex digits. @throws what reading
// the files throws.
std::string InputsFingerprint(const SpecimenDescription& description, const FitOptions& options);

// Loads every file first (bad input throws SpecimenYamlError / TrialFileError
// / std::invalid_argument before any fit starts), then runs the batch.
BatchSummary RunCalibrationBatch(const std::vector<std::string>& files, const BatchOptions& options);

}  // namespace tessera
