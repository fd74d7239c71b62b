#include "engine/multibody_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <ode/ode.h>
#include <ode/threading_impl.h>

#include "engine/implicit_force_solver.h"
#include "engine/multibody_world_impl.h"
#include "engine/ode_world.h"

namespace tessera {

MultibodyWorld::MultibodyWorld() : impl_(std::make_unique<Impl>()) {
  EnsureOdeThreadData();
  impl_->world = dWorldCreate();
  impl_->threading = dThreadingAllocateSelfThreadedImplementation();
  dWorldSetStepThreadingImplementation(
      impl_->world, dThreadingImplementationGetFunctions(impl_->threading), impl_->threading);
  dWorldSetGravity(impl_->world, 0, 0, 0);
  dWorldSetERP(impl_->world, kRigidErp);
  dWorldSetCFM(impl_->world, kRigidCfm);
  dWorldSetContactMaxCorrectingVel(impl_->world, dInfinity);
  dWorldSetContactSurfaceLayer(impl_->world, 0.0);
  dWorldSetAutoDisableFlag(impl_->world, 0);
  impl_->contact_group = dJointGroupCreate(0);
}

MultibodyWorld::~MultibodyWorld() {
  const ScopedOdeAssertionsIgnored quiet;
  dJointGroupDestroy(impl_->contact_group);
  dWorldSetStepThreadingImplementation(impl_->world, nullptr, nullptr);
  dWorldDestroy(impl_->world);  // destroys bodies and joints
  dThreadingFreeImplementation(impl_->threading);
}

int MultibodyWorld::AddBody(const RigidBodyProperties& p) {
  if (!(p.mass > 0.0) || !p.inertia_W.allFinite())
    throw std::invalid_argument("MultibodyWorld::AddBody: mass must be > 0");
  dBodyID b = dBodyCreate(impl_->world);
  dMass m;
  const Eigen::Matrix3d& I = p.inertia_W;
  dMassSetParameters(&m, p.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1),
                     I(0, 2), I(1, 2));
  dBodySetMass(b, &m);
  dBodySetPosition(b, p.p_WoBo_W.x(), p.p_WoBo_W.y(), p.p_WoBo_W.z());
  impl_->bodies.push_back(b);
  impl_->applied_force.push_back(Eigen::Vector3d::Zero());
  return static_cast<int>(impl_->bodies.size()) - 1;
}

int MultibodyWorld::AddKinematicBody(const Eigen::Vector3d& p) {
  RigidBodyProperties props;
  props.mass = 1.0;
  props.p_WoBo_W = p;
  const int i = AddBody(props);
  dBodySetKinematic(impl_->bodies[i]);
  return i;
}

void MultibodyWorld::SetKinematic(int i, bool kinematic) {
  if (kinematic) {
    dBodySetKinematic(impl_->body(i));
  } else {
    dBodySetDynamic(impl_->body(i));
  }
}

void MultibodyWorld::SetKinematicVelocity(int i, const Eigen::Vector3d& v) {
  dBodySetLinearVel(impl_->body(i), v.x(), v.y(), v.z());
}

void MultibodyWorld::SetAppliedForce(int i, const Eigen::Vector3d& f) {
  impl_->body(i);
  impl_->applied_force[i] = f;
}

int MultibodyWorld::num_bodies() const { return static_cast<int>(impl_->bodies.size()); }

BodyState MultibodyWorld::GetBodyState(int i) const {
  dBodyID b = impl_->body(i);
  BodyState s;
  s.p_WoBo_W = ToEigen(dBodyGetPosition(b));
  const dReal* q = dBodyGetQuaternion(b);
  s.q_WB = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  s.v_WBo_W = ToEigen(dBodyGetLinearVel(b));
  s.w_WB_W = ToEigen(dBodyGetAngularVel(b));
  return s;
}

void MultibodyWorld::SetBodyState(int i, const BodyState& s) {
  dBodyID b = impl_->body(i);
  dBodySetPosition(b, s.p_WoBo_W.x(), s.p_WoBo_W.y(), s.p_WoBo_W.z());
  const dQuaternion q = {s.q_WB.w(), s.q_WB.x(), s.q_WB.y(), s.q_WB.z()};
  dBodySetQuaternion(b, q);
  dBodySetLinearVel(b, s.v_WBo_W.x(), s.v_WBo_W.y(), s.v_WBo_W.z());
  dBodySetAngularVel(b, s.w_WB_W.x(), s.w_WB_W.y(), s.w_WB_W.z());
}

