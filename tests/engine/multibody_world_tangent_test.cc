// MultibodyWorld's parameter tangents (engine/multibody_world_tangent.cc)
// against central differences of whole simulations, on a chain held at both
// ends like the meniscus in its vises, that exercises every term the
// tangent carries: field elements that stretch, shear and turn, ball joints
// with friction to a kinematic vise that moves by a parameter (iDisp's
// role), a penalty contact with friction on a point off the body's centre
// of mass, and damping.
#include "engine/multibody_world.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/units.h"

namespace tessera {
namespace {

using units::MmToM;

constexpr double kSegmentMass = 1e-5;      // kg
constexpr double kSegmentInertia = 1e-11;  // kg*m^2
constexpr double kSpacing = 2e-3;          // m between centres
constexpr int kBodies = 5;                 // bodies 0 and 4 held by the vise
constexpr double kH = 0.01;                // s, the v-block rig's step
constexpr int kMoveSteps = 50;             // the vise moves by -shift along z over these
constexpr int kSteps = 150;
// Contact: body 2's point 0.5 mm below its centre on the plane z = 0.
// "tip" below is body 3.
const Eigen::Vector3d kContactOffset_B(0, 0, -0.5e-3);

// The chain's parameters (SI): the thesis's default stiffnesses, a 1 um toe
// (the elements pass through it), damping that still acts after 1.5 s.
struct TetherParameters {
  FieldElementParameters element;
  double shift = 1e-4;  // m, the vise's move along -z
};

TetherParameters Nominal() {
  TetherParameters p;
  p.element.toe_half_length = 1e-6;  // m
  p.element.damping_ratio = 0.2;     // s
  return p;
}

// Runs the chain. With `columns` > 0, tangents: column c < 11 along
// FieldElementParameters field c, column 11 along the vise's shift.
struct TetherRun {
  bool ok = true;
  std::string message;
  Eigen::Vector3d p_tip, p_contact_body;
  Eigen::MatrixXd tangent_tip, tangent_contact_body;  // 6 x columns
};

TetherRun RunTether(const TetherParameters& p, bool tangents) {
  TetherRun out;
  MultibodyWorld world;
  world.SetContactLaw(PenaltyContactLaw{});
  std::vector<int> bodies;
  for (int k = 0; k < kBodies; ++k) {
    RigidBodyProperties b;
    b.mass = kSegmentMass;
    // Body 2's contact point starts 1 um into the plane.
    b.p_WoBo_W = Eigen::Vector3d((k + 1) * kSpacing, 0, k == 2 ? 0.499e-3 : 0.5e-3);
    b.inertia_W = kSegmentInertia * Eigen::Matrix3d::Identity();
    bodies.push_back(world.AddBody(b));
  }
  for (int k = 1; k < kBodies; ++k)
    world.AddFieldElement(bodies[k - 1], bodies[k],
                          Eigen::Vector3d((k + 0.5) * kSpacing, 0, 0.5e-3),
                          Eigen::Matrix3d::Identity(), p.element);
  const int vise = world.AddKinematicBody(Eigen::Vector3d(3 * kSpacing, 0, 0.5e-3));
  for (int end : {0, kBodies - 1}) {
    const int j = world.AddBallJoint(bodies[end], vise, world.GetBodyState(bodies[end]).p_WoBo_W);
    world.SetBallJointFriction(j, 0.3, 0.1, 1e-3, 0.01);  // the rig's vise friction
  }
  // Press body 2 into the plane (bending the chain). No sideways load: with
  // one, the contact and the vises switch between sticking and sliding
  // within the differences' step, and the differences of whole runs stop
  // being derivatives (their sign flips between steps of 1e-4 and 1e-5).
  world.SetAppliedForce(bodies[2], Eigen::Vector3d(0.0, 0.0, -0.5));
  constexpr int kColumns = FieldElementParameters::kCount + 1;
  if (tangents) {
    world.EnableTangents(kColumns);
    for (int e = 0; e < world.num_field_elements(); ++e)
      for (int c = 0; c < FieldElementParameters::kCount; ++c) {
        std::array<double, FieldElementParameters::kCount> unit{};
        unit[c] = 1.0;
        world.SetFieldElementParameterTangent(e, c, FieldElementParameters::FromArray(unit));
      }
  }
  for (int step = 0; step < kSteps; ++step) {
    const bool moving = step < kMoveSteps;
    world.SetKinematicVelocity(
        vise, Eigen::Vector3d(0, 0, moving ? -p.shift / (kMoveSteps * kH) : 0.0));
    if (tangents) {
      Eigen::MatrixXd dv = Eigen::MatrixXd::Zero(3, kColumns);
      if (moving) dv(2, kColumns - 1) = -1.0 / (kMoveSteps * kH);
      world.SetKinematicVelocityTangent(vise, dv);
    }
    ContactIncident c;
    c.body_a = bodies[2];
    c.p_WoC_W = world.PointInWorld(bodies[2], kContactOffset_B);
    c.normal_W = Eigen::Vector3d::UnitZ();
    c.depth = std::max(0.0, -c.p_WoC_W.z());
    world.SetContacts({c});
    const StepStatus st = world.Step(kH);
    if (!st.ok) {
      out.ok = false;
      out.message = st.message;
      return out;
    }
  }
  out.p_tip = world.GetBodyState(bodies[3]).p_WoBo_W;
  out.p_contact_body = world.GetBodyState(bodies[2]).p_WoBo_W;
  if (tangents) {
    out.tangent_tip = world.BodyPoseTangent(bodies[3]);
    out.tangent_contact_body = world.BodyPoseTangent(bodies[2]);
  }
  return out;
}

TetherParameters Perturbed(const TetherParameters& p, int column, double delta) {
  TetherParameters q = p;
  if (column < FieldElementParameters::kCount) {
    std::array<double, FieldElementParameters::kCount> a = q.element.ToArray();
    a[column] += delta;
    q.element = FieldElementParameters::FromArray(a);
  } else {
    q.shift += delta;
  }
  return q;
}

double ParameterValue(const TetherParameters& p, int column) {
  return column < FieldElementParameters::kCount ? p.element.ToArray()[column] : p.shift;
}

TEST(MultibodyWorldTangentTest, PoseTangentsMatchCentralDifferencesOfWholeRuns) {
  const TetherParameters p = Nominal();
  const TetherRun base = RunTether(p, /*tangents=*/true);
  ASSERT_TRUE(base.ok) << base.message;
  // The contact holds (body 2 pressed into the plane).
  ASSERT_LT(base.p_contact_body.z(), 0.5e-3);
  // Central differences with a step of 1e-4 of each value: truncation
  // ~ (1e-4)^2 relative, round-off ~ 1e-16 * 1 mm / 1e-4 ~ 1e-12 mm.
  constexpr double kRelativeStep = 1e-4;
  // The tangent holds the contact and friction states and leaves out the
  // second-order terms its file lists; measured here, its largest error is
  // 4 % of the column's scale (x_l, whose elements cross the toe), 1-3 % on
  // the others.
  constexpr double kTangentTolerance = 5e-2;  // relative to the column's largest entry
  std::vector<int> felt;  // columns whose response is above the floor
  for (int c = 0; c < FieldElementParameters::kCount + 1; ++c) {
    const double value = ParameterValue(p, c);
    const double delta = kRelativeStep * value;
    const TetherRun plus = RunTether(Perturbed(p, c, delta), false);
    const TetherRun minus = RunTether(Perturbed(p, c, -delta), false);
    ASSERT_TRUE(plus.ok && minus.ok);
    const Eigen::Vector3d fd_tip = (plus.p_tip - minus.p_tip) / (2 * delta);
    const Eigen::Vector3d fd_contact = (plus.p_contact_body - minus.p_contact_body) / (2 * delta);
    // Scale: the response to a 1 % change of the parameter, against a
    // floor of 1 nm per 1 % (columns the chain hardly feels).
    const double response = std::max(fd_tip.cwiseAbs().maxCoeff(), fd_contact.cwiseAbs().maxCoeff());
    const double floor = 1e-9 / (0.01 * value);
    const double scale = std::max(response, floor);
    if (response > floor) felt.push_back(c);
    const Eigen::Vector3d t_tip = base.tangent_tip.col(c).head<3>();
    const Eigen::Vector3d t_contact = base.tangent_contact_body.col(c).head<3>();
    EXPECT_LT((t_tip - fd_tip).cwiseAbs().maxCoeff(), kTangentTolerance * scale)
        << "column " << c << ": tangent "
        << t_tip.transpose() << " vs differences " << fd_tip.transpose();
    EXPECT_LT((t_contact - fd_contact).cwiseAbs().maxCoeff(), kTangentTolerance * scale)
        << "column " << c << ": tangent " << t_contact.transpose() << " vs differences "
        << fd_contact.transpose();
  }
  // The columns compared as slopes, not within the floor's allowance: all
  // but T_theta and T_z (ToArray indices 6 and 8; measured 0.01 and 0.06 x
  // the floor, the others 2-640 x). The chain is pressed along z, so its
  // elements bend about y (T_r, felt) and are not twisted about x (T_theta)
  // or bent in the x-y plane (T_z); a sideways load or twist would make
  // the vises and the contact switch between sticking and sliding (above).
  // The three rotational stiffnesses take one path per ToArray index
  // through the world's tangents; T_z is compared as a slope on a shipped
  // specimen's rig (VBlockRigTangentTest).
  EXPECT_EQ(felt, (std::vector<int>{0, 1, 2, 3, 4, 5, 7, 9, 10, 11}));
}

// One segment on a field element to a fixed anchor, pulled along the
// element's theta axis by a force cycling 0 -> 1 N -> 0: the stretch stays
// inside the toe (x_l = 20 um: f = K_theta x^2 / (4 x_l) below 2 x_l, so
// 1 N stretches it by sqrt(4 x_l f / K_theta) = 13 um < 40 um) while it
// moves, so the damping's impedance h K_t + C, whose K_t(0, 0) = K_theta
// g'(x) follows x, changes with every parameter that moves x. The tangent
// carries that term (d(h K_t) y = h K_theta g''(x) dx y); without it the
// K_theta, x_l and DR columns were off by 1.0-1.4 % of their scale here.
TEST(MultibodyWorldTangentTest, AnElementMovingInItsToeHasConsistentTangents) {
  constexpr double kPullH = 0.01;  // s
  constexpr int kPullSteps = 100;  // one cycle of the force, 1 s
  auto run = [&](const FieldElementParameters& e, bool tangents, Eigen::Vector3d* p,
                 Eigen::MatrixXd* tangent) {
    MultibodyWorld world;
    RigidBodyProperties b;
    b.mass = kSegmentMass;
    b.inertia_W = kSegmentInertia * Eigen::Matrix3d::Identity();
    b.p_WoBo_W = Eigen::Vector3d(kSpacing, 0, 0);
    const int anchor = world.AddKinematicBody(Eigen::Vector3d::Zero());
    const int body = world.AddBody(b);
    world.AddFieldElement(anchor, body, Eigen::Vector3d(0.5 * kSpacing, 0, 0), Eigen::Matrix3d::Identity(), e);
    if (tangents) {
      world.EnableTangents(FieldElementParameters::kCount);
      for (int c = 0; c < FieldElementParameters::kCount; ++c) {
        std::array<double, FieldElementParameters::kCount> unit{};
        unit[c] = 1.0;
        world.SetFieldElementParameterTangent(0, c, FieldElementParameters::FromArray(unit));
      }
    }
    for (int step = 0; step < kPullSteps; ++step) {
      const double t = step * kPullH;
      world.SetAppliedForce(body, Eigen::Vector3d(0.5 - 0.5 * std::cos(2.0 * units::kPi * t), 0, 0));
      if (!world.Step(kPullH).ok) return false;
    }
    *p = world.GetBodyState(body).p_WoBo_W;
    if (tangents) *tangent = world.BodyPoseTangent(body);
    return true;
  };
  FieldElementParameters e;
  e.toe_half_length = 20e-6;  // m
  e.damping_ratio = 0.05;     // s
  Eigen::Vector3d p;
  Eigen::MatrixXd tangent;
  ASSERT_TRUE(run(e, true, &p, &tangent));
  ASSERT_GT(p.x() - kSpacing, 1e-6);                 // stretched,
  ASSERT_LT(p.x() - kSpacing, 2.0 * e.toe_half_length);  // inside the toe
  constexpr double kRelativeStep = 1e-4;    // central differences: truncation ~1e-8
  // Of the column's largest entry: measured 6e-7-6e-6 (the step's first-order
  // terms the tangent holds exactly); without the toe term 1.0-1.4 %.
  constexpr double kTolerance = 1e-3;
  for (int c : {0, 9, 10}) {  // K_theta, x_l, DR: the columns that move x
    std::array<double, FieldElementParameters::kCount> a = e.ToArray();
    const double delta = kRelativeStep * a[c];
    a[c] += delta;
    Eigen::Vector3d plus, minus;
    Eigen::MatrixXd unused;
    ASSERT_TRUE(run(FieldElementParameters::FromArray(a), false, &plus, &unused));
    a[c] -= 2.0 * delta;
    ASSERT_TRUE(run(FieldElementParameters::FromArray(a), false, &minus, &unused));
    const Eigen::Vector3d fd = (plus - minus) / (2.0 * delta);
    const Eigen::Vector3d t = tangent.col(c).head<3>();
    EXPECT_LT((t - fd).cwiseAbs().maxCoeff(), kTolerance * fd.cwiseAbs().maxCoeff())
        << "column " << c << ": tangent " << t.transpose() << " vs differences " << fd.transpose();
  }
}

TEST(MultibodyWorldTangentTest, TangentsNeedTheBandedStepAndStartAtZero) {
  MultibodyWorld world;
  world.SetStepMethod(StepMethod::kOdeRows);
  EXPECT_THROW(world.EnableTangents(2), std::invalid_argument);
  world.SetStepMethod(StepMethod::kBandedImplicit);
  const int b = world.AddBody({1e-5, Eigen::Vector3d::Zero(), 1e-11 * Eigen::Matrix3d::Identity()});
  world.EnableTangents(2);
  EXPECT_EQ(world.num_tangent_columns(), 2);
  EXPECT_EQ(world.BodyPoseTangent(b).norm(), 0.0);
  EXPECT_THROW(world.SetStepMethod(StepMethod::kOdeRows), std::invalid_argument);
  EXPECT_THROW(world.SetKinematicVelocityTangent(b, Eigen::MatrixXd::Zero(3, 3)),
               std::invalid_argument);
  // A free body under a parameter-free force: its tangent stays zero.
  world.SetAppliedForce(b, Eigen::Vector3d(0, 1e-6, 0));
  ASSERT_TRUE(world.Step(0.01).ok);
  EXPECT_EQ(world.BodyPoseTangent(b).norm(), 0.0);
}

}  // namespace
}  // namespace tessera
