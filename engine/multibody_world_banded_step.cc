// The banded linearly implicit step of MultibodyWorld
// (StepMethod::kBandedImplicit, docs/integration.md): the soft rows solved by
// ImplicitForceSolver, their forces applied to the ODE bodies, dWorldStep
// integrating them with the rigid joints.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <ode/ode.h>

#include "engine/implicit_force_solver.h"
#include "engine/multibody_world_impl.h"

namespace tessera {

void MultibodyWorld::Impl::CollectBodies() {
  const size_t n = bodies.size();
  solver_bodies.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const dBodyID b = bodies[i];
    SolverBody& sb = solver_bodies[i];
    sb.kinematic = dBodyIsKinematic(b) != 0;
    sb.u0.head<3>() = ToEigen(dBodyGetLinearVel(b));
    sb.u0.tail<3>() = ToEigen(dBodyGetAngularVel(b));
    sb.wrench.setZero();
    if (sb.kinematic) continue;
    dMass m;
    dBodyGetMass(b, &m);
    Eigen::Matrix3d I_B;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) I_B(r, c) = m.I[4 * r + c];
    const Eigen::Matrix3d R = RotationOf(b);
    sb.mass = m.mass;
    sb.inertia_W = R * I_B * R.transpose();
    const Eigen::Vector3d w = sb.u0.tail<3>();
    sb.wrench.head<3>() = applied_force[i];
    // ODE's dWorldStep adds the gyroscopic torque explicitly; the same here.
    if (dBodyGetGyroscopicMode(b)) sb.wrench.tail<3>() = -w.cross(sb.inertia_W * w);
  }
}

SoftCoupling MultibodyWorld::Impl::ElementCoupling(const Element& e, double h) const {
  const ElementPose x = PoseOf(e);
  const Eigen::Vector3d &p_WoBi_W = x.p_WoBi_W, &p_WoBj_W = x.p_WoBj_W;
  const Eigen::Vector3d &p_WoEio_W = x.p_WoEio_W, &p_WoEjo_W = x.p_WoEjo_W;
  const Eigen::Matrix3d& R_WEj = x.R_WEj;
  FieldElementEvaluation ev = EvaluateFieldElement(e.parameters, x.q, Vector6d::Zero());
  if (!e.branch.empty()) {
    // The Maxwell branch over this step: a spring k / (1 + h / tau) about
    // its dashpot state, in parallel with the law (engine/maxwell_branch.h).
    const MaxwellBranchStepTerms b = MaxwellBranchStep(e.branch, x.q, e.branch_state, h);
    ev.elastic += b.force_at_start;
    ev.tangent_stiffness.diagonal() += b.stiffness;
  }
  // Row impedance h K_t + C in Ej; kept positive semi-definite (a negative
  // tangent would make the step matrix indefinite).
  Matrix6d A_E = h * ev.tangent_stiffness + ev.damping;
  A_E = 0.5 * (A_E + A_E.transpose()).eval();
  if (Eigen::LLT<Matrix6d>(A_E).info() != Eigen::Success) {
    Eigen::SelfAdjointEigenSolver<Matrix6d> eig(A_E);
    const Vector6d mu = eig.eigenvalues().cwiseMax(kMinRowImpedance);
    A_E = eig.eigenvectors() * mu.asDiagonal() * eig.eigenvectors().transpose();
  }
  Matrix6d T = Matrix6d::Zero();
  T.topLeftCorner<3, 3>() = R_WEj;
  T.bottomRightCorner<3, 3>() = R_WEj;
  // Rows act at the markers' midpoint (action and reaction collinear).
  const Eigen::Vector3d p_WoM_W = 0.5 * (p_WoEio_W + p_WoEjo_W);
  SoftCoupling c;
  c.body_a = e.body_i;
  c.body_b = e.body_j;
  c.J_a = RowJacobian::Zero(6, 6);
  c.J_a.topRows<3>() = PointJacobian(p_WoM_W - p_WoBi_W);
  c.J_a.bottomRightCorner<3, 3>().setIdentity();
  c.J_b = RowJacobian::Zero(6, 6);
  c.J_b.topRows<3>() = -PointJacobian(p_WoM_W - p_WoBj_W);
  c.J_b.bottomRightCorner<3, 3>() = -Eigen::Matrix3d::Identity();
  c.A = T * A_E * T.transpose();
  c.f0 = T * (-ev.elastic);
  return c;
}