double MultibodyWorld::mass(int i) const {
  dMass m;
  dBodyGetMass(impl_->body(i), &m);
  return m.mass;
}

Eigen::Vector3d MultibodyWorld::PointInWorld(int i, const Eigen::Vector3d& p) const {
  dVector3 r;
  dBodyGetRelPointPos(impl_->body(i), p.x(), p.y(), p.z(), r);
  return ToEigen(r);
}

Eigen::Vector3d MultibodyWorld::PointVelocity(int i, const Eigen::Vector3d& p) const {
  dVector3 r;
  dBodyGetPointVel(impl_->body(i), p.x(), p.y(), p.z(), r);
  return ToEigen(r);
}

Eigen::Matrix3d MultibodyWorld::Rotation(int i) const { return RotationOf(impl_->body(i)); }

int MultibodyWorld::AddFieldElement(int bi, int bj, const Eigen::Vector3d& p_WoEo_W,
                                    const Eigen::Matrix3d& R_WE,
                                    const FieldElementParameters& parameters) {
  std::string error;
  if (!parameters.IsValid(&error))
    throw std::invalid_argument("MultibodyWorld::AddFieldElement: " + error);
  if (bi == bj) throw std::invalid_argument("MultibodyWorld::AddFieldElement: i == j");
  Element e;
  e.body_i = bi;
  e.body_j = bj;
  const dBodyID b_i = impl_->body(bi), b_j = impl_->body(bj);
  const Eigen::Matrix3d R_WBi = RotationOf(b_i), R_WBj = RotationOf(b_j);
  e.p_BiEo_Bi = R_WBi.transpose() * (p_WoEo_W - ToEigen(dBodyGetPosition(b_i)));
  e.p_BjEo_Bj = R_WBj.transpose() * (p_WoEo_W - ToEigen(dBodyGetPosition(b_j)));
  e.R_BiE = R_WBi.transpose() * R_WE;
  e.R_BjE = R_WBj.transpose() * R_WE;
  e.parameters = parameters;
  for (dJointID& j : e.translation) {
    j = dJointCreateDBall(impl_->world, nullptr);
    dJointAttach(j, b_i, b_j);
    dJointSetDBallParam(j, dParamERP, 1.0);
  }
  e.rotation = dJointCreateAMotor(impl_->world, nullptr);
  dJointAttach(e.rotation, b_i, b_j);
  dJointSetAMotorMode(e.rotation, dAMotorUser);
  dJointSetAMotorNumAxes(e.rotation, 3);
  if (impl_->method != StepMethod::kOdeRows) {  // the banded solve carries them
    for (dJointID j : e.translation) dJointDisable(j);
    dJointDisable(e.rotation);
  }
  impl_->elements.push_back(e);
  return static_cast<int>(impl_->elements.size()) - 1;
}

void MultibodyWorld::SetFieldElementParameters(int element, const FieldElementParameters& p) {
  std::string error;
  if (!p.IsValid(&error))
    throw std::invalid_argument("MultibodyWorld::SetFieldElementParameters: " + error);
  impl_->elements.at(element).parameters = p;
}

int MultibodyWorld::num_field_elements() const {
  return static_cast<int>(impl_->elements.size());
}

ElementPose MultibodyWorld::Impl::PoseOf(const Element& e) const {
  const dBodyID b_i = bodies[e.body_i], b_j = bodies[e.body_j];
  const Eigen::Matrix3d R_WBi = RotationOf(b_i), R_WBj = RotationOf(b_j);
  ElementPose x;
  x.p_WoBi_W = ToEigen(dBodyGetPosition(b_i));
  x.p_WoBj_W = ToEigen(dBodyGetPosition(b_j));
  x.p_WoEio_W = x.p_WoBi_W + R_WBi * e.p_BiEo_Bi;
  x.p_WoEjo_W = x.p_WoBj_W + R_WBj * e.p_BjEo_Bj;
  x.R_WEj = R_WBj * e.R_BjE;
  x.q.head<3>() = x.R_WEj.transpose() * (x.p_WoEio_W - x.p_WoEjo_W);
  const Eigen::AngleAxisd aa(x.R_WEj.transpose() * (R_WBi * e.R_BiE));
  x.q.tail<3>() = aa.angle() * aa.axis();
  return x;
}

