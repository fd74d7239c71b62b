#pragma once
// A Maxwell branch: a linear spring k in series with a linear dashpot of
// coefficient c = k tau, acting in parallel with a field element's law
// (engine/field_element.h), independently per axis of the element frame Ej
// (theta, r, z translations, then the three rotations). With the element's
// own spring it makes the standard linear solid of viscoelastic relaxation
// (docs/effects.md, `viscoelastic_relaxation`).
//
// Law (per axis, no sum). With q the element's deformation (Ei relative to
// Ej, in Ej: m for the first three axes, rad for the last three) and s the
// dashpot's extension (the branch's internal state, same units),
//     f_b = k (q - s),          c ds/dt = f_b,          tau = c / k.
// f_b has the sign convention of f_el: body I receives -f_b (restoring),
// body J +f_b, along the element's rows. A deformation held from t = 0
// relaxes as f_b(t) = k (q - s(0)) exp(-t / tau); under a constant force
// the element creeps from the instantaneous stiffness K + k towards K.
//
// Integration: backward Euler over a step h, the scheme of the field
// element's linearly implicit step (docs/integration.md), first order and
// unconditionally stable:
//     s(n+1)   = (s(n) + (h / tau) q(n+1)) / (1 + h / tau),
//     f_b(n+1) = k (q(n+1) - s(n+1)) = k / (1 + h / tau) (q(n+1) - s(n)),
// so over one step the branch is a spring of stiffness k / (1 + h / tau)
// about s(n) (MaxwellBranchStep). A held deformation relaxes exactly as
// (1 + h / tau)^-n per step, which tends to exp(-t / tau) as h -> 0.
//
// Energy: the branch stores E_b = sum k (q - s)^2 / 2 and dissipates
// f_b ds/dt = f_b^2 / c >= 0 (in the discrete scheme: the dashpot's work
// over a step, f_b(n+1) (s(n+1) - s(n)) = h f_b(n+1)^2 / c >= 0).
//
// Units: SI (k in N/m and N*m/rad, tau in s).
#include <string>

#include <Eigen/Dense>

namespace tessera {

struct MaxwellBranch {
  // k per axis of Ej: [theta, r, z] in N/m, then [theta, r, z] in N*m/rad;
  // each >= 0 (0: no branch on that axis).
  Eigen::Matrix<double, 6, 1> stiffness = Eigen::Matrix<double, 6, 1>::Zero();
  double relaxation_time = 1.0;  // s, tau = c / k > 0
  bool empty() const { return stiffness.isZero(0.0); }
  // False (with *error naming the field) for a negative or non-finite
  // stiffness or a relaxation time that is not finite and > 0.
  bool IsValid(std::string* error) const;
};

// The branch over one step of length h (s) from dashpot state s(n): the
// step's spring and the force it carries if q does not change over the step.
struct MaxwellBranchStepTerms {
  Eigen::Matrix<double, 6, 1> stiffness;       // k / (1 + h / tau) per axis
  Eigen::Matrix<double, 6, 1> force_at_start;  // k / (1 + h / tau) (q(n) - s(n))
};
MaxwellBranchStepTerms MaxwellBranchStep(const MaxwellBranch& branch,
                                         const Eigen::Matrix<double, 6, 1>& q,
                                         const Eigen::Matrix<double, 6, 1>& s, double h);

// s(n+1) from s(n) and the deformation at the end of the step, q(n+1).
Eigen::Matrix<double, 6, 1> AdvanceMaxwellState(const MaxwellBranch& branch,
                                                const Eigen::Matrix<double, 6, 1>& s,
                                                const Eigen::Matrix<double, 6, 1>& q_next,
                                                double h);

// f_b = k (q - s) (N, N*m).
Eigen::Matrix<double, 6, 1> MaxwellForce(const MaxwellBranch& branch,
                                         const Eigen::Matrix<double, 6, 1>& q,
                                         const Eigen::Matrix<double, 6, 1>& s);

// E_b = sum k (q - s)^2 / 2 (J).
double MaxwellEnergy(const MaxwellBranch& branch, const Eigen::Matrix<double, 6, 1>& q,
                     const Eigen::Matrix<double, 6, 1>& s);

}  // namespace tessera
