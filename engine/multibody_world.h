#pragma once
// A rigid multibody world on ODE carrying tissue segments, field elements,
// joints and penalty contacts, all integrated *linearly implicitly*
// (docs/integration.md): by default the soft rows are solved by a banded
// step (multibody_world_banded_step.cc) and ODE's dWorldStep integrates their
// forces with the rigid joints.
//
// Why implicit: ODE integrates applied forces explicitly (symplectic Euler),
// which for these elements is stable only for h < 2m/c, about 5e-12 s at true
// segment mass (shared design study). Every stiff force here is therefore an
// ODE constraint row whose constraint force mixing (CFM) and right-hand side
// turn it into the linearised backward-Euler force law
//     lambda_{n+1} = f(x_n) - (h K_t + C) J v_{n+1},
// with K_t the tangent stiffness and C the damping along the row.
//
// Two ways to solve the same rows (StepMethod): by default the soft rows
// (field elements, penalty contacts) are solved by Tessera's banded
// ImplicitForceSolver and applied to the ODE bodies as forces, and ODE's
// dWorldStep integrates with the rigid joints only; or every row goes to
// dWorldStep (kOdeRows). The rows below are described as ODE rows; the banded
// path uses the same laws (with the full 6x6 h K_t + C instead of its
// eigenvectors, and friction bounds that follow the slip; docs/integration.md).
//
// Rows used:
//  - Field element translations: three double-ball (DBall) rows along the
//    eigenvectors e_i of h K_t + C (3x3, recomputed each step), all through
//    the midpoint of the element's two markers, so action and reaction are
//    collinear; CFM = 1/mu_i, target rate f_i / mu_i.
//  - Field element rotations: one user-mode angular motor with the three axes
//    of the marker frame Ej; CFM = 1/((h + DR) T_i), target rate tau_i CFM.
//  - Penalty contacts: one ODE contact joint per ContactIncident, normal row
//    with CFM = 1/(h k_t + B) and target separation rate F_n CFM (unilateral),
//    two friction rows regularised as a viscous law of slope mu_s F_n / v_s,
//    bounded by mu F_n (ODE's friction pyramid coupled to the normal force).
//  - Ball joints (vises, horn springs): ODE ball joints; compliant ones map
//    stiffness k and damping c to ERP = h k/(h k + c), CFM = 1/(h k + c);
//    joint friction bounds the relative rotation's torque per world axis by
//    mu |R| arm (|R| the joint's reaction of the previous step). A sticking
//    axis is a rigid unbounded motor row; a sliding one carries the constant
//    torque -sign(w) mu |R| arm, applied explicitly (a constant-magnitude
//    torque is not stiff). Step solves again with the axes switched where the
//    solution contradicts their state (a sticking torque beyond the bound, or
//    a sliding axis that reversed), so the result is the bounded LCP's
//    without its pivots; after a few solves it falls back to ODE's bounded
//    rows.
//  - A prismatic joint (slider) for the tester's actuator.
//
// Frames and units: world frame W, SI. Body frames B have their origin at the
// centre of mass (ODE's convention) and are aligned with W when built.
// Only multibody_world*.cc, multibody_world_impl.h (internal) and
// ode_world.cc include ODE.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "engine/field_element.h"
#include "engine/maxwell_branch.h"
#include "engine/penalty_contact.h"