FieldElementState MultibodyWorld::Impl::ElementState(const Element& e) const {
  const dBodyID b_i = bodies[e.body_i], b_j = bodies[e.body_j];
  const ElementPose x = PoseOf(e);
  const Eigen::Vector3d &p_WoBi_W = x.p_WoBi_W, &p_WoBj_W = x.p_WoBj_W;
  const Eigen::Vector3d &p_WoEio_W = x.p_WoEio_W, &p_WoEjo_W = x.p_WoEjo_W;
  const Eigen::Matrix3d& R_WEj = x.R_WEj;
  FieldElementState s;
  s.q = x.q;
  // Rates at the markers' midpoint, where the rows act.
  const Eigen::Vector3d p_WoM_W = 0.5 * (p_WoEio_W + p_WoEjo_W);
  const Eigen::Vector3d w_i = ToEigen(dBodyGetAngularVel(b_i));
  const Eigen::Vector3d w_j = ToEigen(dBodyGetAngularVel(b_j));
  const Eigen::Vector3d v_i = ToEigen(dBodyGetLinearVel(b_i)) + w_i.cross(p_WoM_W - p_WoBi_W);
  const Eigen::Vector3d v_j = ToEigen(dBodyGetLinearVel(b_j)) + w_j.cross(p_WoM_W - p_WoBj_W);
  s.qdot.head<3>() = R_WEj.transpose() * (v_i - v_j);
  s.qdot.tail<3>() = R_WEj.transpose() * (w_i - w_j);
  s.evaluation = EvaluateFieldElement(e.parameters, s.q, s.qdot);
  if (!e.branch.empty()) s.maxwell_force = MaxwellForce(e.branch, s.q, e.branch_state);
  return s;
}

FieldElementState MultibodyWorld::GetFieldElementState(int element) const {
  return impl_->ElementState(impl_->elements.at(element));
}

double MultibodyWorld::FieldElementEnergy() const {
  double u = 0.0;
  for (const Element& e : impl_->elements) {
    const FieldElementState s = impl_->ElementState(e);
    u += s.evaluation.energy;
    if (!e.branch.empty()) u += MaxwellEnergy(e.branch, s.q, e.branch_state);
  }
  return u;
}

void MultibodyWorld::SetFieldElementMaxwellBranch(int element, const MaxwellBranch& branch) {
  std::string error;
  if (!branch.IsValid(&error))
    throw std::invalid_argument("MultibodyWorld::SetFieldElementMaxwellBranch: " + error);
  Element& e = impl_->elements.at(element);
  if (branch.empty()) {
    e.branch = MaxwellBranch{};
    e.branch_state.setZero();
    return;
  }
  if (impl_->method != StepMethod::kBandedImplicit)
    throw std::invalid_argument(
        "MultibodyWorld::SetFieldElementMaxwellBranch: needs StepMethod::kBandedImplicit");
  if (impl_->tangent_columns > 0)
    throw std::invalid_argument(
        "MultibodyWorld::SetFieldElementMaxwellBranch: Maxwell branches have no tangents "
        "(EnableTangents is on)");
  e.branch = branch;
  e.branch_state = impl_->PoseOf(e).q;
}

bool MultibodyWorld::Impl::HasMaxwellBranches() const {
  for (const Element& e : elements)
    if (!e.branch.empty()) return true;
  return false;
}

void MultibodyWorld::Impl::AdvanceMaxwellBranches(double h) {
  for (Element& e : elements)
    if (!e.branch.empty()) e.branch_state = AdvanceMaxwellState(e.branch, e.branch_state, PoseOf(e).q, h);
}