void MultibodyWorld::Impl::AddContactCouplings() {
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactIncident& ci = pending_contacts[k];
    ContactPlan& plan = contact_plans[k];
    plan.coupling = -1;
    if (!(ci.depth > 0.0) || !plan.active) continue;
    SoftCoupling c;
    c.body_a = ci.body_a;
    c.body_b = ci.body_b;
    c.A = RowMatrix::Constant(1, 1, plan.impedance);
    c.f0 = RowVector::Constant(1, plan.f_el);
    const Eigen::Vector3d p_a = ToEigen(dBodyGetPosition(bodies[ci.body_a]));
    c.J_a = ci.normal_W.transpose() * PointJacobian(ci.p_WoC_W - p_a);
    if (ci.body_b >= 0) {
      const Eigen::Vector3d p_b = ToEigen(dBodyGetPosition(bodies[ci.body_b]));
      c.J_b = -(ci.normal_W.transpose() * PointJacobian(ci.p_WoC_W - p_b));
    }
    plan.coupling = static_cast<int>(couplings.size());
    couplings.push_back(std::move(c));
  }
}

void MultibodyWorld::Impl::AddContactFrictionRows() {
  // Per active contact with friction, two rows J v_t = -lambda / c (the
  // viscous regularisation of stiction, c = mu_s F_n / v_s, as ODE's slip;
  // across a sliding contact's slip c = mu F_n / |v_t|, ContactPlan)
  // bounded as the bounded LCP ODE solves for its friction pyramid, here
  // with F_n the contact's elastic force at the start of the step, the first
  // axis along the slip there and the box of ContactPlan's bounds: a sliding
  // contact is bounded by mu F_n along its slip (not sqrt(2) mu F_n as a
  // pyramid).
  hard_rows.resize(first_contact_row);
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactIncident& ci = pending_contacts[k];
    ContactPlan& plan = contact_plans[k];
    plan.friction_row = -1;
    if (plan.coupling < 0 || !(plan.mu > 0.0 && law.mu_static > 0.0)) continue;
    if (!(plan.mu * plan.f_el > kMinFrictionBound)) continue;
    const Eigen::Vector3d p_a = ToEigen(dBodyGetPosition(bodies[ci.body_a]));
    const Eigen::Matrix<double, 3, 6> Ja = PointJacobian(ci.p_WoC_W - p_a);
    Eigen::Matrix<double, 3, 6> Jb = Eigen::Matrix<double, 3, 6>::Zero();
    if (ci.body_b >= 0)
      Jb = -PointJacobian(ci.p_WoC_W - ToEigen(dBodyGetPosition(bodies[ci.body_b])));
    plan.friction_row = static_cast<int>(hard_rows.size());
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector3d& t = axis == 0 ? plan.t1_W : plan.t2_W;
      const double bound = axis == 0 ? plan.bound1 : plan.bound2;
      HardRow row;
      row.body_a = ci.body_a;
      row.body_b = ci.body_b;
      row.J_a = (t.transpose() * Ja).transpose();
      row.J_b = (t.transpose() * Jb).transpose();
      row.cfm = 1.0 / (axis == 0 ? plan.viscous : plan.viscous_across);
      row.lo = -bound;
      row.hi = bound;
      row.fold = fold_contact_friction;
      hard_rows.push_back(row);
    }
  }
}