namespace tessera {

struct RigidBodyProperties {
  double mass = 0.0;                                           // kg, > 0
  Eigen::Vector3d p_WoBo_W = Eigen::Vector3d::Zero();          // COM, m
  Eigen::Matrix3d inertia_W = Eigen::Matrix3d::Identity();     // about COM, kg*m^2
};

struct BodyState {
  Eigen::Vector3d p_WoBo_W = Eigen::Vector3d::Zero();          // m
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_WBo_W = Eigen::Vector3d::Zero();           // m/s
  Eigen::Vector3d w_WB_W = Eigen::Vector3d::Zero();            // rad/s
};

// One aggregated penalty contact for the next step. Body `a` is pushed along
// +normal_W (from b into a), body `b` (or the world, -1) the other way.
struct ContactIncident {
  int body_a = -1;
  int body_b = -1;
  Eigen::Vector3d p_WoC_W = Eigen::Vector3d::Zero();  // m, point of action
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();
  double depth = 0.0;                                 // m, >= 0
  int tag = 0;                                        // caller's label
};

struct ContactResult {
  ContactIncident incident;
  Eigen::Vector3d f_on_a_W = Eigen::Vector3d::Zero();  // N, total force on a
  double normal_force = 0.0;                           // N, f_on_a . normal
};

struct FieldElementState {
  Vector6d q = Vector6d::Zero();       // [m, rad] Ei relative to Ej, in Ej
  Vector6d qdot = Vector6d::Zero();    // [m/s, rad/s]
  FieldElementEvaluation evaluation;  // the element's own law (Eq. 1-3)
  // Its Maxwell branch's force f_b = k (q - s), in Ej (sign of
  // evaluation.elastic: I receives -f_b); zero without a branch.
  Vector6d maxwell_force = Vector6d::Zero();
};

struct StepStatus {
  bool ok = true;
  std::string message;
};

// How a step is solved. Both integrate the same linearly implicit law.
enum class StepMethod {
  // Tessera's banded solve of the soft rows (ImplicitForceSolver), whose
  // forces are then applied to the ODE bodies; dWorldStep integrates them
  // with the rigid joints (vises, slider, sticking vise friction), whose
  // reactions come from ODE's joint feedback. Contact friction: two rows
  // per contact (first axis along the slip), solved exactly with the vise
  // friction, bounded by a box with its corner on the Coulomb disk along
  // the last force (outside the disk, by up to sqrt(2), where that force
  // was inside it); with SetContactFrictionDisk, the row across a sliding
  // contact's slip a damper mu F_n / |v_t| (the disk linearised) and the
  // step solved again onto the disk where a solve leaves it
  // (docs/integration.md). Default.
  kBandedImplicit,
  // Every row inside ODE's dense dWorldStep (the first implementation;
  // kept as a reference). Contact friction is ODE's friction pyramid.
  kOdeRows,
};

// Counters since the world was built.
struct StepStatistics {
  long steps = 0;
  // Linear solves: the active-set passes of kBandedImplicit, or the
  // dWorldStep calls of kOdeRows (its friction re-solves included).
  long solves = 0;
  long unconverged_active_sets = 0;  // steps that kept the last iterate
  // Largest |v_ODE - v_predicted| (m/s) and |w_ODE - w_predicted| (rad/s)
  // of a body after dWorldStep: how far ODE's integration of the banded
  // step's forces strays from the banded solve's own velocities (round-off).
  double max_velocity_mismatch = 0.0;
  double max_angular_velocity_mismatch = 0.0;
  // kBandedImplicit: the largest |F_t| / (mu F_n) of a contact's friction
  // rows over the steps (F_n the elastic force at the step's start, which
  // bounds them), and the steps where it exceeded 1 + 1e-9 (the box's
  // corner outside the disk, docs/integration.md, Known limits; with
  // SetContactFrictionDisk an invariant: 0 unless a step's correction
  // passes ran out, kMaxFrictionDiskPasses). 0 without contact friction.
  double max_contact_friction_ratio = 0.0;
  long contact_friction_above_disk_steps = 0;
  // kBandedImplicit: steps solved again because a contact's friction left
  // the disk |F_t| <= mu F_n, with that contact's box corner on the disk
  // along the force asked for (docs/integration.md: the box's corner lies
  // on the disk only along the last step's force).
  long contact_friction_disk_resolves = 0;
};

class MultibodyWorld {
 public:
  MultibodyWorld();
  ~MultibodyWorld();
  MultibodyWorld(const MultibodyWorld&) = delete;
  MultibodyWorld& operator=(const MultibodyWorld&) = delete;

  // Bodies. Returns the body index.
  int AddBody(const RigidBodyProperties& properties);
  // A body moved only by SetKinematicVelocity (infinite mass).
  int AddKinematicBody(const Eigen::Vector3d& p_WoBo_W);
  void SetKinematic(int body, bool kinematic);
  void SetKinematicVelocity(int body, const Eigen::Vector3d& v_WBo_W);
  // An external force at the body's COM for every following step (N, W).
  void SetAppliedForce(int body, const Eigen::Vector3d& f_W);
  int num_bodies() const;
  BodyState GetBodyState(int body) const;
  void SetBodyState(int body, const BodyState& state);
  double mass(int body) const;
  // p_WoP_W of a point given in the body's frame B.
  Eigen::Vector3d PointInWorld(int body, const Eigen::Vector3d& p_BoP_B) const;
  Eigen::Vector3d PointVelocity(int body, const Eigen::Vector3d& p_WoP_W) const;
  Eigen::Matrix3d Rotation(int body) const;

