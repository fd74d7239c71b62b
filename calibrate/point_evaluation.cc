#include "calibrate/point_evaluation.h"

#include <algorithm>
#include <stdexcept>

#include "calibrate/parallel_for.h"

namespace tessera {

bool SameTrialInputs(const FieldElementParameters& a, double idisp_a,
                     const FieldElementParameters& b, double idisp_b) {
  return idisp_a == idisp_b && a.ToArray() == b.ToArray();
}

void EvaluateAtPoints(const SpecimenObjective& objective, const ParameterVector& parameters,
                      const std::vector<std::vector<double>>& points, int reference,
                      bool reference_known, int threads,
                      std::vector<std::vector<double>>* residuals, std::vector<char>* ok) {
  const int np = static_cast<int>(points.size()), nt = objective.num_trials();
  const int m = objective.num_residuals();
  if (reference >= np || (reference_known && reference < 0))
    throw std::invalid_argument("EvaluateAtPoints: reference out of range");
  residuals->resize(np);
  for (int p = 0; p < np; ++p)
    if (!(reference_known && p == reference)) (*residuals)[p].assign(m, 0.0);
  if (reference_known && static_cast<int>((*residuals)[reference].size()) != m)
    throw std::invalid_argument("EvaluateAtPoints: the known reference has the wrong size");
  std::vector<FieldElementParameters> tissue(np);
  std::vector<std::vector<double>> idisp(np);
  for (int p = 0; p < np; ++p) {
    ParameterVector v = parameters;
    v.SetFreeUnknowns(points[p].data());
    tissue[p] = v.Tissue();
    idisp[p] = v.Idisp();
  }
  struct Pair {
    int point, trial;
  };
  std::vector<Pair> run, copied;
  for (int p = 0; p < np; ++p)
    for (int t = 0; t < nt; ++t) {
      if (p == reference) {
        if (!reference_known) run.push_back({p, t});
      } else if (reference >= 0 && SameTrialInputs(tissue[p], idisp[p][t], tissue[reference],
                                                   idisp[reference][t])) {
        copied.push_back({p, t});
      } else {
        run.push_back({p, t});
      }
    }
  std::vector<char> run_ok(run.size(), 0);
  ParallelFor(static_cast<int>(run.size()), threads, [&](int k) {
    const Pair& q = run[k];
    TrialEvaluation ev;
    run_ok[k] = objective.EvaluateTrial(
                    q.trial, tissue[q.point], idisp[q.point][q.trial], nullptr,
                    (*residuals)[q.point].data() + objective.trials()[q.trial].residual_offset,
                    nullptr, &ev)
                    ? 1
                    : 0;
  });
  ok->assign(np, 1);
  std::vector<char> reference_trial_ok(nt, 1);
  for (size_t k = 0; k < run.size(); ++k) {
    if (!run_ok[k]) (*ok)[run[k].point] = 0;
    if (run[k].point == reference && !run_ok[k]) reference_trial_ok[run[k].trial] = 0;
  }
  for (const Pair& q : copied) {
    const ObjectiveTrial& t = objective.trials()[q.trial];
    std::copy_n((*residuals)[reference].begin() + t.residual_offset, t.residual_count,
                (*residuals)[q.point].begin() + t.residual_offset);
    if (!reference_trial_ok[q.trial]) (*ok)[q.point] = 0;
  }
}


}  // namespace tessera
