// Forward sensitivities of the banded linearly implicit step
// (MultibodyWorld::EnableTangents, docs/integration.md "Parameter
// tangents"): each step also advances, per tangent column, the derivative of
// every body's pose and velocity with respect to that column's parameter.
//
// The step solved by ImplicitForceSolver is
//     H u+ = M u + h (f + sum_c J_c^T f0_c) + h J_h^T lambda_h,
// with hard rows J_h u+ = rhs - cfm lambda_h (or lambda_h at a bound). Its
// tangent, with H, the contact set and the hard rows' active set held at
// the step's solution, is the same system for (du+, dlambda_h) with
//     db = M du + h sum_c [J_c^T (df0_c - dA_c y+_c) + dJ_c^T lambda_c],
// and the position update dX+ = dX + h du+ (dX = [dp; dtheta], dtheta the
// small rotation in W). What enters:
//  - field elements: df0 = -T (K_t dq + df_el/dp dp), dA = T (h dK_t/dp +
//    dC/dp) T^T; dq from the markers' motion, exact in translation and,
//    through SO(3)'s inverse left Jacobian, in the relative rotation;
//  - the lever arms of element and contact forces (the point of action
//    moving with the body): d(r x F) = dr x F;
//  - penalty contacts: df0 = k_t(d) dd with dd = -n . (dp_C on a - dp_C on b)
//    (normal and contact point held: first order for smooth surfaces);
//    friction rows at their bound scale with the normal force;
//  - ball joints: the ERP target erp / h (p2 - p1) moves with the anchors;
//    their friction bounds mu |R| arm with the last step's reaction R;
//  - kinematic bodies: their velocity tangents (SetKinematicVelocityTangent)
//    as known terms.
//  - the impedances' change with the configuration where it is large: the
//    toe's K_t(0, 0) with x_theta, the contact's h k_t(d) + B(d) with d.
// Left out (second order for the slow, nearly quasi-static tests here): the
// change of the contact normals, of the friction rows' viscous slope, of
// the hard rows' directions and the gyroscopic torque. And two terms of
// the step that are explicit in it and, in the tangent, made it grow
// without bound on shipped specimens while the simulation itself stayed
// bounded (the simulation is not smooth there: contacts and friction
// switch, and a segment whose rotational stiffnesses sit at their lower
// bounds turns step by step): the turning of a sliding contact's friction
// axes with its slip (t1 = v_t / |v_t|, dt1 ~ dv_t / |v_t|; 14L at the
// thesis's initial set, 10^48 after 20 s), and the turning of an element's
// wrench and impedance with its frame Ej (dlambda = dtheta_j x lambda; 11L
// and 14L with T_theta and T_r at their lower bounds, 10^3 mm per unit).
// Without them the tangents match central differences of whole runs on the
// columns that move the curve by 0.05-1 mm per unit (docs/integration.md).
#include <cmath>
#include <string>
#include <vector>

#include <ode/ode.h>

#include "engine/multibody_world_impl.h"