  // Field element between bodies i and j, with marker frame E at p_WoEo_W,
  // orientation R_WE (columns: theta, r, z), fixed in both bodies as they are
  // now. Returns the element index.
  int AddFieldElement(int body_i, int body_j, const Eigen::Vector3d& p_WoEo_W,
                      const Eigen::Matrix3d& R_WE,
                      const FieldElementParameters& parameters);
  void SetFieldElementParameters(int element, const FieldElementParameters& p);
  int num_field_elements() const;
  FieldElementState GetFieldElementState(int element) const;
  // Sum over elements of the elastic energy U (J), Maxwell branches'
  // stored energy included.
  double FieldElementEnergy() const;
  // A Maxwell branch in parallel with the element's law (engine/
  // maxwell_branch.h; an unmodelled effect, docs/effects.md), starting
  // relaxed: its dashpot at the element's deformation now. Each step
  // carries it linearly implicitly (over a step, a spring of stiffness
  // k / (1 + h / tau) in the element's rows) and then advances its state
  // from the bodies' new poses. An empty branch removes it. Needs
  // StepMethod::kBandedImplicit and no tangents (the branch's state has no
  // parameter tangent): throws std::invalid_argument otherwise, or for an
  // invalid branch.
  void SetFieldElementMaxwellBranch(int element, const MaxwellBranch& branch);

  // Ball joint between body a and body b (-1: world) at p_WoJ_W. Returns the
  // joint index. Joint feedback is always on.
  int AddBallJoint(int body_a, int body_b, const Eigen::Vector3d& p_WoJ_W);
  // stiffness (N/m) and damping (N*s/m), both >= 0 (else
  // std::invalid_argument); stiffness = 0 means rigid (the default), the
  // damping then unused.
  void SetBallJointCompliance(int joint, double stiffness, double damping);
  // Moves the joint's anchors to body a's anchor point as it is now (the
  // joint then carries no error), keeping the compliance.
  void ReanchorBallJoint(int joint);
  // Friction in the joint: torque bounded by mu |R| arm, mu = mu_static
  // below transition_velocity (rad/s of relative rotation), mu_dynamic above;
  // arm in m. @throws std::invalid_argument unless the coefficients and the
  // arm are >= 0 and transition_velocity > 0.
  void SetBallJointFriction(int joint, double mu_static, double mu_dynamic,
                            double arm, double transition_velocity);
  // Grip slip (an unmodelled effect, docs/effects.md): the joint's three
  // translational rows become bounded, |F_k| <= slip_force (N) on each world
  // axis k, with a damper slip_damping (N*s/m, >= 0) per axis in parallel,
  // so a horn pulled harder than that slides in the vise, carrying
  // slip_force + slip_damping * v_k; after a step in which any row reached
  // its bound the joint is re-anchored where the horn now is, so the slip
  // is never recovered. Below the bound the joint is as rigid as before (the
  // same rows, solved in the banded step instead of ODE's; the damper sees
  // no relative velocity). Without damping a load above the hold of both
  // horns pulls the specimen out of the vises (the force-controlled block
  // runs away). Needs StepMethod::kBandedImplicit and no tangents;
  // slip_force > 0 (infinity: a grip that never slips). Throws
  // std::invalid_argument otherwise.
  void SetBallJointSlipForce(int joint, double slip_force, double slip_damping = 0.0);
  // Steps since the grip was set in which it slid (0 for other joints).
  int BallJointSlipSteps(int joint) const;
  // Force and torque on body a from the joint in the last step (N, N*m, W).
  Eigen::Vector3d BallJointForceOnA(int joint) const;
  Eigen::Vector3d BallJointTorqueOnA(int joint) const;
  Eigen::Vector3d BallJointAnchorOnA(int joint) const;  // p_WoJ_W on body a

