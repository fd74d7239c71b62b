#include "engine/maxwell_branch.h"

#include <cmath>
#include <stdexcept>

namespace tessera {

using Vector6 = Eigen::Matrix<double, 6, 1>;

bool MaxwellBranch::IsValid(std::string* error) const {
  for (int i = 0; i < 6; ++i) {
    if (!(stiffness(i) >= 0.0) || !std::isfinite(stiffness(i))) {
      if (error) *error = "Maxwell branch: stiffness[" + std::to_string(i) + "] must be finite and >= 0";
      return false;
    }
  }
  if (!(relaxation_time > 0.0) || !std::isfinite(relaxation_time)) {
    if (error) *error = "Maxwell branch: relaxation_time must be finite and > 0 (s)";
    return false;
  }
  return true;
}

namespace {
void CheckStep(double h) {
  if (!(h > 0.0)) throw std::invalid_argument("Maxwell branch: the step h must be > 0");
}
}  // namespace

MaxwellBranchStepTerms MaxwellBranchStep(const MaxwellBranch& branch, const Vector6& q,
                                         const Vector6& s, double h) {
  CheckStep(h);
  MaxwellBranchStepTerms t;
  const double keep = 1.0 / (1.0 + h / branch.relaxation_time);
  t.stiffness = keep * branch.stiffness;
  t.force_at_start = t.stiffness.cwiseProduct(q - s);
  return t;
}

Vector6 AdvanceMaxwellState(const MaxwellBranch& branch, const Vector6& s, const Vector6& q_next,
                            double h) {
  CheckStep(h);
  const double r = h / branch.relaxation_time;
  Vector6 out = (s + r * q_next) / (1.0 + r);
  // Axes without a branch keep no state.
  for (int i = 0; i < 6; ++i)
    if (branch.stiffness(i) == 0.0) out(i) = q_next(i);
  return out;
}

Vector6 MaxwellForce(const MaxwellBranch& branch, const Vector6& q, const Vector6& s) {
  return branch.stiffness.cwiseProduct(q - s);
}

double MaxwellEnergy(const MaxwellBranch& branch, const Vector6& q, const Vector6& s) {
  const Vector6 d = q - s;
  return 0.5 * d.dot(branch.stiffness.cwiseProduct(d));
}

}  // namespace tessera