namespace tessera {
namespace {

using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

// J_l^-1(a) = I - [a]x / 2 + (1 / t^2 - (1 + cos t) / (2 t sin t)) [a]x^2,
// t = |a|; its series 1/12 + t^2/720 for small t.
Eigen::Matrix3d InverseLeftJacobian(const Eigen::Vector3d& a) {
  const double t = a.norm();
  const Eigen::Matrix3d A = Skew(a);
  const double c = t < 1e-4 ? 1.0 / 12.0 + t * t / 720.0
                            : 1.0 / (t * t) - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  return Eigen::Matrix3d::Identity() - 0.5 * A + c * A * A;
}

}  // namespace

void MultibodyWorld::Impl::ResizeTangents() {
  while (ball_reaction_tangent.size() < balls.size())
    ball_reaction_tangent.push_back(Eigen::MatrixXd::Zero(3, tangent_columns));
  const size_t n = bodies.size();
  while (pose_tangent.size() < n) {
    pose_tangent.push_back(Eigen::MatrixXd::Zero(6, tangent_columns));
    velocity_tangent.push_back(Eigen::MatrixXd::Zero(6, tangent_columns));
    kinematic_velocity_tangent.push_back(Eigen::MatrixXd::Zero(3, tangent_columns));
  }
}

bool MultibodyWorld::Impl::PropagateTangents(double h, const ImplicitStepSolution& sol,
                                             std::string* message) {
  ResizeTangents();
  const int nc = tangent_columns;
  const int nb = static_cast<int>(bodies.size());
  // Kinematic bodies move with their prescribed velocity tangents.
  for (int i = 0; i < nb; ++i) {
    if (!solver_bodies[i].kinematic) continue;
    velocity_tangent[i].setZero();
    velocity_tangent[i].topRows<3>() = kinematic_velocity_tangent[i];
  }
  auto position = [&](int body) -> Eigen::Vector3d {
    return body < 0 ? Eigen::Vector3d::Zero() : ToEigen(dBodyGetPosition(bodies[body]));
  };
  // d p of a point fixed in `body` now at p_WoP_W: dp_Bo + dtheta x r.
  auto point_tangent = [&](int body, const Eigen::Vector3d& p_WoP_W) -> Matrix3X {
    if (body < 0) return Matrix3X::Zero(3, nc);
    const Eigen::MatrixXd& X = pose_tangent[body];
    return X.topRows<3>() - Skew(p_WoP_W - position(body)) * X.bottomRows<3>();
  };
  auto rotation_tangent = [&](int body) -> Matrix3X {
    if (body < 0) return Matrix3X::Zero(3, nc);
    return pose_tangent[body].bottomRows<3>();
  };
  auto is_kinematic = [&](int body) { return body >= 0 && solver_bodies[body].kinematic; };

  std::vector<Eigen::MatrixXd> db(nb, Eigen::MatrixXd::Zero(6, nc));
  for (int i = 0; i < nb; ++i) {
    const SolverBody& sb = solver_bodies[i];
    if (sb.kinematic) continue;
    db[i].topRows<3>() = sb.mass * velocity_tangent[i].topRows<3>();
    db[i].bottomRows<3>() = sb.inertia_W * velocity_tangent[i].bottomRows<3>();
  }
  // A coupling's known row-force change `dl` (rows x nc) and the moving
  // point of action of its translational force F at p_WoC_W (world):
  // db += h J^T dl, plus the lever arms' change.
  auto add_coupling = [&](const SoftCoupling& c, Eigen::MatrixXd dl, const Eigen::Vector3d& F,
                          const Matrix3X& dp_C) {
    // Kinematic sides: their velocity changes are known terms, -A J du.
    if (is_kinematic(c.body_a)) dl -= c.A * (c.J_a * velocity_tangent[c.body_a]);
    if (is_kinematic(c.body_b)) dl -= c.A * (c.J_b * velocity_tangent[c.body_b]);
    const Eigen::Matrix3d F_x = Skew(F);
    if (c.body_a >= 0 && !is_kinematic(c.body_a)) {
      db[c.body_a] += h * (c.J_a.transpose() * dl);
      db[c.body_a].bottomRows<3>() -= h * F_x * (dp_C - pose_tangent[c.body_a].topRows<3>());
    }
    if (c.body_b >= 0 && !is_kinematic(c.body_b)) {
      db[c.body_b] += h * (c.J_b.transpose() * dl);
      db[c.body_b].bottomRows<3>() += h * F_x * (dp_C - pose_tangent[c.body_b].topRows<3>());
    }
  };

  for (size_t k = 0; k < elements.size(); ++k) {
    const Element& e = elements[k];
    const SoftCoupling& c = couplings[k];
    const ElementPose x = PoseOf(e);
    const FieldElementEvaluation ev = EvaluateFieldElement(e.parameters, x.q, Vector6d::Zero());
    const Eigen::Matrix3d& R = x.R_WEj;
    const Matrix3X dp_i = point_tangent(e.body_i, x.p_WoEio_W);
    const Matrix3X dp_j = point_tangent(e.body_j, x.p_WoEjo_W);
    const Matrix3X dth_i = rotation_tangent(e.body_i), dth_j = rotation_tangent(e.body_j);
    // q = [R^T (p_Eio - p_Ejo); log(R_EjEi)].
    Eigen::MatrixXd dq(6, nc);
    dq.topRows<3>() =
        R.transpose() * (dp_i - dp_j + Skew(x.p_WoEio_W - x.p_WoEjo_W) * dth_j);
    // a = log(R_EjEi) with R_EjEi -> exp([w]x) R_EjEi, w = R^T (dth_i -
    // dth_j): da = J_l^-1(a) w, the inverse left Jacobian of SO(3).
    dq.bottomRows<3>() = InverseLeftJacobian(x.q.tail<3>()) * (R.transpose() * (dth_i - dth_j));
    Eigen::MatrixXd df_el = ev.tangent_stiffness * dq;  // in Ej
    // y+ in Ej, for the damping's parameter change.
    Vector6d y = Vector6d::Zero();
    y += Matrix6d(c.J_a) * sol.u[c.body_a];
    y += Matrix6d(c.J_b) * sol.u[c.body_b];
    Vector6d y_E;
    y_E << R.transpose() * y.head<3>(), R.transpose() * y.tail<3>();
    Eigen::MatrixXd dA_y = Eigen::MatrixXd::Zero(6, nc);
    // The toe's K_t(0, 0) = K_theta g'(x_theta) moves with x_theta:
    // d(h K_t y) = h K_theta g''(x) dx y, g'' = sign(x) / (2 x_l) in the toe.
    {
      const double xl = e.parameters.toe_half_length, x0 = x.q(0);
      if (xl > 0.0 && std::abs(x0) <= 2.0 * xl)
        dA_y.row(0) += (h * e.parameters.k_theta * std::copysign(1.0, x0) / (2.0 * xl) * y_E(0)) *
                       dq.row(0);
    }
    for (int col = 0; col < nc && col < static_cast<int>(e.parameter_tangent.size()); ++col) {
      const FieldElementParameterTangent t =
          EvaluateFieldElementParameterTangent(e.parameters, e.parameter_tangent[col], x.q);
      df_el.col(col) += t.elastic;
      dA_y.col(col) += (h * t.tangent_stiffness + t.damping) * y_E;
    }
    // dl = -T (df_el + dA y_E). Ej turning with body j would also turn the
    // wrench (dtheta_j x lambda) and the impedance; those terms are left out
    // (see the file comment).
    const RowVector& lambda = sol.lambda[k];
    Eigen::MatrixXd dl(6, nc);
    dl.topRows<3>() = -R * (df_el.topRows<3>() + dA_y.topRows<3>());
    dl.bottomRows<3>() = -R * (df_el.bottomRows<3>() + dA_y.bottomRows<3>());
    add_coupling(c, std::move(dl), lambda.head<3>(), 0.5 * (dp_i + dp_j));
  }

  Eigen::MatrixXd dlambda_bound = Eigen::MatrixXd::Zero(hard_rows.size(), nc);
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactPlan& plan = contact_plans[k];
    if (plan.coupling < 0) continue;
    const ContactIncident& ci = pending_contacts[k];
    const SoftCoupling& c = couplings[plan.coupling];
    // The contact point moves with a (its sampled surface).
    const Matrix3X dp_C = point_tangent(ci.body_a, ci.p_WoC_W);
    const Eigen::MatrixXd dd =
        -ci.normal_W.transpose() * (dp_C - point_tangent(ci.body_b, ci.p_WoC_W));
    const double k_t = law.TangentStiffness(ci.depth);
    // The impedance h k_t(d) + B(d) moves with the depth (its rate by
    // central differences of the law, smooth for d > 0).
    const double step = 1e-6 * ci.depth;
    const double d_impedance =
        (h * (law.TangentStiffness(ci.depth + step) - law.TangentStiffness(ci.depth - step)) +
         law.DampingCoefficient(ci.depth + step) - law.DampingCoefficient(ci.depth - step)) /
        (2.0 * step);
    double y_c = c.J_a.row(0).dot(sol.u[ci.body_a]);
    if (ci.body_b >= 0) y_c += c.J_b.row(0).dot(sol.u[ci.body_b]);
    Eigen::Vector3d F = sol.lambda[plan.coupling](0) * ci.normal_W;
    if (plan.friction_row >= 0) {
      for (int axis = 0; axis < 2; ++axis) {
        const int r = plan.friction_row + axis;
        const double lambda = sol.lambda_hard[r];
        F += lambda * (axis == 0 ? plan.t1_W : plan.t2_W);
        // At its bound mu F_n (...) the row scales with the elastic force.
        if (plan.f_el > 0.0) dlambda_bound.row(r) = (lambda * k_t / plan.f_el) * dd;
      }
    }
    add_coupling(c, (k_t - d_impedance * y_c) * dd, F, dp_C);
  }

