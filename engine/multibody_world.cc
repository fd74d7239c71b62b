#include "engine/multibody_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <ode/ode.h>
#include <ode/threading_impl.h>

#include "engine/implicit_force_solver.h"
#include "engine/ode_world.h"

namespace tessera {
namespace {

// Lever of the DBall rows: anchors at M -/+ kDBallLever/2 along the row.
// Its value does not change the row (the direction is exact, the target rate
// is set through the target distance); 1 mm keeps the direction well
// conditioned at tissue scale.
constexpr double kDBallLever = 1e-3;  // m
// Smallest accepted row stiffness h*k + c, to keep CFM finite (N/m or N*m/rad
// per (m/s)). Rows that would be softer are this soft.
constexpr double kMinRowImpedance = 1e-9;
// CFM of rigid rows (world default, ball joints, slider): m/s per N.
constexpr double kRigidCfm = 1e-10;
constexpr double kRigidErp = 0.2;
// Friction bounds (N, N*m) at or below this are no friction.
constexpr double kMinFrictionBound = 1e-12;
// Relative slack of the friction consistency checks, against flip-flopping
// on rows that sit exactly at their bound.
constexpr double kFrictionSlack = 1e-9;
// Solves per step with the vise friction axes switched between unbounded
// (sticking) and explicit (sliding) before falling back to ODE's bounded
// LCP rows.
constexpr int kMaxFrictionSolves = 6;
// Solves of the banded step with contact normals switched on or off where
// the last solve contradicted them (a pulling normal force, or a released
// contact the step would press again), before the step keeps the last one.
constexpr int kMaxActiveSetSolves = 10;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Rows of the velocity of the point p (offset r from the COM) of a body:
// v_P = [I, -[r]x] u.
Eigen::Matrix<double, 3, 6> PointJacobian(const Eigen::Vector3d& r) {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>().setIdentity();
  j.rightCols<3>() = -Skew(r);
  return j;
}

Eigen::Vector3d ToEigen(const dReal* v) { return {v[0], v[1], v[2]}; }

Eigen::Matrix3d RotationOf(dBodyID b) {
  const dReal* r = dBodyGetRotation(b);  // 3x4, row-major
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = r[4 * i + j];
  return m;
}

struct Element {
  int body_i = -1, body_j = -1;
  Eigen::Vector3d p_BiEo_Bi, p_BjEo_Bj;  // marker origins in the bodies
  Eigen::Matrix3d R_BiE, R_BjE;          // marker orientations in the bodies
  FieldElementParameters parameters;
  dJointID translation[3] = {nullptr, nullptr, nullptr};
  dJointID rotation = nullptr;
};

// An element's markers as the bodies are now, and its q (Ei relative to Ej).
struct ElementPose {
  Eigen::Vector3d p_WoBi_W, p_WoBj_W, p_WoEio_W, p_WoEjo_W;
  Eigen::Matrix3d R_WEj;
  Vector6d q;
};

struct BallJoint {
  int body_a = -1, body_b = -1;
  dJointID joint = nullptr;
  dJointFeedback feedback{};
  double stiffness = 0.0, damping = 0.0;
  dJointID friction = nullptr;  // angular motor, when friction is set
  dJointFeedback friction_feedback{};
  double mu_static = 0.0, mu_dynamic = 0.0, arm = 0.0, transition = 1.0;
  // Friction state per world axis: 0 sticking (rigid unbounded motor row),
  // +/-1 sliding with that sign of the relative rotation (constant torque
  // -sign * fmax, no row).
  int slide_sign[3] = {0, 0, 0};
  double fmax = 0.0;                                          // N*m, this step
  Eigen::Vector3d explicit_torque = Eigen::Vector3d::Zero();  // on a, this step
};

// One contact's rows for this step.
struct ContactPlan {
  double f_el = 0.0, impedance = 0.0;
  double mu = 0.0;       // friction coefficient at the slip speed now
  double viscous = 0.0;  // c = mu_s F_n / v_s (N per m/s)
  // Banded step: the normal row (soft, in the banded matrix) on or off; the
  // friction as two bounded rows along t1 (the slip direction at the start
  // of the step) and t2 = n x t1.
  bool active = true;
  Eigen::Vector3d t1_W = Eigen::Vector3d::Zero(), t2_W = Eigen::Vector3d::Zero();
  int friction_row = -1;  // first of its two hard rows, -1 when none
  // Bounds of the two rows: the box inscribed in the disk |F_t| <= mu F_n
  // with a corner at the last step's friction force (so a sliding contact
  // keeps mu F_n along its slip and none across it).
  double bound1 = 0.0, bound2 = 0.0;
  int coupling = -1;  // index into the soft couplings, -1 when inactive
};

struct BodySnapshot {
  dVector3 p, v, w;
  dQuaternion q;
};

struct Prismatic {
  int body = -1;
  dJointID joint = nullptr;
  dJointFeedback feedback{};
};

}  // namespace

struct MultibodyWorld::Impl {
  dWorldID world = nullptr;
  // Each world steps with its own self-threaded implementation: ODE's
  // default one is a process-wide object, and worlds stepped concurrently
  // from several threads (parallel Jacobian columns) crash in its island
  // search when they share it.
  dThreadingImplementationID threading = nullptr;
  dJointGroupID contact_group = nullptr;
  std::vector<dBodyID> bodies;
  std::vector<Eigen::Vector3d> applied_force;
  std::vector<Element> elements;
  std::vector<BallJoint> balls;
  std::vector<Prismatic> prismatics;
  PenaltyContactLaw law;
  std::vector<ContactIncident> pending_contacts;
  std::vector<ContactResult> contact_results;
  std::vector<dJointFeedback> contact_feedback;
  std::vector<ContactPlan> contact_plans;
  std::vector<BodySnapshot> snapshot;
  double time = 0.0;
  StepMethod method = StepMethod::kBandedImplicit;
  StepStatistics statistics;
  // Banded step work storage.
  ImplicitForceSolver solver;
  std::vector<SolverBody> solver_bodies;
  std::vector<SoftCoupling> couplings;  // elements first, then contacts
  std::vector<HardRow> hard_rows;
  std::vector<SolverVector6> base_wrench;  // applied force + gyroscopic torque
  // Hard rows [first_friction_row, first_contact_row) are vise friction,
  // of these joints; from first_contact_row on, contact friction.
  int first_friction_row = 0, first_contact_row = 0;
  std::vector<int> friction_joint;
  std::vector<Eigen::Vector3d> contact_force_on_a;
  // Last step's friction force on a per contact (matched by bodies and tag).
  struct PreviousFriction {
    int body_a, body_b, tag;
    Eigen::Vector3d f_t_W;
  };
  std::vector<PreviousFriction> previous_friction;