void MultibodyWorld::Impl::UpdateElementRows(Element& e, double h) {
  const ElementPose x = PoseOf(e);
  const Eigen::Vector3d &p_WoEio_W = x.p_WoEio_W, &p_WoEjo_W = x.p_WoEjo_W;
  const Eigen::Matrix3d& R_WEj = x.R_WEj;
  const FieldElementEvaluation ev = EvaluateFieldElement(e.parameters, x.q, Vector6d::Zero());

  // Translations: rows along the eigenvectors of A = h K_t + C (in Ej).
  const Eigen::Matrix3d A = h * ev.tangent_stiffness.topLeftCorner<3, 3>() +
                            ev.damping.topLeftCorner<3, 3>();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(A);
  const Eigen::Vector3d f_el_W = R_WEj * (-ev.elastic.head<3>());  // elastic force on I
  const Eigen::Vector3d p_WoM_W = 0.5 * (p_WoEio_W + p_WoEjo_W);
  for (int r = 0; r < 3; ++r) {
    const Eigen::Vector3d e_W = (R_WEj * eig.eigenvectors().col(r)).normalized();
    const double mu = std::max(eig.eigenvalues()(r), kMinRowImpedance);
    const Eigen::Vector3d a1 = p_WoM_W + 0.5 * kDBallLever * e_W;  // on I
    const Eigen::Vector3d a2 = p_WoM_W - 0.5 * kDBallLever * e_W;  // on J
    dJointSetDBallAnchor1(e.translation[r], a1.x(), a1.y(), a1.z());
    dJointSetDBallAnchor2(e.translation[r], a2.x(), a2.y(), a2.z());
    // rhs = (ERP/h)(target - lever) = f/mu  =>  target = lever + h f/mu.
    dJointSetDBallDistance(e.translation[r], kDBallLever + h * e_W.dot(f_el_W) / mu);
    dJointSetDBallParam(e.translation[r], dParamCFM, 1.0 / mu);
  }
  // Rotations: motor rows about the axes of Ej; A_i = (h + DR) T_i.
  static constexpr int kVel[3] = {dParamVel, dParamVel2, dParamVel3};
  static constexpr int kCfm[3] = {dParamCFM, dParamCFM2, dParamCFM3};
  static constexpr int kFMax[3] = {dParamFMax, dParamFMax2, dParamFMax3};
  for (int r = 0; r < 3; ++r) {
    const Eigen::Vector3d axis = R_WEj.col(r);
    dJointSetAMotorAxis(e.rotation, r, 0, axis.x(), axis.y(), axis.z());
    const double a_r = std::max(h * ev.tangent_stiffness(3 + r, 3 + r) +
                                    ev.damping(3 + r, 3 + r), kMinRowImpedance);
    dJointSetAMotorParam(e.rotation, kFMax[r], dInfinity);
    dJointSetAMotorParam(e.rotation, kCfm[r], 1.0 / a_r);
    dJointSetAMotorParam(e.rotation, kVel[r], -ev.elastic(3 + r) / a_r);
  }
}

int MultibodyWorld::AddBallJoint(int a, int b, const Eigen::Vector3d& p) {
  BallJoint bj;
  bj.body_a = a;
  bj.body_b = b;
  bj.joint = dJointCreateBall(impl_->world, nullptr);
  dJointAttach(bj.joint, impl_->body(a), impl_->body_or_world(b));
  dJointSetBallAnchor(bj.joint, p.x(), p.y(), p.z());
  // Feedback pointers are (re)registered at every Step, so growing the
  // vector here cannot leave ODE with a dangling pointer.
  impl_->balls.push_back(bj);
  return static_cast<int>(impl_->balls.size()) - 1;
}

void MultibodyWorld::SetBallJointCompliance(int joint, double k, double c) {
  if (k < 0.0 || c < 0.0) throw std::invalid_argument("ball joint compliance must be >= 0");
  BallJoint& b = impl_->balls.at(joint);
  b.stiffness = k;
  b.damping = c;
}

void MultibodyWorld::ReanchorBallJoint(int joint) {
  BallJoint& b = impl_->balls.at(joint);
  dVector3 p;
  dJointGetBallAnchor(b.joint, p);  // anchor on body a, in W
  dJointSetBallAnchor(b.joint, p[0], p[1], p[2]);
}

void MultibodyWorld::SetBallJointFriction(int joint, double mu_s, double mu_d, double arm,
                                          double transition) {
  if (mu_s < 0 || mu_d < 0 || arm < 0 || !(transition > 0))
    throw std::invalid_argument("ball joint friction parameters out of range");
  BallJoint& b = impl_->balls.at(joint);
  if (b.friction == nullptr) {
    b.friction = dJointCreateAMotor(impl_->world, nullptr);
    dJointAttach(b.friction, impl_->body(b.body_a), impl_->body_or_world(b.body_b));
    dJointSetAMotorMode(b.friction, dAMotorUser);
    dJointSetAMotorNumAxes(b.friction, 3);
    dJointSetAMotorAxis(b.friction, 0, 0, 1, 0, 0);
    dJointSetAMotorAxis(b.friction, 1, 0, 0, 1, 0);
    dJointSetAMotorAxis(b.friction, 2, 0, 0, 0, 1);
  }
  b.mu_static = mu_s;
  b.mu_dynamic = mu_d;
  b.arm = arm;
  b.transition = transition;
}