void MultibodyWorld::Impl::CollectHardRows(double h) {
  hard_rows.clear();
  for (const BallJoint& b : balls) {
    dVector3 a1, a2;
    dJointGetBallAnchor(b.joint, a1);
    dJointGetBallAnchor2(b.joint, a2);
    const double erp = dJointGetBallParam(b.joint, dParamERP);
    const double cfm = dJointGetBallParam(b.joint, dParamCFM);
    const Eigen::Vector3d p1 = ToEigen(a1), p2 = ToEigen(a2);
    const Eigen::Matrix<double, 3, 6> Ja =
        PointJacobian(p1 - ToEigen(dBodyGetPosition(bodies[b.body_a])));
    Eigen::Matrix<double, 3, 6> Jb = Eigen::Matrix<double, 3, 6>::Zero();
    if (b.body_b >= 0) Jb = -PointJacobian(p2 - ToEigen(dBodyGetPosition(bodies[b.body_b])));
    for (int r = 0; r < 3; ++r) {
      HardRow row;
      row.body_a = b.body_a;
      row.body_b = b.body_b;
      row.J_a = Ja.row(r).transpose();
      row.J_b = Jb.row(r).transpose();
      row.rhs = erp / h * (p2(r) - p1(r));
      row.cfm = cfm;
      if (b.grip()) {  // bounded per world axis
        row.lo = -b.slip_force;
        row.hi = b.slip_force;
      }
      hard_rows.push_back(row);
    }
  }
  for (const Prismatic& p : prismatics) {
    dVector3 ax;
    dJointGetSliderAxis(p.joint, ax);
    const Eigen::Vector3d axis = ToEigen(ax);
    Eigen::Vector3d e1 = axis.unitOrthogonal();
    const Eigen::Vector3d perp[2] = {e1, axis.cross(e1)};
    for (int r = 0; r < 5; ++r) {
      HardRow row;
      row.body_a = p.body;
      if (r < 3) {
        row.J_a(3 + r) = 1.0;
      } else {
        row.J_a.head<3>() = perp[r - 3];
      }
      row.cfm = kRigidCfm;
      hard_rows.push_back(row);
    }
  }
  // Vise friction: per world axis a rigid row bounded by the friction
  // torque (the bounded LCP of the joint's friction).
  first_friction_row = static_cast<int>(hard_rows.size());
  friction_joint.clear();
  for (size_t k = 0; k < balls.size(); ++k) {
    const BallJoint& b = balls[k];
    if (!b.friction || !(b.fmax > kMinFrictionBound)) continue;
    for (int r = 0; r < 3; ++r) {
      HardRow row;
      row.body_a = b.body_a;
      row.body_b = b.body_b;
      row.J_a(3 + r) = 1.0;
      row.J_b(3 + r) = -1.0;
      row.cfm = dJointGetAMotorParam(b.friction, dParamCFM);
      row.lo = -b.fmax;
      row.hi = b.fmax;
      hard_rows.push_back(row);
      friction_joint.push_back(static_cast<int>(k));
    }
  }
}

bool MultibodyWorld::Impl::UpdateContactStates(const ImplicitStepSolution& sol) {
  bool changed = false;
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactIncident& ci = pending_contacts[k];
    ContactPlan& plan = contact_plans[k];
    if (!(ci.depth > 0.0)) continue;
    if (plan.active) {
      if (sol.lambda[plan.coupling](0) < 0.0) {  // would pull: release
        plan.active = false;
        changed = true;
      }
      continue;
    }
    // Released: would the step press it again?
    const Eigen::Vector3d p_a = ToEigen(dBodyGetPosition(bodies[ci.body_a]));
    Eigen::Vector3d v_rel = PointJacobian(ci.p_WoC_W - p_a) * sol.u[ci.body_a];
    if (ci.body_b >= 0) {
      const Eigen::Vector3d p_b = ToEigen(dBodyGetPosition(bodies[ci.body_b]));
      v_rel -= PointJacobian(ci.p_WoC_W - p_b) * sol.u[ci.body_b];
    }
    if (plan.f_el - plan.impedance * ci.normal_W.dot(v_rel) > 0.0) {
      plan.active = true;
      changed = true;
    }
  }
  return changed;
}

