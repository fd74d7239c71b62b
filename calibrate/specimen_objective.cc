#include "calibrate/specimen_objective.h"

#include <cmath>
#include <stdexcept>

#include "calibrate/noise_floor.h"
#include "engine/units.h"

namespace tessera {

SpecimenObjective::SpecimenObjective(const PreparedSpecimen& specimen, const std::string& role,
                                     const RigOptions& options)
    : specimen_(specimen), options_(options) {
  const SpecimenDescription& d = specimen.description;
  for (const TrialDescription& t : d.trials) {
    if (!role.empty() && t.role != role) continue;
    if (!t.data) continue;
    ObjectiveTrial o;
    o.description = &t;
    o.measured = LoadMeasuredTrial(*t.data);
    if (!o.measured.trial.summary.ok())
      throw std::invalid_argument(t.data->file + ": " + o.measured.trial.summary.message);
    o.drive = DriveProfile(t, &o.measured);
    // The compared samples are fixed by the data: count them once.
    for (double ti : o.measured.trial.time_s)
      if (ti >= o.measured.compare_from - 1e-12) ++o.residual_count;
    o.residual_offset = num_residuals_;
    num_residuals_ += o.residual_count;
    trials_.push_back(std::move(o));
  }
  if (trials_.empty())
    throw std::invalid_argument(d.source_file + ": no trial with role '" + role +
                                "' has measured data");
  alignment_ = std::make_unique<AlignmentSummary>(
      AlignInVBlock(specimen.rig, SelectParameterSet(d, "initial").tissue, options_));
  if (!alignment_->ok) throw std::invalid_argument(d.source_file + ": " + alignment_->message);
}

bool SpecimenObjective::Evaluate(const FieldElementParameters& tissue,
                                 const std::vector<double>& idisp, double* residuals,
                                 std::vector<TrialEvaluation>* evaluations) const {
  if (idisp.size() != trials_.size())
    throw std::invalid_argument("SpecimenObjective::Evaluate: one iDisp per trial expected");
  std::string error;
  if (!tissue.IsValid(&error)) {
    if (evaluations) {
      evaluations->assign(trials_.size(), TrialEvaluation{});
      for (size_t i = 0; i < trials_.size(); ++i) {
        (*evaluations)[i].trial = trials_[i].description->name;
        (*evaluations)[i].message = "invalid parameters: " + error;
      }
    }
    return false;
  }
  bool all_ok = true;
  if (evaluations) evaluations->clear();
  for (size_t i = 0; i < trials_.size(); ++i) {
    TrialEvaluation ev;
    const bool ok = EvaluateTrial(static_cast<int>(i), tissue, idisp[i], nullptr,
                                  residuals ? residuals + trials_[i].residual_offset : nullptr,
                                  nullptr, &ev);
    all_ok = all_ok && ok;
    if (evaluations) evaluations->push_back(std::move(ev));
  }
  return all_ok;
}

double SpecimenObjective::tangent_cost_ratio() const {
  const long p = plain_done_.load(), t = tangent_done_.load();
  if (p == 0 || t == 0) return NAN;
  return (static_cast<double>(tangent_ns_.load()) / t) / (static_cast<double>(plain_ns_.load()) / p);
}

double SpecimenObjective::mean_plain_seconds() const {
  const long p = plain_done_.load();
  return p > 0 ? 1e-9 * static_cast<double>(plain_ns_.load()) / p : NAN;
}

bool SpecimenObjective::EvaluateTrial(int i, const FieldElementParameters& tissue, double idisp,
                                      const TrialTangentRequest* tangents, double* residuals,
                                      double* jacobian, TrialEvaluation* evaluation) const {
  const ObjectiveTrial& t = trials_.at(i);
  TrialEvaluation& ev = *evaluation;
  ev = TrialEvaluation{};
  ev.trial = t.description->name;
  std::string error;
  if (!tissue.IsValid(&error)) {
    ev.message = "invalid parameters: " + error;
    return false;
  }
  TrialResult r;
  try {
    r = RunVBlockTrial(specimen_.rig, *alignment_, tissue, idisp, t.drive, options_, tangents);
    ++simulations_;
    if (tangents) ++tangent_simulations_;
  } catch (const std::exception& e) {
    ++simulations_;
    if (tangents) ++tangent_simulations_;
    ev.message = e.what();
    return false;
  }
  ev.wall_time = r.summary.wall_time;
  ev.ok = r.summary.ok();
  ev.message = r.summary.message;
  if (ev.ok) {
    const long long ns = static_cast<long long>(1e9 * r.summary.wall_time);
    (tangents ? tangent_ns_ : plain_ns_) += ns;
    ++(tangents ? tangent_done_ : plain_done_);
  }
  if (ev.ok) {
    ev.errors = CompareWithMeasured(r.series, t.measured);
    if (ev.errors.samples != t.residual_count) {
      ev.ok = false;
      ev.message = "simulation ended before the data (" + std::to_string(ev.errors.samples) +
                   " of " + std::to_string(t.residual_count) + " samples)";
    }
  }
  if (ev.ok && residuals) {
    for (int k = 0; k < t.residual_count; ++k)
      residuals[k] = units::MToMm(ev.errors.simulated[k] - ev.errors.measured[k]);
  }
  if (ev.ok && tangents && jacobian) {
    const Eigen::MatrixXd d = CompareTangentsWithMeasured(r.series, t.measured);
    const int n = tangents->columns();
    for (int k = 0; k < t.residual_count; ++k)
      for (int c = 0; c < n; ++c) jacobian[static_cast<size_t>(k) * n + c] = units::MToMm(d(k, c));
    if (!d.allFinite()) {
      ev.ok = false;
      ev.message = "non-finite tangents";
    }
  }
  return ev.ok;
}

double SpecimenObjective::AutocorrelationFactor(const double* r) const {
  std::vector<int> offsets, counts;
  for (const ObjectiveTrial& t : trials_) {
    offsets.push_back(t.residual_offset);
    counts.push_back(t.residual_count);
  }
  return ResidualAutocorrelationFactor(r, offsets, counts);
}

}  // namespace tessera