  // Vise friction rows at their bound fmax = mu |R| arm follow the last
  // step's reaction R (the bound is explicit in it):
  // d fmax = mu arm R.dR / |R| = fmax R.dR / |R|^2.
  for (int r = first_friction_row; r < first_contact_row; ++r) {
    const int k = friction_joint[r - first_friction_row];
    const BallJoint& b = balls[k];
    const Eigen::Vector3d R = ToEigen(b.feedback.f1);
    if (!(R.squaredNorm() > 0.0) || !(b.fmax > 0.0)) continue;
    const double side = sol.lambda_hard[r] < 0.0 ? -1.0 : 1.0;
    dlambda_bound.row(r) =
        (side * b.fmax / R.squaredNorm()) * (R.transpose() * ball_reaction_tangent[k]);
  }

  // Hard rows: targets moving with the anchors (ball joints' ERP), known
  // velocity changes of kinematic bodies.
  Eigen::MatrixXd drhs = Eigen::MatrixXd::Zero(hard_rows.size(), nc);
  for (size_t k = 0; k < balls.size(); ++k) {
    const BallJoint& b = balls[k];
    dVector3 a1, a2;
    dJointGetBallAnchor(b.joint, a1);
    dJointGetBallAnchor2(b.joint, a2);
    const double erp = dJointGetBallParam(b.joint, dParamERP);
    const Matrix3X d =
        (erp / h) * (point_tangent(b.body_b, ToEigen(a2)) - point_tangent(b.body_a, ToEigen(a1)));
    drhs.middleRows(3 * k, 3) = d;
  }
  for (size_t r = 0; r < hard_rows.size(); ++r) {
    const HardRow& row = hard_rows[r];
    if (is_kinematic(row.body_a)) drhs.row(r) -= row.J_a.transpose() * velocity_tangent[row.body_a];
    if (is_kinematic(row.body_b)) drhs.row(r) -= row.J_b.transpose() * velocity_tangent[row.body_b];
  }
  // Lever arms of the hard rows' forces: held (the vises act at the horns'
  // centres of mass, the slider carries no moment arm).