  dBodyID body(int i) const {
    if (i < 0 || i >= static_cast<int>(bodies.size()))
      throw std::out_of_range("MultibodyWorld: no body " + std::to_string(i));
    return bodies[i];
  }
  dBodyID body_or_world(int i) const { return i < 0 ? nullptr : body(i); }

  void UpdateElementRows(Element& e, double h);
  void UpdateBallRows(BallJoint& b, double h);
  void PlanContacts(double h);
  void CreateContactJoints();
  void SetBallFrictionRows(BallJoint& b, bool bounded_friction);
  bool UpdateFrictionStates();
  void TakeSnapshot();
  void RestoreSnapshot();
  // Banded step (StepMethod::kBandedImplicit).
  StepStatus StepBanded(double h);
  // Feedback pointers, ball-joint rows and friction bounds, contact plans:
  // what both step methods do first.
  void PrepareJointsAndContacts(double h);
  StepStatus StepOdeRows(double h);
  void CollectBodies();
  SoftCoupling ElementCoupling(const Element& e, double h) const;
  void AddContactCouplings();
  void AddContactFrictionRows();
  void CollectHardRows(double h);
  bool UpdateContactStates(const ImplicitStepSolution& sol);
  void EnableElementJoints(bool enable);

  ElementPose PoseOf(const Element& e) const;
  FieldElementState ElementState(const Element& e) const;
};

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
  return s;
}

FieldElementState MultibodyWorld::GetFieldElementState(int element) const {
  return impl_->ElementState(impl_->elements.at(element));
}

double MultibodyWorld::FieldElementEnergy() const {
  double u = 0.0;
  for (const Element& e : impl_->elements) u += impl_->ElementState(e).evaluation.energy;
  return u;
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
  if (!(law.exponent > 1.0) || law.stiffness < 0 || law.damping < 0 || !(law.dmax > 0) ||
      law.mu_static < 0 || law.mu_dynamic < 0 || !(law.stiction_velocity > 0) ||
      !(law.friction_velocity > law.stiction_velocity))
    throw std::invalid_argument("MultibodyWorld::SetContactLaw: parameters out of range");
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
    const Eigen::Vector3d v_t = v_rel - v_rel.dot(c.normal_W) * c.normal_W;
    const double slip = v_t.norm();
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

void MultibodyWorld::Impl::CollectBodies() {
  const size_t n = bodies.size();
  solver_bodies.resize(n);
  base_wrench.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const dBodyID b = bodies[i];
    SolverBody& sb = solver_bodies[i];
    sb.kinematic = dBodyIsKinematic(b) != 0;
    sb.u0.head<3>() = ToEigen(dBodyGetLinearVel(b));
    sb.u0.tail<3>() = ToEigen(dBodyGetAngularVel(b));
    base_wrench[i].setZero();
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
    base_wrench[i].head<3>() = applied_force[i];
    // ODE's dWorldStep adds the gyroscopic torque explicitly; the same here.
    if (dBodyGetGyroscopicMode(b)) base_wrench[i].tail<3>() = -w.cross(sb.inertia_W * w);
  }
}