  // Prismatic joint of `body` to the world along axis_W. Returns joint index.
  int AddPrismaticJoint(int body, const Eigen::Vector3d& axis_W);
  Eigen::Vector3d PrismaticForceOnBody(int joint) const;

  // @throws std::invalid_argument for a law out of range (exponent > 1;
  // stiffness, damping and the coefficients >= 0; dmax > 0;
  // 0 < stiction_velocity < friction_velocity).
  void SetContactLaw(const PenaltyContactLaw& law);
  const PenaltyContactLaw& contact_law() const;
  // Contacts for the next step only.
  void SetContacts(std::vector<ContactIncident> contacts);
  // Results of the last step's contacts.
  const std::vector<ContactResult>& contact_results() const;

  void SetStepMethod(StepMethod method);
  StepMethod step_method() const;
  // kBandedImplicit: whether the contact friction rows are folded into the
  // banded matrix while they stick and applied as known forces while they
  // slide (HardRow::fold, ImplicitForceSolver::Solve), rather than solved
  // as hard rows. The same bounded program and answer to rounding (the
  // v-block sines differ by at most 4e-8 mm); folded is cheaper (one
  // factorisation per active-set pass instead of two triangular solves per
  // row and their dense Schur matrix; its cost grows with the rows as a
  // band, the hard rows' as their cube: a grid of pieces under an indenter
  // needs it). Default false: the shipped fits' results were made with hard
  // rows, and a change of 4e-8 mm takes those ill-conditioned fits down
  // other paths (docs/benchmarks.md, "Session 21").
  void SetFoldContactFriction(bool on);
  bool fold_contact_friction() const;
  // kBandedImplicit: the contact friction kept within the Coulomb disk
  // |F_t| <= mu F_n in every step (docs/integration.md, "Disk
  // correction"): a step whose solve leaves the disk at a contact is solved
  // again with that contact's box corner on the disk along the force asked
  // for, and the row across a sliding contact's slip is the disk's sliding
  // force linearised, a damper mu F_n / |v_t|. Default false: without it a
  // step can carry up to sqrt(2) mu F_n where the last step's force was
  // inside the disk; with it a model's curves are sensitive to its inputs'
  // detail where contacts sit on the disk (a truth's analytic sine against
  // its own 100 Hz recording: 1.5 um apart where they are 8 nm apart
  // without it; docs/benchmarks.md, "Session 34"), so the shipped results
  // keep the box. No tangents with it (throws where they are enabled; the
  // corrected bounds follow the first solve's force, whose derivative the
  // tangent step does not carry).
  void SetContactFrictionDisk(bool on);
  bool contact_friction_disk() const;
  const StepStatistics& statistics() const;

  // Forward sensitivities ("tangents", docs/integration.md): from now on
  // every step also advances d(pose)/d(parameter) and d(velocity)/
  // d(parameter) of every body for `columns` parameters, the tangent of the
  // step with its contact and friction states held (multibody_world_
  // tangent.cc lists what is linearised). They start at zero: call after
  // setting the initial state, which must not depend on the parameters.
  // Each column's parameter enters through field-element parameter rates
  // and kinematic-velocity rates. Needs StepMethod::kBandedImplicit and no
  // Maxwell branch or grip slip (throws std::invalid_argument otherwise, or
  // for columns < 0); 0 switches them off.
  void EnableTangents(int columns);
  int num_tangent_columns() const;
  // d(parameters)/d(column's parameter) of an element, each field in its SI
  // unit per unit of the column's parameter (zero unless set).
  void SetFieldElementParameterTangent(int element, int column, const FieldElementParameters& dp);
  // d(v_WBo_W)/d(column's parameter) of a kinematic body for the following
  // steps (3 x columns, zero unless set).
  void SetKinematicVelocityTangent(int body, const Eigen::MatrixXd& dv_W);
  // [d p_WoBo_W; d theta_WB_W] (6 x columns, m and rad per unit of each
  // column's parameter): theta the small rotation in W, R_WB ->
  // exp([d theta]x) R_WB.
  Eigen::MatrixXd BodyPoseTangent(int body) const;

  // One linearly implicit step of h seconds (h > 0, else
  // std::invalid_argument). A non-finite state, an ODE error or a failed
  // banded solve is reported in the status (the world is then unusable).
  StepStatus Step(double h);
  double time() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