  std::vector<Eigen::MatrixXd> du;
  Eigen::MatrixXd dlambda;
  if (!solver.SolveTangent(db, drhs, dlambda_bound, &du, &dlambda, message)) return false;
  // The ball joints' reactions (their first three rows: force on a), for the
  // next step's friction bounds.
  for (size_t k = 0; k < balls.size(); ++k) ball_reaction_tangent[k] = dlambda.middleRows(3 * k, 3);
  for (int i = 0; i < nb; ++i) {
    if (!solver_bodies[i].kinematic) velocity_tangent[i] = du[i];
    pose_tangent[i] += h * velocity_tangent[i];
  }
  return true;
}

void MultibodyWorld::EnableTangents(int columns) {
  if (columns < 0) throw std::invalid_argument("MultibodyWorld::EnableTangents: columns must be >= 0");
  if (columns > 0 && impl_->method != StepMethod::kBandedImplicit)
    throw std::invalid_argument("MultibodyWorld::EnableTangents: needs StepMethod::kBandedImplicit");
  if (columns > 0 && impl_->HasMaxwellBranches())
    throw std::invalid_argument("MultibodyWorld::EnableTangents: Maxwell branches have no tangents");
  if (columns > 0 && impl_->HasGrips())
    throw std::invalid_argument("MultibodyWorld::EnableTangents: grips have no tangents");
  // The disk correction's bounds follow its first solve's force, whose
  // derivative the tangent step does not carry.
  if (columns > 0 && impl_->contact_friction_disk)
    throw std::invalid_argument("MultibodyWorld::EnableTangents: the contact friction disk has no tangents");
  Impl& m = *impl_;
  m.tangent_columns = columns;
  m.pose_tangent.clear();
  m.velocity_tangent.clear();
  m.kinematic_velocity_tangent.clear();
  m.ball_reaction_tangent.clear();
  for (Element& e : m.elements) e.parameter_tangent.assign(columns, FieldElementParameters::FromArray({}));
  m.ResizeTangents();
}

int MultibodyWorld::num_tangent_columns() const { return impl_->tangent_columns; }

void MultibodyWorld::SetFieldElementParameterTangent(int element, int column,
                                                     const FieldElementParameters& dp) {
  Impl& m = *impl_;
  if (element < 0 || element >= static_cast<int>(m.elements.size()))
    throw std::out_of_range("MultibodyWorld: no field element " + std::to_string(element));
  if (column < 0 || column >= m.tangent_columns)
    throw std::out_of_range("MultibodyWorld: no tangent column " + std::to_string(column));
  Element& e = m.elements[element];
  if (static_cast<int>(e.parameter_tangent.size()) < m.tangent_columns)
    e.parameter_tangent.resize(m.tangent_columns, FieldElementParameters::FromArray({}));
  e.parameter_tangent[column] = dp;
}

void MultibodyWorld::SetKinematicVelocityTangent(int body, const Eigen::MatrixXd& dv_W) {
  Impl& m = *impl_;
  m.body(body);
  if (dv_W.rows() != 3 || dv_W.cols() != m.tangent_columns)
    throw std::invalid_argument("MultibodyWorld::SetKinematicVelocityTangent: 3 x columns expected");
  m.ResizeTangents();
  m.kinematic_velocity_tangent[body] = dv_W;
}

Eigen::MatrixXd MultibodyWorld::BodyPoseTangent(int body) const {
  const Impl& m = *impl_;
  m.body(body);
  if (body >= static_cast<int>(m.pose_tangent.size()))
    return Eigen::MatrixXd::Zero(6, m.tangent_columns);
  return m.pose_tangent[body];
}

}  // namespace tessera