void MultibodyWorld::Impl::UpdateBallRows(BallJoint& b, double h) {
  if (b.stiffness > 0.0) {
    const double impedance = h * b.stiffness + b.damping;
    dJointSetBallParam(b.joint, dParamERP, h * b.stiffness / impedance);
    dJointSetBallParam(b.joint, dParamCFM, 1.0 / impedance);
  } else {
    dJointSetBallParam(b.joint, dParamERP, kRigidErp);
    dJointSetBallParam(b.joint, dParamCFM, kRigidCfm);
  }
  if (b.friction == nullptr) return;
  // Bound from the last step's reaction (explicit in the bound only).
  const double reaction = ToEigen(b.feedback.f1).norm();
  Eigen::Vector3d w_rel = ToEigen(dBodyGetAngularVel(bodies[b.body_a]));
  if (b.body_b >= 0) w_rel -= ToEigen(dBodyGetAngularVel(bodies[b.body_b]));
  const double mu = w_rel.norm() < b.transition ? b.mu_static : b.mu_dynamic;
  b.fmax = mu * reaction * b.arm;
  // First guess of the friction state per axis: as it ended the last step,
  // and sliding where the last step's sticking torque exceeds the new bound.
  const Eigen::Vector3d stick_torque = ToEigen(b.friction_feedback.t1);
  for (int r = 0; r < 3; ++r) {
    int& sigma = b.slide_sign[r];
    if (sigma != 0 && w_rel(r) * sigma <= 0.0) sigma = 0;
    if (sigma == 0 && std::abs(stick_torque(r)) > b.fmax)
      sigma = stick_torque(r) > 0.0 ? -1 : 1;
  }
}

void MultibodyWorld::Impl::SetBallFrictionRows(BallJoint& b, bool bounded_friction) {
  static constexpr int kFMax[3] = {dParamFMax, dParamFMax2, dParamFMax3};
  static constexpr int kVel[3] = {dParamVel, dParamVel2, dParamVel3};
  b.explicit_torque.setZero();
  for (int r = 0; r < 3; ++r) {
    dJointSetAMotorParam(b.friction, kVel[r], 0.0);
    if (bounded_friction) {
      // ODE's bounded row (LCP). A zero bound would drop the row.
      dJointSetAMotorParam(b.friction, kFMax[r], std::max(b.fmax, kMinFrictionBound));
    } else if (!(b.fmax > kMinFrictionBound)) {
      dJointSetAMotorParam(b.friction, kFMax[r], 0.0);  // no friction: no row
    } else if (b.slide_sign[r] == 0) {
      dJointSetAMotorParam(b.friction, kFMax[r], dInfinity);  // sticking
    } else {
      dJointSetAMotorParam(b.friction, kFMax[r], 0.0);  // sliding: no row
      b.explicit_torque(r) = -b.slide_sign[r] * b.fmax;
    }
  }
}

void MultibodyWorld::SetBallJointSlipForce(int joint, double slip_force, double slip_damping) {
  if (!(slip_force > 0.0))
    throw std::invalid_argument("MultibodyWorld::SetBallJointSlipForce: slip_force must be > 0 (N)");
  if (!(slip_damping >= 0.0) || !std::isfinite(slip_damping))
    throw std::invalid_argument(
        "MultibodyWorld::SetBallJointSlipForce: slip_damping must be finite and >= 0 (N*s/m)");
  if (impl_->method != StepMethod::kBandedImplicit)
    throw std::invalid_argument("MultibodyWorld::SetBallJointSlipForce: needs StepMethod::kBandedImplicit");
  if (impl_->tangent_columns > 0)
    throw std::invalid_argument("MultibodyWorld::SetBallJointSlipForce: grips have no tangents");
  BallJoint& b = impl_->balls.at(joint);
  b.slip_force = slip_force;
  b.slip_damping = slip_damping;
  b.slip_steps = 0;
  dJointDisable(b.joint);  // its rows are the banded solve's now
}

int MultibodyWorld::BallJointSlipSteps(int joint) const { return impl_->balls.at(joint).slip_steps; }

bool MultibodyWorld::Impl::HasGrips() const {
  for (const BallJoint& b : balls)
    if (b.grip()) return true;
  return false;
}

void MultibodyWorld::Impl::ReanchorSlidGrips() {
  for (BallJoint& b : balls) {
    if (!b.grip() || !b.slid) continue;
    dVector3 p;
    dJointGetBallAnchor(b.joint, p);  // the anchor on body a (the horn), in W
    dJointSetBallAnchor(b.joint, p[0], p[1], p[2]);
    ++b.slip_steps;
    b.slid = false;
  }
}

Eigen::Vector3d MultibodyWorld::BallJointForceOnA(int joint) const {
  return ToEigen(impl_->balls.at(joint).feedback.f1);
}

Eigen::Vector3d MultibodyWorld::BallJointTorqueOnA(int joint) const {
  const BallJoint& b = impl_->balls.at(joint);
  Eigen::Vector3d t = ToEigen(b.feedback.t1);
  if (b.friction) t += ToEigen(b.friction_feedback.t1) + b.explicit_torque;
  return t;
}

