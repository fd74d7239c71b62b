#pragma once
// The thesis's 6-axis field element (Eq. 1-3, Appendix A): a transversely
// isotropic spring-damper between two segments I and J, with a parabolic
// circumferential toe.
//
// Frames. The element frame E has x = theta (circumferential, towards J),
// y = r and z = axial; it is fixed in J as marker Ej and in I as marker Ei,
// coincident when the element is built (Macro_lfie2 places them between the
// neighbouring centres of mass at their mean radius and height about the
// segmentation centre). The generalised displacement q = [x; a] of Ei
// relative to Ej, expressed in Ej:
//     x = R_WEj^T (p_WoEio_W - p_WoEjo_W)         (m)
//     a = log(R_EjEi)  (rotation vector)           (rad)
// and its rate qdot = [v; w]: v the velocity of I's material point at the
// markers' midpoint M = (Eio + Ejo) / 2 relative to J's material point at
// M, w the relative angular velocity, both expressed in Ej (MultibodyWorld
// evaluates it so, where the rows act; it is not dx/dt, which differs from
// v by the rotation rates times the markers' separation).
//
// Law (units SI). The wrench on I, expressed in Ej, is
//     F = -f_el(q) - C qdot,       C = DR * K,
//     f_el(q) = K q with the circumferential term K_theta * x_theta replaced
//               by K_theta * g(x_theta), Eq. 3:
//       g(x) = x|x| / (4 x_l)          for |x| <= 2 x_l   (parabolic toe)
//       g(x) = x - sign(x) x_l         for |x| >  2 x_l   (linear, offset x_l)
// K is Eq. 2: the symmetric 3x3 translational block
//     [[K_theta, K_theta_r, K_theta_z], [K_theta_r, K_r, K_rz],
//      [K_theta_z, K_rz, K_z]] and diag(T_theta, T_r, T_z) for rotations,
// and C uses the linear K (Appendix A multiplies the PAR stiffnesses by Cr).
// J receives the opposite wrench (action = -reaction); Engine code applies
// both along common lines of action, so the pair carries no net moment.
//
// Energy and dissipation. f_el is the gradient of
//     U(q) = K_theta G(x_theta) + K_theta_r x_theta x_r + K_theta_z x_theta x_z
//            + K_r x_r^2/2 + K_rz x_r x_z + K_z x_z^2/2 + sum_i T_i a_i^2 / 2,
//     G(x) = |x|^3 / (12 x_l)  (|x| <= 2 x_l),  (|x| - x_l)^2/2 + x_l^2/6 beyond,
// and the damping power  P = -qdot^T C qdot <= 0 whenever K is positive
// semi-definite (FieldElementParameters::IsValid).
#include <Eigen/Dense>

#include "engine/field_element_parameters.h"

namespace tessera {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Eq. 3 normalised: returns g(x) (m) for toe half-length x_l (m); x_l == 0
// means linear, g(x) = x.
double ToeDisplacement(double x, double toe_half_length);
// dg/dx (dimensionless).
double ToeSlope(double x, double toe_half_length);
// G(x) with G' = g (m^2).
double ToeEnergyFunction(double x, double toe_half_length);

struct FieldElementEvaluation {
  Vector6d elastic;            // f_el(q): N (first 3), N*m (last 3)
  Matrix6d tangent_stiffness;  // d f_el / dq, symmetric
  Matrix6d damping;            // C = DR * K (linear K)
  Vector6d wrench_on_i;        // F = -f_el - C qdot, on I, expressed in Ej
  double energy = 0.0;         // U(q), J
  double damping_power = 0.0;  // -qdot^T C qdot, W (<= 0)
};

// The linear K of Eq. 2 (6x6, SI).
Matrix6d StiffnessMatrix(const FieldElementParameters& p);

FieldElementEvaluation EvaluateFieldElement(const FieldElementParameters& p,
                                            const Vector6d& q,
                                            const Vector6d& qdot);

// The derivative of f_el, K_t and C at fixed q along a direction dp in
// parameter space (each field of dp the rate of that parameter, in its SI
// unit per unit of the direction): d/ds of EvaluateFieldElement(p + s dp, q)
// at s = 0. Exact: f_el and C are linear in the stiffnesses, C is DR times
// the linear K, and the toe enters through
//     dg/dx_l = -x|x| / (4 x_l^2) (|x| <= 2 x_l),  -sign(x) beyond;
//     d(dg/dx)/dx_l = -|x| / (2 x_l^2) (|x| <= 2 x_l),  0 beyond.
// x_l == 0 (linear) has no toe derivative (dx_l must be 0 there: a non-zero
// dp.toe_half_length throws std::invalid_argument).
struct FieldElementParameterTangent {
  Vector6d elastic = Vector6d::Zero();             // d f_el
  Matrix6d tangent_stiffness = Matrix6d::Zero();   // d K_t
  Matrix6d damping = Matrix6d::Zero();             // d C
};
FieldElementParameterTangent EvaluateFieldElementParameterTangent(const FieldElementParameters& p,
                                                                  const FieldElementParameters& dp,
                                                                  const Vector6d& q);

}  // namespace tessera
