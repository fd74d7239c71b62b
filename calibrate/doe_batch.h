#pragma once
// `tessera doe`: the thesis's DOE (3.4, design_of_experiments.h) on each
// specimen's fit (sine) trials from its initial set, validated on its ramps
// with the DOE's optimum. Writes DIR/<specimen>/doe.json and, beside any
// Ceres fit.json of an earlier `tessera calibrate --out DIR`, the table
// DIR/doe_vs_ceres.md: final sine RMSE, ramp RMSE and simulations of both.
#include <functional>
#include <string>
#include <vector>

#include "calibrate/design_of_experiments.h"
#include "fixtures/vblock_rig.h"

namespace tessera {

struct DoeBatchOptions {
  std::string out_dir;
  DoeOptions doe = DoeOptions::Thesis();  // the thesis's procedure (3.4)
  RigOptions rig;
  std::function<void(const std::string& line)> log;
};

struct DoeBatchSummary {
  int done = 0, skipped = 0, failed = 0;
  std::vector<std::string> failed_specimens;
};

DoeBatchSummary RunDoeBatch(const std::vector<std::string>& files, const DoeBatchOptions& o);

}  // namespace tessera