Eigen::Vector3d MultibodyWorld::BallJointAnchorOnA(int joint) const {
  dVector3 p;
  dJointGetBallAnchor(impl_->balls.at(joint).joint, p);
  return ToEigen(p);
}

int MultibodyWorld::AddPrismaticJoint(int body, const Eigen::Vector3d& axis) {
  Prismatic p;
  p.body = body;
  p.joint = dJointCreateSlider(impl_->world, nullptr);
  dJointAttach(p.joint, impl_->body(body), nullptr);
  const Eigen::Vector3d a = axis.normalized();
  dJointSetSliderAxis(p.joint, a.x(), a.y(), a.z());
  impl_->prismatics.push_back(p);
  return static_cast<int>(impl_->prismatics.size()) - 1;
}

Eigen::Vector3d MultibodyWorld::PrismaticForceOnBody(int joint) const {
  return ToEigen(impl_->prismatics.at(joint).feedback.f1);
}

void MultibodyWorld::SetContactLaw(const PenaltyContactLaw& law) {
  if (std::string error; !law.IsValid(&error))
    throw std::invalid_argument("MultibodyWorld::SetContactLaw: " + error);
  impl_->law = law;
}

const PenaltyContactLaw& MultibodyWorld::contact_law() const { return impl_->law; }

void MultibodyWorld::SetContacts(std::vector<ContactIncident> contacts) {
  impl_->pending_contacts = std::move(contacts);
}

const std::vector<ContactResult>& MultibodyWorld::contact_results() const {
  return impl_->contact_results;
}

void MultibodyWorld::Impl::TakeSnapshot() {
  snapshot.resize(bodies.size());
  for (size_t i = 0; i < bodies.size(); ++i) {
    BodySnapshot& s = snapshot[i];
    const dReal* p = dBodyGetPosition(bodies[i]);
    const dReal* q = dBodyGetQuaternion(bodies[i]);
    const dReal* v = dBodyGetLinearVel(bodies[i]);
    const dReal* w = dBodyGetAngularVel(bodies[i]);
    for (int k = 0; k < 3; ++k) {
      s.p[k] = p[k];
      s.v[k] = v[k];
      s.w[k] = w[k];
    }
    for (int k = 0; k < 4; ++k) s.q[k] = q[k];
  }
}

void MultibodyWorld::Impl::RestoreSnapshot() {
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodySnapshot& s = snapshot[i];
    dBodySetPosition(bodies[i], s.p[0], s.p[1], s.p[2]);
    dBodySetQuaternion(bodies[i], s.q);
    dBodySetLinearVel(bodies[i], s.v[0], s.v[1], s.v[2]);
    dBodySetAngularVel(bodies[i], s.w[0], s.w[1], s.w[2]);
  }
}

void MultibodyWorld::Impl::PlanContacts(double h) {
  contact_plans.assign(pending_contacts.size(), ContactPlan{});
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactIncident& c = pending_contacts[k];
    if (!(c.depth > 0.0)) continue;
    ContactPlan& plan = contact_plans[k];
    plan.f_el = law.ElasticForce(c.depth);
    plan.impedance =
        std::max(h * law.TangentStiffness(c.depth) + law.DampingCoefficient(c.depth),
                 kMinRowImpedance);
    // Slip speed at the contact point now, for the friction bound.
    dBodyID a = body(c.body_a);
    dBodyID b = body_or_world(c.body_b);
    dVector3 va, vb = {0, 0, 0};
    dBodyGetPointVel(a, c.p_WoC_W.x(), c.p_WoC_W.y(), c.p_WoC_W.z(), va);
    if (b) dBodyGetPointVel(b, c.p_WoC_W.x(), c.p_WoC_W.y(), c.p_WoC_W.z(), vb);
    const Eigen::Vector3d v_rel = ToEigen(va) - ToEigen(vb);
    plan.v_t_W = v_rel - v_rel.dot(c.normal_W) * c.normal_W;
    const double slip = plan.v_t_W.norm();
    plan.mu = slip <= law.stiction_velocity ? law.mu_static : law.FrictionCoefficient(slip);
    plan.viscous = law.mu_static * std::max(plan.f_el, 1e-9) / law.stiction_velocity;
  }
}