bool MultibodyWorld::Impl::CornerFrictionBoxesOnTheDisk(const ImplicitStepSolution& sol) {
  bool changed = false;
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    ContactPlan& plan = contact_plans[k];
    if (plan.coupling < 0 || plan.friction_row < 0) continue;
    const double f1 = sol.lambda_hard[plan.friction_row];
    const double f2 = sol.lambda_hard[plan.friction_row + 1];
    const double bound = plan.mu * plan.f_el;
    const double f = std::hypot(f1, f2);
    if (!(f > bound * (1.0 + kFrictionDiskTolerance))) continue;
    plan.bound1 = bound * std::abs(f1) / f;
    plan.bound2 = bound * std::abs(f2) / f;
    changed = true;
  }
  return changed;
}

StepStatus MultibodyWorld::Impl::StepBanded(double h) {
  StepStatus status;
  PrepareJointsAndContacts(h);
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    ContactPlan& plan = contact_plans[k];
    const ContactIncident& c = pending_contacts[k];
    // Friction axes: t1 along the slip at the start of the step.
    const Eigen::Vector3d& v_t = plan.v_t_W;
    plan.t1_W = v_t.norm() > 1e-12 ? Eigen::Vector3d(v_t.normalized())
                                   : Eigen::Vector3d(c.normal_W.unitOrthogonal());
    plan.t2_W = c.normal_W.cross(plan.t1_W);
    const double bound = plan.mu * plan.f_el;
    Eigen::Vector3d f_prev = Eigen::Vector3d::Zero();
    for (const PreviousFriction& pf : previous_friction)
      if (pf.body_a == c.body_a && pf.body_b == c.body_b && pf.tag == c.tag) f_prev = pf.f_t_W;
    // Across the slip: the viscous c of the regularisation while sticking;
    // with the disk (SetContactFrictionDisk) and sliding (past v_s), the
    // disk's sliding force -B v / |v| linearised about the start's slip, a
    // damper B / |v_t| (c at |v_t| = v_s with mu = mu_s). With c there, a
    // box on the last force held that force's direction whenever both rows
    // reached their bounds, however the slip turned.
    const double slip = v_t.norm();
    plan.viscous_across =
        contact_friction_disk && slip > law.stiction_velocity && bound > 0.0 ? bound / slip : plan.viscous;
    const double u1 = bound > 0.0 ? std::min(1.0, std::abs(f_prev.dot(plan.t1_W)) / bound) : 0.0;
    const double u2 = bound > 0.0 ? std::min(1.0, std::abs(f_prev.dot(plan.t2_W)) / bound) : 0.0;
    plan.bound1 = bound * std::sqrt(std::max(0.0, 1.0 - u2 * u2));
    plan.bound2 = bound * std::sqrt(std::max(0.0, 1.0 - u1 * u1));
  }
  CollectBodies();
  couplings.clear();
  for (const Element& e : elements) couplings.push_back(ElementCoupling(e, h));
  // Grips' slip dampers: c per world axis between the horn's anchor point
  // and the vise, in parallel with the bounded rows (a sticking grip has no
  // relative velocity for them to act on).
  for (const BallJoint& bj : balls) {
    if (!bj.grip() || !(bj.slip_damping > 0.0)) continue;
    dVector3 a1, a2;
    dJointGetBallAnchor(bj.joint, a1);
    dJointGetBallAnchor2(bj.joint, a2);
    SoftCoupling c;
    c.body_a = bj.body_a;
    c.body_b = bj.body_b;
    c.J_a = PointJacobian(ToEigen(a1) - ToEigen(dBodyGetPosition(bodies[bj.body_a])));
    if (bj.body_b >= 0)
      c.J_b = -PointJacobian(ToEigen(a2) - ToEigen(dBodyGetPosition(bodies[bj.body_b])));
    c.A = bj.slip_damping * RowMatrix::Identity(3, 3);
    c.f0 = RowVector::Zero(3);
    couplings.push_back(std::move(c));
  }
  const size_t n_elements = couplings.size();  // and grip dampers
  // Vise friction: bounded rows of the banded solve, whose torques are then
  // applied to ODE's bodies like the soft forces. (ODE's own bounded rows see
  // the horn segment's bare inertia, about 1e-12 kg*m^2, and its LCP pivots
  // fail on that scaling: dxLDLTRemove.) The motor keeps no rows.
  static constexpr int kFMax[3] = {dParamFMax, dParamFMax2, dParamFMax3};
  for (BallJoint& b : balls) {
    if (!b.friction) continue;
    b.explicit_torque.setZero();
    b.friction_feedback = dJointFeedback{};
    for (int r = 0; r < 3; ++r) dJointSetAMotorParam(b.friction, kFMax[r], 0.0);
  }
  CollectHardRows(h);
  first_contact_row = static_cast<int>(hard_rows.size());
  ImplicitStepSolution sol;
  bool converged = false;
  // The box's corner lies on the disk only along the last step's force
  // (StepBanded's bounds above). Where the solution's friction leaves the
  // disk (|F_t| > mu F_n: the last force was inside it, or the contact is
  // new), the step is solved again with that contact's box corner on the
  // disk along the force the first solution asked for: bounds mu F_n
  // |F_t1| / |F_t| and mu F_n |F_t2| / |F_t|, a box inside the disk, so
  // any later answer is within the disk at that contact; a further pass
  // corrects only a contact the re-solve's active set made new, so the
  // passes end (kMaxFrictionDiskPasses bounds them). Only with
  // SetContactFrictionDisk (off by default: docs/integration.md).
  for (int disk_pass = 0; disk_pass < kMaxFrictionDiskPasses; ++disk_pass) {
    converged = false;
    for (int iteration = 0; iteration < kMaxActiveSetSolves; ++iteration) {
      couplings.resize(n_elements);
      AddContactCouplings();
      AddContactFrictionRows();
      sol = solver.Solve(h, solver_bodies, couplings, hard_rows);
      ++statistics.solves;
      if (!sol.ok) {
        status.ok = false;
        status.message = "banded implicit step: " + sol.message;
        return status;
      }
      if (!UpdateContactStates(sol)) {
        converged = true;
        break;
      }
    }
    if (disk_pass + 1 == kMaxFrictionDiskPasses || !contact_friction_disk ||
        !CornerFrictionBoxesOnTheDisk(sol))
      break;
    if (disk_pass == 0) ++statistics.contact_friction_disk_resolves;  // steps, not passes
  }
  // Contact forces of the last solution: UpdateContactStates switches only
  // `active`, so each plan's coupling and friction rows are still the ones
  // that solution was solved with.
  contact_force_on_a.assign(pending_contacts.size(), Eigen::Vector3d::Zero());
  previous_friction.clear();
  bool above_disk = false;
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactPlan& plan = contact_plans[k];
    if (plan.coupling < 0) continue;
    const ContactIncident& c = pending_contacts[k];
    contact_force_on_a[k] = sol.lambda[plan.coupling](0) * c.normal_W;
    if (plan.friction_row < 0) continue;
    const Eigen::Vector3d f_t = sol.lambda_hard[plan.friction_row] * plan.t1_W +
                                sol.lambda_hard[plan.friction_row + 1] * plan.t2_W;
    contact_force_on_a[k] += f_t;
    previous_friction.push_back({c.body_a, c.body_b, c.tag, f_t});
    const double bound = plan.mu * plan.f_el;
    if (bound > 0.0) {
      const double ratio = f_t.norm() / bound;
      statistics.max_contact_friction_ratio = std::max(statistics.max_contact_friction_ratio, ratio);
      above_disk = above_disk || ratio > 1.0 + kFrictionDiskTolerance;
    }
  }
  if (above_disk) ++statistics.contact_friction_above_disk_steps;
  // Not converged: the last solution is kept (the contact states it was
  // solved with differ from the ones its forces imply by one switch).
  if (!converged) ++statistics.unconverged_active_sets;

  if (tangent_columns > 0) {
    std::string message;
    if (!PropagateTangents(h, sol, &message)) {
      status.ok = false;
      status.message = "banded implicit step, tangents: " + message;
      return status;
    }
  }
  std::vector<SolverVector6> wrench =
      ImplicitForceSolver::SoftWrenches(solver_bodies, couplings, sol);
  // Grips (SetBallJointSlipForce): their rows (3 per ball joint, the first
  // hard rows) are solved here only, so their forces are applied like the
  // soft ones, and reported as the joint's feedback.
  for (size_t k = 0; k < balls.size(); ++k) {
    BallJoint& bj = balls[k];
    if (!bj.grip()) continue;
    // The rows' wrenches J^T lambda are the joint's force and its torque
    // about each centre of mass: ODE's feedback (f1, t1 on a; f2, t2 on b),
    // written after dWorldStep, which does not touch a disabled joint's.
    SolverVector6 on_a = SolverVector6::Zero(), on_b = SolverVector6::Zero();
    bj.slid = false;
    for (int r = 0; r < 3; ++r) {
      const size_t row_index = 3 * k + r;
      const HardRow& row = hard_rows[row_index];
      const double lambda = sol.lambda_hard[row_index];
      on_a += row.J_a * lambda;
      on_b += row.J_b * lambda;
      bj.slid = bj.slid || std::abs(lambda) >= bj.slip_force * (1.0 - 1e-12);
    }
    wrench[bj.body_a] += on_a;
    if (bj.body_b >= 0) wrench[bj.body_b] += on_b;
    bj.grip_feedback = dJointFeedback{};
    for (int r = 0; r < 3; ++r) {
      bj.grip_feedback.f1[r] = on_a(r);
      bj.grip_feedback.t1[r] = on_a(3 + r);
      bj.grip_feedback.f2[r] = on_b(r);
      bj.grip_feedback.t2[r] = on_b(3 + r);
    }
  }
  // The bounded rows' forces are applied like the soft ones: vise friction
  // torques and contact friction forces.
  for (size_t k = first_friction_row; k < hard_rows.size(); ++k) {
    const HardRow& row = hard_rows[k];
    const double lambda = sol.lambda_hard[k];
    if (static_cast<int>(k) < first_contact_row)
      balls[friction_joint[k - first_friction_row]].explicit_torque += row.J_a.tail<3>() * lambda;
    wrench[row.body_a] += row.J_a * lambda;
    if (row.body_b >= 0) wrench[row.body_b] += row.J_b * lambda;
  }
  for (size_t i = 0; i < bodies.size(); ++i) {
    if (solver_bodies[i].kinematic) continue;
    Eigen::Vector3d f = wrench[i].head<3>() + applied_force[i];
    Eigen::Vector3d t = wrench[i].tail<3>();
    dBodyAddForce(bodies[i], f.x(), f.y(), f.z());
    dBodyAddTorque(bodies[i], t.x(), t.y(), t.z());
  }
  if (!dWorldStep(world, h)) {
    status.ok = false;
    status.message = "dWorldStep failed (out of memory)";
    return status;
  }
  for (BallJoint& bj : balls)
    if (bj.grip()) bj.feedback = bj.grip_feedback;
  for (size_t i = 0; i < bodies.size(); ++i) {
    if (solver_bodies[i].kinematic) continue;
    SolverVector6 u;
    u.head<3>() = ToEigen(dBodyGetLinearVel(bodies[i]));
    u.tail<3>() = ToEigen(dBodyGetAngularVel(bodies[i]));
    statistics.max_velocity_mismatch =
        std::max(statistics.max_velocity_mismatch, (u - sol.u[i]).head<3>().norm());
    statistics.max_angular_velocity_mismatch =
        std::max(statistics.max_angular_velocity_mismatch, (u - sol.u[i]).tail<3>().norm());
  }
  return status;
}

}  // namespace tessera
