#pragma once
// Penalty contact law of the thesis (Eq. 4, Table 1), as ADAMS IMPACT:
//     F_n = k d^e + B(d) d_dot,   d >= 0 the penetration (m), d_dot its rate,
//     B(d) = c_max * step(d; 0 -> 0, d_max -> 1),  step the cubic
//            step(u) = u^2 (3 - 2u), u = clamp(d / d_max, 0, 1).
// F_n >= 0 pushes the bodies apart along the contact normal (never pulls:
// the engine's normal row is unilateral). Units: k in N/m^e, c_max in N*s/m.
//
// Friction (Macro_contacts, ADAMS Coulomb friction): the coefficient depends
// on the slip speed s = |v_t| (m/s):
//     mu(s) = mu_s * step(s; 0 -> 0, v_s -> 1)                 for s <= v_s
//     mu(s) = mu_s + (mu_d - mu_s) * step(s; v_s -> 0, v_d -> 1)  for v_s < s <= v_d
//     mu(s) = mu_d                                             for s > v_d
// and the friction force opposes the slip, |F_t| = mu(s) F_n.
// FrictionCoefficient is this law. MultibodyWorld does not apply the ramp
// below v_s: each contact's friction row is a viscous law
//     F_t = -(mu_s F_n0 / v_s) v_t,   bounded by |F_t| <= mu F_n0,
// with mu = mu_s for s <= v_s and FrictionCoefficient(s) beyond, and
// F_n0 = k d^e the elastic force at the start of the step
// (docs/integration.md).
#include <string>

namespace tessera {

struct PenaltyContactLaw {
  double stiffness = 2.811706625951745e10;  // N/m^e  (5000 N/mm^2.25)
  double exponent = 2.25;                   // > 1
  double damping = 2.5;                     // N*s/m, c_max
  double dmax = 1e-6;                       // m, penetration at full damping
  double mu_static = 0.3;
  double mu_dynamic = 0.1;
  double stiction_velocity = 1e-4;          // m/s, v_s
  double friction_velocity = 1e-3;          // m/s, v_d > v_s

  // k d^e (N); 0 for d <= 0.
  double ElasticForce(double d) const;
  // d(k d^e)/dd = k e d^(e-1) (N/m); 0 for d <= 0.
  double TangentStiffness(double d) const;
  // B(d) (N*s/m).
  double DampingCoefficient(double d) const;
  // F_n, clamped at 0 (N).
  double NormalForce(double d, double d_dot) const;
  // mu(s) as above.
  double FrictionCoefficient(double slip_speed) const;
  // True when every value is finite and in range: exponent > 1; stiffness,
  // damping and the coefficients >= 0; dmax > 0; 0 < stiction_velocity <
  // friction_velocity. Otherwise false and *error says which.
  bool IsValid(std::string* error) const;
};

// ADAMS STEP with cubic blending: h0 for x <= x0, h1 for x >= x1.
double CubicStep(double x, double x0, double h0, double x1, double h1);

}  // namespace tessera