void MultibodyWorld::Impl::CreateContactJoints() {
  dJointGroupEmpty(contact_group);
  contact_feedback.assign(pending_contacts.size(), dJointFeedback{});
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactIncident& c = pending_contacts[k];
    if (!(c.depth > 0.0)) continue;
    ContactPlan& plan = contact_plans[k];
    dBodyID a = body(c.body_a);
    dBodyID b = body_or_world(c.body_b);
    dContact contact{};
    contact.surface.mode = dContactSoftCFM | dContactSoftERP | dContactMotionN;
    contact.surface.soft_erp = 0.0;
    contact.surface.soft_cfm = 1.0 / plan.impedance;
    contact.surface.motionN = plan.f_el / plan.impedance;
    if (plan.mu > 0.0 && law.mu_static > 0.0) {
      // Viscous regularisation of stiction: |F_t| = (mu_s F_n / v_s) |v_t|,
      // bounded by ODE's friction pyramid coupled to the normal force.
      contact.surface.mode |= dContactApprox1 | dContactSlip1 | dContactSlip2;
      contact.surface.mu = plan.mu;
      contact.surface.slip1 = 1.0 / plan.viscous;
      contact.surface.slip2 = 1.0 / plan.viscous;
    } else {
      contact.surface.mu = 0.0;
    }
    contact.geom.pos[0] = c.p_WoC_W.x();
    contact.geom.pos[1] = c.p_WoC_W.y();
    contact.geom.pos[2] = c.p_WoC_W.z();
    contact.geom.normal[0] = c.normal_W.x();
    contact.geom.normal[1] = c.normal_W.y();
    contact.geom.normal[2] = c.normal_W.z();
    contact.geom.depth = c.depth;
    dJointID j = dJointCreateContact(world, contact_group, &contact);
    dJointAttach(j, a, b);
    dJointSetFeedback(j, &contact_feedback[k]);
  }
}

bool MultibodyWorld::Impl::UpdateFrictionStates() {
  // Vise friction: the solution is the LCP's (with this step's bounds) when
  // every sticking axis is within its bound and every sliding one still
  // rotates against its torque. Flips the axes that are not; returns whether
  // any was.
  bool changed = false;
  for (BallJoint& b : balls) {
    if (!b.friction || !(b.fmax > kMinFrictionBound)) continue;
    Eigen::Vector3d w_rel = ToEigen(dBodyGetAngularVel(bodies[b.body_a]));
    if (b.body_b >= 0) w_rel -= ToEigen(dBodyGetAngularVel(bodies[b.body_b]));
    const Eigen::Vector3d torque = ToEigen(b.friction_feedback.t1);
    for (int r = 0; r < 3; ++r) {
      int& sigma = b.slide_sign[r];
      if (sigma == 0) {
        if (std::abs(torque(r)) > b.fmax * (1.0 + kFrictionSlack)) {
          sigma = torque(r) > 0.0 ? -1 : 1;
          changed = true;
        }
      } else if (sigma * w_rel(r) < 0.0) {
        sigma = 0;
        changed = true;
      }
    }
  }
  return changed;
}

void MultibodyWorld::Impl::PrepareJointsAndContacts(double h) {
  for (BallJoint& b : balls) {
    dJointSetFeedback(b.joint, &b.feedback);
    if (b.friction) dJointSetFeedback(b.friction, &b.friction_feedback);
    UpdateBallRows(b, h);
  }
  for (Prismatic& p : prismatics) dJointSetFeedback(p.joint, &p.feedback);
  PlanContacts(h);
}

StepStatus MultibodyWorld::Impl::StepOdeRows(double h) {
  StepStatus status;
  for (Element& e : elements) UpdateElementRows(e, h);
  PrepareJointsAndContacts(h);
  TakeSnapshot();
  // Vise friction: solve with the sticking axes unbounded and the sliding
  // ones explicit, switch the axes whose state the solution contradicts
  // and solve again; after kMaxFrictionSolves, ODE's bounded rows. Contact
  // friction stays in ODE's bounded rows: dContactApprox1 bounds it by the
  // normal force of the frictionless sub-problem, which an unbounded or
  // explicit formulation cannot reproduce without a second solve.
  for (int attempt = 0; attempt <= kMaxFrictionSolves; ++attempt) {
    const bool bounded = attempt == kMaxFrictionSolves;
    if (attempt > 0) RestoreSnapshot();
    for (BallJoint& b : balls) {
      if (!b.friction) continue;
      SetBallFrictionRows(b, bounded);
      // A motor left without rows writes no feedback.
      b.friction_feedback = dJointFeedback{};
      const Eigen::Vector3d& t = b.explicit_torque;
      if (t.squaredNorm() > 0.0) {
        dBodyAddTorque(bodies[b.body_a], t.x(), t.y(), t.z());
        if (b.body_b >= 0) dBodyAddTorque(bodies[b.body_b], -t.x(), -t.y(), -t.z());
      }
    }
    CreateContactJoints();
    for (size_t i = 0; i < bodies.size(); ++i) {
      const Eigen::Vector3d& f = applied_force[i];
      if (f.squaredNorm() > 0.0) dBodyAddForce(bodies[i], f.x(), f.y(), f.z());
    }
    ++statistics.solves;
    if (!dWorldStep(world, h)) {
      status.ok = false;
      status.message = "dWorldStep failed (out of memory)";
      return status;
    }
    if (bounded || !UpdateFrictionStates()) break;
  }
  contact_force_on_a.assign(pending_contacts.size(), Eigen::Vector3d::Zero());
  for (size_t k = 0; k < pending_contacts.size(); ++k)
    if (pending_contacts[k].depth > 0.0) contact_force_on_a[k] = ToEigen(contact_feedback[k].f1);
  return status;
}