SoftCoupling MultibodyWorld::Impl::ElementCoupling(const Element& e, double h) const {
  const ElementPose x = PoseOf(e);
  const Eigen::Vector3d &p_WoBi_W = x.p_WoBi_W, &p_WoBj_W = x.p_WoBj_W;
  const Eigen::Vector3d &p_WoEio_W = x.p_WoEio_W, &p_WoEjo_W = x.p_WoEjo_W;
  const Eigen::Matrix3d& R_WEj = x.R_WEj;
  const FieldElementEvaluation ev = EvaluateFieldElement(e.parameters, x.q, Vector6d::Zero());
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
  // viscous regularisation of stiction, c = mu_s F_n / v_s, as ODE's slip)
  // bounded as the bounded LCP ODE solves for its friction pyramid, here
  // with F_n the contact's elastic force at the start of the step, the first
  // axis along the slip there and the box of bounds inscribed in the disk
  // |F_t| <= mu F_n at the last step's friction force: a sliding contact is
  // bounded by mu F_n along its slip (not sqrt(2) mu F_n as a pyramid).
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
      row.cfm = 1.0 / plan.viscous;
      row.lo = -bound;
      row.hi = bound;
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

StepStatus MultibodyWorld::Impl::StepBanded(double h) {
  StepStatus status;
  PrepareJointsAndContacts(h);
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    ContactPlan& plan = contact_plans[k];
    const ContactIncident& c = pending_contacts[k];
    // Friction axes: t1 along the slip at the start of the step.
    dVector3 va, vb = {0, 0, 0};
    dBodyGetPointVel(bodies[c.body_a], c.p_WoC_W.x(), c.p_WoC_W.y(), c.p_WoC_W.z(), va);
    if (c.body_b >= 0)
      dBodyGetPointVel(bodies[c.body_b], c.p_WoC_W.x(), c.p_WoC_W.y(), c.p_WoC_W.z(), vb);
    Eigen::Vector3d v_t = ToEigen(va) - ToEigen(vb);
    v_t -= v_t.dot(c.normal_W) * c.normal_W;
    plan.t1_W = v_t.norm() > 1e-12 ? Eigen::Vector3d(v_t.normalized())
                                   : Eigen::Vector3d(c.normal_W.unitOrthogonal());
    plan.t2_W = c.normal_W.cross(plan.t1_W);
    const double bound = plan.mu * plan.f_el;
    Eigen::Vector3d f_prev = Eigen::Vector3d::Zero();
    for (const PreviousFriction& pf : previous_friction)
      if (pf.body_a == c.body_a && pf.body_b == c.body_b && pf.tag == c.tag) f_prev = pf.f_t_W;
    const double u1 = bound > 0.0 ? std::min(1.0, std::abs(f_prev.dot(plan.t1_W)) / bound) : 0.0;
    const double u2 = bound > 0.0 ? std::min(1.0, std::abs(f_prev.dot(plan.t2_W)) / bound) : 0.0;
    plan.bound1 = bound * std::sqrt(std::max(0.0, 1.0 - u2 * u2));
    plan.bound2 = bound * std::sqrt(std::max(0.0, 1.0 - u1 * u1));
  }
  CollectBodies();
  for (size_t i = 0; i < bodies.size(); ++i) solver_bodies[i].wrench = base_wrench[i];
  couplings.clear();
  for (const Element& e : elements) couplings.push_back(ElementCoupling(e, h));
  const size_t n_elements = couplings.size();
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
    // Contact forces of this solution, before its states are updated.
    contact_force_on_a.assign(pending_contacts.size(), Eigen::Vector3d::Zero());
    for (size_t k = 0; k < pending_contacts.size(); ++k) {
      const ContactPlan& plan = contact_plans[k];
      if (plan.coupling < 0) continue;
      Eigen::Vector3d f = sol.lambda[plan.coupling](0) * pending_contacts[k].normal_W;
      if (plan.friction_row >= 0)
        f += sol.lambda_hard[plan.friction_row] * plan.t1_W +
             sol.lambda_hard[plan.friction_row + 1] * plan.t2_W;
      contact_force_on_a[k] = f;
    }
    if (!UpdateContactStates(sol)) {
      converged = true;
      break;
    }
  }
  previous_friction.clear();
  for (size_t k = 0; k < pending_contacts.size(); ++k) {
    const ContactPlan& plan = contact_plans[k];
    if (plan.friction_row < 0) continue;
    const ContactIncident& c = pending_contacts[k];
    previous_friction.push_back({c.body_a, c.body_b, c.tag,
                                 sol.lambda_hard[plan.friction_row] * plan.t1_W +
                                     sol.lambda_hard[plan.friction_row + 1] * plan.t2_W});
  }
  // Not converged: the last solution is kept (the contact states it was
  // solved with differ from the ones its forces imply by one switch).
  if (!converged) ++statistics.unconverged_active_sets;

  std::vector<SolverVector6> wrench =
      ImplicitForceSolver::SoftWrenches(solver_bodies, couplings, sol);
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

void MultibodyWorld::SetStepMethod(StepMethod method) {
  impl_->method = method;
  impl_->EnableElementJoints(method == StepMethod::kOdeRows);
}

StepMethod MultibodyWorld::step_method() const { return impl_->method; }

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
