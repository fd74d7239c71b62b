#include "engine/penalty_contact.h"

#include <algorithm>
#include <cmath>

namespace tessera {

double CubicStep(double x, double x0, double h0, double x1, double h1) {
  if (x <= x0) return h0;
  if (x >= x1) return h1;
  const double u = (x - x0) / (x1 - x0);
  return h0 + (h1 - h0) * u * u * (3.0 - 2.0 * u);
}

double PenaltyContactLaw::ElasticForce(double d) const {
  return d > 0.0 ? stiffness * std::pow(d, exponent) : 0.0;
}

double PenaltyContactLaw::TangentStiffness(double d) const {
  return d > 0.0 ? stiffness * exponent * std::pow(d, exponent - 1.0) : 0.0;
}

double PenaltyContactLaw::DampingCoefficient(double d) const {
  return CubicStep(d, 0.0, 0.0, dmax, damping);
}

double PenaltyContactLaw::NormalForce(double d, double d_dot) const {
  if (d <= 0.0) return 0.0;
  return std::max(0.0, ElasticForce(d) + DampingCoefficient(d) * d_dot);
}

bool PenaltyContactLaw::IsValid(std::string* error) const {
  if (!std::isfinite(stiffness + exponent + damping + dmax + mu_static + mu_dynamic +
                     stiction_velocity + friction_velocity)) {
    if (error != nullptr) *error = "contact law: every value must be finite";
    return false;
  }
  if (!(exponent > 1.0) || stiffness < 0 || damping < 0 || !(dmax > 0) || mu_static < 0 ||
      mu_dynamic < 0 || !(stiction_velocity > 0) || !(friction_velocity > stiction_velocity)) {
    if (error != nullptr)
      *error =
          "contact law out of range (exponent > 1; stiffness, damping and the coefficients >= 0; "
          "dmax > 0; 0 < stiction_velocity < friction_velocity)";
    return false;
  }
  return true;
}

double PenaltyContactLaw::FrictionCoefficient(double s) const {
  s = std::abs(s);
  if (s <= stiction_velocity) return CubicStep(s, 0.0, 0.0, stiction_velocity, mu_static);
  return CubicStep(s, stiction_velocity, mu_static, friction_velocity, mu_dynamic);
}

}  // namespace tessera