void MultibodyWorld::Impl::EnableElementJoints(bool enable) {
  for (Element& e : elements) {
    for (dJointID j : e.translation) enable ? dJointEnable(j) : dJointDisable(j);
    enable ? dJointEnable(e.rotation) : dJointDisable(e.rotation);
  }
  if (!enable) dJointGroupEmpty(contact_group);
}

void MultibodyWorld::SetStepMethod(StepMethod method) {
  if (method != StepMethod::kBandedImplicit && impl_->tangent_columns > 0)
    throw std::invalid_argument("MultibodyWorld::SetStepMethod: tangents need kBandedImplicit");
  if (method != StepMethod::kBandedImplicit && impl_->HasMaxwellBranches())
    throw std::invalid_argument("MultibodyWorld::SetStepMethod: Maxwell branches need kBandedImplicit");
  if (method != StepMethod::kBandedImplicit && impl_->HasGrips())
    throw std::invalid_argument("MultibodyWorld::SetStepMethod: grips need kBandedImplicit");
  impl_->method = method;
  impl_->EnableElementJoints(method == StepMethod::kOdeRows);
}

StepMethod MultibodyWorld::step_method() const { return impl_->method; }

void MultibodyWorld::SetFoldContactFriction(bool on) { impl_->fold_contact_friction = on; }
bool MultibodyWorld::fold_contact_friction() const { return impl_->fold_contact_friction; }
void MultibodyWorld::SetContactFrictionDisk(bool on) {
  if (on && impl_->tangent_columns > 0)
    throw std::invalid_argument("MultibodyWorld::SetContactFrictionDisk: the disk has no tangents");
  impl_->contact_friction_disk = on;
}
bool MultibodyWorld::contact_friction_disk() const { return impl_->contact_friction_disk; }

const StepStatistics& MultibodyWorld::statistics() const { return impl_->statistics; }

StepStatus MultibodyWorld::Step(double h) {
  if (!(h > 0.0)) throw std::invalid_argument("MultibodyWorld::Step: h must be > 0");
  Impl& m = *impl_;
  StepStatus status;
  try {
    status = m.method == StepMethod::kOdeRows ? m.StepOdeRows(h) : m.StepBanded(h);
  } catch (const OdeError& error) {
    status.ok = false;
    status.message = error.what();
  }
  if (!status.ok) return status;
  m.AdvanceMaxwellBranches(h);
  m.ReanchorSlidGrips();
  m.time += h;
  ++m.statistics.steps;
  m.contact_results.clear();
  for (size_t k = 0; k < m.pending_contacts.size(); ++k) {
    const ContactIncident& c = m.pending_contacts[k];
    if (!(c.depth > 0.0)) continue;
    ContactResult r;
    r.incident = c;
    r.f_on_a_W = m.contact_force_on_a[k];
    r.normal_force = r.f_on_a_W.dot(c.normal_W);
    m.contact_results.push_back(r);
  }

  m.pending_contacts.clear();
  for (size_t i = 0; i < m.bodies.size(); ++i) {
    const BodyState s = GetBodyState(static_cast<int>(i));
    if (!s.p_WoBo_W.allFinite() || !s.v_WBo_W.allFinite() || !s.w_WB_W.allFinite() ||
        !s.q_WB.coeffs().allFinite()) {
      status.ok = false;
      status.message = "non-finite state of body " + std::to_string(i) + " at t = " +
                       std::to_string(m.time) + " s";
      return status;
    }
  }
  return status;
}

double MultibodyWorld::time() const { return impl_->time; }

}  // namespace tessera
