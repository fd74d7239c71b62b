#include "engine/field_element.h"

#include <cmath>
#include <stdexcept>

namespace tessera {

double ToeDisplacement(double x, double xl) {
  if (xl <= 0.0) return x;
  const double ax = std::abs(x);
  if (ax <= 2.0 * xl) return x * ax / (4.0 * xl);
  return x - std::copysign(xl, x);
}

double ToeSlope(double x, double xl) {
  if (xl <= 0.0) return 1.0;
  const double ax = std::abs(x);
  if (ax <= 2.0 * xl) return ax / (2.0 * xl);
  return 1.0;
}

double ToeEnergyFunction(double x, double xl) {
  const double ax = std::abs(x);
  if (xl <= 0.0) return 0.5 * x * x;
  if (ax <= 2.0 * xl) return ax * ax * ax / (12.0 * xl);
  const double d = ax - xl;
  return 0.5 * d * d + xl * xl / 6.0;
}

Matrix6d StiffnessMatrix(const FieldElementParameters& p) {
  Matrix6d k = Matrix6d::Zero();
  k(0, 0) = p.k_theta;
  k(0, 1) = k(1, 0) = p.k_theta_r;
  k(0, 2) = k(2, 0) = p.k_theta_z;
  k(1, 1) = p.k_r;
  k(1, 2) = k(2, 1) = p.k_rz;
  k(2, 2) = p.k_z;
  k(3, 3) = p.t_theta;
  k(4, 4) = p.t_r;
  k(5, 5) = p.t_z;
  return k;
}

FieldElementEvaluation EvaluateFieldElement(const FieldElementParameters& p,
                                            const Vector6d& q,
                                            const Vector6d& qdot) {
  FieldElementEvaluation e;
  const Matrix6d k = StiffnessMatrix(p);
  // Replace the circumferential coordinate by its toe image in the K_theta
  // term only; the coupling terms use the plain displacement (Appendix A).
  Vector6d q_toe = q;
  q_toe(0) = ToeDisplacement(q(0), p.toe_half_length);
  e.elastic = k * q;
  e.elastic(0) += p.k_theta * (q_toe(0) - q(0));
  e.tangent_stiffness = k;
  e.tangent_stiffness(0, 0) = p.k_theta * ToeSlope(q(0), p.toe_half_length);
  e.damping = p.damping_ratio * k;
  e.wrench_on_i = -e.elastic - e.damping * qdot;
  // U = K_theta G(x_theta) + (q^T K q - K_theta x_theta^2) / 2.
  e.energy = p.k_theta * ToeEnergyFunction(q(0), p.toe_half_length) +
             0.5 * (q.dot(k * q) - p.k_theta * q(0) * q(0));
  e.damping_power = -qdot.dot(e.damping * qdot);
  return e;
}

FieldElementParameterTangent EvaluateFieldElementParameterTangent(const FieldElementParameters& p,
                                                                  const FieldElementParameters& dp,
                                                                  const Vector6d& q) {
  FieldElementParameterTangent t;
  const Matrix6d k = StiffnessMatrix(p);
  const Matrix6d dk = StiffnessMatrix(dp);
  const double x = q(0), xl = p.toe_half_length, ax = std::abs(x);
  // K_theta's term is K_theta g(x): d = dK_theta g + K_theta dg/dx_l dx_l.
  double dg_dxl = 0.0, dslope_dxl = 0.0;
  if (xl > 0.0) {
    if (ax <= 2.0 * xl) {
      dg_dxl = -x * ax / (4.0 * xl * xl);
      dslope_dxl = -ax / (2.0 * xl * xl);
    } else {
      dg_dxl = -std::copysign(1.0, x);
    }
  } else if (dp.toe_half_length != 0.0) {
    throw std::invalid_argument(
        "EvaluateFieldElementParameterTangent: no toe derivative at toe_half_length 0");
  }
  t.elastic = dk * q;
  t.elastic(0) += dp.k_theta * (ToeDisplacement(x, xl) - x) + p.k_theta * dg_dxl * dp.toe_half_length;
  t.tangent_stiffness = dk;
  t.tangent_stiffness(0, 0) =
      dp.k_theta * ToeSlope(x, xl) + p.k_theta * dslope_dxl * dp.toe_half_length;
  t.damping = dp.damping_ratio * k + p.damping_ratio * dk;
  return t;
}

}  // namespace tessera
