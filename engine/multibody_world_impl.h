#pragma once
// Internal to engine/multibody_world*.cc: the private state of
// MultibodyWorld (its Impl) and the helpers both step methods share. Not
// part of the engine's interface; includes ODE.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <ode/ode.h>

#include "engine/implicit_force_solver.h"
#include "engine/multibody_world.h"

namespace tessera {
namespace multibody_internal {

// Lever of the DBall rows: anchors at M -/+ kDBallLever/2 along the row.
// Its value does not change the row (the direction is exact, the target rate
// is set through the target distance); 1 mm keeps the direction well
// conditioned at tissue scale.
inline constexpr double kDBallLever = 1e-3;  // m
// Smallest accepted row stiffness h*k + c, to keep CFM finite (N/m or N*m/rad
// per (m/s)). Rows that would be softer are this soft.
inline constexpr double kMinRowImpedance = 1e-9;
// CFM of rigid rows (world default, ball joints, slider): m/s per N.
inline constexpr double kRigidCfm = 1e-10;
inline constexpr double kRigidErp = 0.2;
// Friction bounds (N, N*m) at or below this are no friction.
inline constexpr double kMinFrictionBound = 1e-12;
// Relative slack of the friction consistency checks, against flip-flopping
// on rows that sit exactly at their bound.
inline constexpr double kFrictionSlack = 1e-9;
// Solves per step with the vise friction axes switched between unbounded
// (sticking) and explicit (sliding) before falling back to ODE's bounded
// LCP rows.
inline constexpr int kMaxFrictionSolves = 6;
// Solves of the banded step with contact normals switched on or off where
// the last solve contradicted them (a pulling normal force, or a released
// contact the step would press again), before the step keeps the last one.
inline constexpr int kMaxActiveSetSolves = 10;
// A contact's friction |F_t| counts as above its Coulomb disk mu F_n past
// this relative margin (round-off of the box program's bounds).
inline constexpr double kFrictionDiskTolerance = 1e-9;
// Solves of a step's disk correction (SetContactFrictionDisk): the first
// and its corrections, each for contacts its own active set made new.
inline constexpr int kMaxFrictionDiskPasses = 4;

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Rows of the velocity of the point p (offset r from the COM) of a body:
// v_P = [I, -[r]x] u.
inline Eigen::Matrix<double, 3, 6> PointJacobian(const Eigen::Vector3d& r) {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>().setIdentity();
  j.rightCols<3>() = -Skew(r);
  return j;
}

inline Eigen::Vector3d ToEigen(const dReal* v) { return {v[0], v[1], v[2]}; }

inline Eigen::Matrix3d RotationOf(dBodyID b) {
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
  // d(parameters)/d(column) per tangent column (EnableTangents).
  std::vector<FieldElementParameters> parameter_tangent;
  // Maxwell branch (SetFieldElementMaxwellBranch; empty: none) and its
  // dashpot state s.
  MaxwellBranch branch;
  Vector6d branch_state = Vector6d::Zero();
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
  // Grip slip (SetBallJointSlipForce): > 0 makes the joint's rows bounded
  // rows of the banded solve (the ODE joint disabled), |F| <= slip_force per
  // world axis; slid: this step reached the bound somewhere.
  double slip_force = 0.0;  // N, 0: an ordinary (ODE) joint
  double slip_damping = 0.0;  // N*s/m per world axis, in parallel
  bool slid = false;
  int slip_steps = 0;
  dJointFeedback grip_feedback{};  // this step's, from the banded solve
  bool grip() const { return slip_force > 0.0; }
  Eigen::Vector3d explicit_torque = Eigen::Vector3d::Zero();  // on a, this step
};

// One contact's rows for this step.
struct ContactPlan {
  double f_el = 0.0, impedance = 0.0;
  double mu = 0.0;       // friction coefficient at the slip speed now
  double viscous = 0.0;  // c = mu_s F_n / v_s (N per m/s)
  // The banded step's t2 row: c while sticking, mu F_n / |v_t| sliding
  // (with SetContactFrictionDisk; c always without).
  double viscous_across = 0.0;
  Eigen::Vector3d v_t_W = Eigen::Vector3d::Zero();  // slip velocity now (m/s)
  // Banded step: the normal row (soft, in the banded matrix) on or off; the
  // friction as two bounded rows along t1 (the slip direction at the start
  // of the step) and t2 = n x t1.
  bool active = true;
  Eigen::Vector3d t1_W = Eigen::Vector3d::Zero(), t2_W = Eigen::Vector3d::Zero();
  int friction_row = -1;  // first of its two hard rows, -1 when none
  // Bounds of the two rows: B sqrt(1 - u2^2) and B sqrt(1 - u1^2), B = mu
  // F_n, u the last step's friction force over B along t1, t2: a corner on
  // the disk |F_t| <= B when that force was on it (a sliding contact keeps
  // mu F_n along its slip and none across it), outside it, by up to
  // sqrt(2), when that force was inside; with SetContactFrictionDisk a
  // solve that leaves the disk is repeated with B |F_t1| / |F_t| and
  // B |F_t2| / |F_t|, the corner on the disk along its force
  // (CornerFrictionBoxesOnTheDisk, docs/integration.md).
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

}  // namespace multibody_internal

using namespace multibody_internal;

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
  // Hard rows [first_friction_row, first_contact_row) are vise friction,
  // of these joints; from first_contact_row on, contact friction.
  int first_friction_row = 0, first_contact_row = 0;
  bool fold_contact_friction = false;  // SetFoldContactFriction
  bool contact_friction_disk = false;  // SetContactFrictionDisk
  std::vector<int> friction_joint;
  std::vector<Eigen::Vector3d> contact_force_on_a;
  // Last step's friction force on a per contact (matched by bodies and tag).
  struct PreviousFriction {
    int body_a, body_b, tag;
    Eigen::Vector3d f_t_W;
  };
  std::vector<PreviousFriction> previous_friction;
  // Parameter tangents (multibody_world_tangent.cc): per body 6 x columns
  // [dp; dtheta] and [dv; dw], and the prescribed dv of kinematic bodies.
  int tangent_columns = 0;
  std::vector<Eigen::MatrixXd> pose_tangent, velocity_tangent, kinematic_velocity_tangent;
  std::vector<Eigen::MatrixXd> ball_reaction_tangent;  // per ball joint, 3 x columns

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
  // Contacts whose friction in `sol` lies outside the disk |F_t| <= mu F_n
  // get the box whose corner is on the disk along that force; true if any.
  bool CornerFrictionBoxesOnTheDisk(const ImplicitStepSolution& sol);
  // Tangents: storage for every body; one step's propagation with the
  // step's final solution (before dWorldStep moves the bodies).
  void ResizeTangents();
  bool PropagateTangents(double h, const ImplicitStepSolution& sol, std::string* message);
  void EnableElementJoints(bool enable);

  ElementPose PoseOf(const Element& e) const;
  bool HasMaxwellBranches() const;
  bool HasGrips() const;
  // After a step: grips that slid re-anchored where their horn now is.
  void ReanchorSlidGrips();
  // After a step of length h: every branch's state from the new poses.
  void AdvanceMaxwellBranches(double h);
  FieldElementState ElementState(const Element& e) const;
};

}  // namespace tessera
