// MultibodyWorld (engine/multibody_world.h) against closed forms and
// conservation laws: a field element pulled to its static equilibrium, a
// chain of rotational springs under a tip load, first-order convergence in
// the time step, action = -reaction (momentum), dissipation of the implicit
// rows, ball-joint feedback and a penalty contact's static penetration.
//
// Masses are the tissue's: 1e-5 kg and 1e-11 kg*m^2 per segment. With
// stiffnesses of 1e5..1e9 N/m, omega*h is 1e2..1e4 at h = 1e-3 s, far outside
// any explicit scheme's stability region: these tests pass only because the
// element, contact and joint rows are linearly implicit.
#include "engine/multibody_world.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "engine/units.h"

namespace tessera {
namespace {

using units::DegToRad;
using units::MmToM;

constexpr double kSegmentMass = 1e-5;       // kg
constexpr double kSegmentInertia = 1e-11;   // kg*m^2 (isotropic)

RigidBodyProperties SmallBody(const Eigen::Vector3d& p_WoBo_W, double mass = kSegmentMass) {
  RigidBodyProperties b;
  b.mass = mass;
  b.p_WoBo_W = p_WoBo_W;
  b.inertia_W = kSegmentInertia * Eigen::Matrix3d::Identity();
  return b;
}

// Only K_theta matters; the other stiffnesses are tiny but keep the element
// valid (IsValid accepts zeros and needs a PSD translational block; a
// diagonal block with entries >= 0 is PSD). Linear (x_l = 0), light damping.
FieldElementParameters OnlyKTheta(double k_theta) {
  FieldElementParameters p;
  p.k_theta = k_theta;        // N/m
  p.k_theta_r = 0.0;
  p.k_theta_z = 0.0;
  p.k_rz = 0.0;
  p.k_r = 1.0;                // N/m, tiny
  p.k_z = 1.0;                // N/m, tiny
  p.t_theta = 1e-6;           // N*m/rad, tiny
  p.t_r = 1e-6;
  p.t_z = 1e-6;
  p.toe_half_length = 0.0;    // linear
  p.damping_ratio = 1e-3;     // s
  return p;
}

// Steps n times, failing the test on a bad status.
::testing::AssertionResult StepN(MultibodyWorld& world, double h, int n) {
  for (int i = 0; i < n; ++i) {
    const StepStatus status = world.Step(h);
    if (!status.ok) {
      return ::testing::AssertionFailure() << "step " << i << " failed: " << status.message;
    }
  }
  return ::testing::AssertionSuccess();
}

// ---------------------------------------------------------------------------
// One element, one free body, constant pull.

struct PullCase {
  const char* name;
  double marker_fraction;  // element origin at this fraction of p0 (0: J's COM, 1: I's COM)
  double rotational_stiffness;  // N*m/rad, all three T
  double force;                 // N
  double h;                     // s
};

// The element's theta axis along (1, 1, 0)/sqrt2, r = (-1, 1, 0)/sqrt2,
// z = W z: the pull is not along a world axis. A kinematic body at rest at
// the origin (J), a free body (I) 1 mm away along theta, the element frame
// at marker_fraction of the way to it; I is pulled along theta by F. Steps
// to steady state (failing if a step fails) and checks the static solution.
// Builds that world; returns I's index.
int SetUpPullAlongTheta(MultibodyWorld& world, const PullCase& c, StepMethod method) {
  world.SetStepMethod(method);
  const Eigen::Vector3d theta = Eigen::Vector3d(1, 1, 0).normalized();
  Eigen::Matrix3d R_WE;
  R_WE.col(0) = theta;
  R_WE.col(1) = Eigen::Vector3d(-1, 1, 0).normalized();
  R_WE.col(2) = Eigen::Vector3d::UnitZ();
  const double L = MmToM(1.0);
  const int fixed = world.AddKinematicBody(Eigen::Vector3d::Zero());
  world.SetKinematicVelocity(fixed, Eigen::Vector3d::Zero());
  const Eigen::Vector3d p0 = L * theta;
  const int body = world.AddBody(SmallBody(p0));
  FieldElementParameters params = OnlyKTheta(408e3);  // N/m
  params.t_theta = params.t_r = params.t_z = c.rotational_stiffness;
  // I = the free body, J = the fixed one: q(0) is I's displacement along theta.
  world.AddFieldElement(body, fixed, c.marker_fraction * p0, R_WE, params);
  world.SetAppliedForce(body, c.force * theta);
  return body;
}

void CheckPullAlongTheta(const PullCase& c, StepMethod method = StepMethod::kBandedImplicit) {
  MultibodyWorld world;
  const int body = SetUpPullAlongTheta(world, c, method);
  const Eigen::Vector3d theta = Eigen::Vector3d(1, 1, 0).normalized();
  const Eigen::Vector3d p0 = MmToM(1.0) * theta;
  FieldElementParameters params = OnlyKTheta(408e3);  // N/m, as SetUpPullAlongTheta's
  const double F = c.force;
  // Closed form: K_theta x = F  ->  x = F / K_theta (1e-6 m for 0.408 N).
  const double expected = F / params.k_theta;
  // Massless limit of the linearly implicit step: (hK + C) v = F - K x_n,
  // so the error shrinks by DR/(h + DR) <= 1/2 per step (the mass adds
  // m/h <= 1e-2 N*s/m to hK + C >= 800 N*s/m); after 200 steps it is
  // < 2^-200. Left: the solver's round-off on positions of 1e-3 m.
  constexpr double kSteadyStateTolerance = 1e-12;  // m (1e-6 relative at 0.408 N)
  ASSERT_TRUE(StepN(world, c.h, 200));
  const Eigen::Vector3d displacement = world.GetBodyState(body).p_WoBo_W - p0;
  EXPECT_NEAR(displacement.dot(theta), expected, kSteadyStateTolerance);
  EXPECT_NEAR((displacement - displacement.dot(theta) * theta).norm(), 0.0,
              kSteadyStateTolerance);
  EXPECT_LT(world.GetBodyState(body).v_WBo_W.norm(), 1e-9);  // m/s, at rest
  // Equilibrium: the element's elastic force balances the pull, and its
  // state is q = (F/K, 0, ...).
  const FieldElementState s = world.GetFieldElementState(0);
  constexpr double kForceTolerance = kSteadyStateTolerance * 408e3;  // N, K times the above
  EXPECT_NEAR(s.evaluation.elastic(0), F, kForceTolerance);
  EXPECT_NEAR(s.q(0), expected, kSteadyStateTolerance);
  EXPECT_NEAR(s.evaluation.wrench_on_i(0), -F, kForceTolerance);
}

class MultibodyWorldPullTest : public ::testing::TestWithParam<PullCase> {};

TEST_P(MultibodyWorldPullTest, ElementPulledAlongThetaReachesFOverK) {
  CheckPullAlongTheta(GetParam());
}

// Configurations that are stable (see KnownLimitation... below for why the
// marker position and the rotational stiffness matter):
//  - the element frame at I's COM: the row through the markers' midpoint has
//    no lever about I's COM, whatever T;
//  - the frame half-way with T = 1e-3 N*m/rad (still 2600 times softer than
//    the thesis's): the rotation row's implicit damping (h + DR) T = 2e-6
//    N*m*s/rad outweighs I/h = 1e-8.
INSTANTIATE_TEST_SUITE_P(
    Configurations, MultibodyWorldPullTest,
    ::testing::Values(PullCase{"MarkerAtBodyTinyT_h1ms", 1.0, 1e-6, 0.408, 1e-3},
                      PullCase{"MarkerAtBodyTinyT_h10ms", 1.0, 1e-6, 0.408, 1e-2},
                      PullCase{"MarkerMidwaySoftT_h1ms", 0.5, 1e-3, 0.408, 1e-3},
                      PullCase{"MarkerMidwaySoftT_h10ms", 0.5, 1e-3, 0.408, 1e-2},
                      PullCase{"MarkerMidwayThesisT_h10ms", 0.5, 2.65, 0.408, 1e-2}),
    [](const ::testing::TestParamInfo<PullCase>& info) { return std::string(info.param.name); });

// BUG (both step methods): the geometric stiffness of a
// loaded element row is integrated explicitly. The three DBall rows act
// through the midpoint M of the markers Ei and Ej along directions fixed in
// Ej; when I turns by phi about z, Ei (L/2 = 0.5 mm from I's COM) moves
// sideways by phi L/2 and M by phi L/4, so the tension F in the theta row
// exerts a moment F (L/4) phi on I. That moment enters the step only through
// the row's explicit force f(x_n) at the anchors placed at step n; h K_t + C
// covers d f_el/dq only, not this term. With the element's own rotational
// stiffness tiny (T = 1e-6 N*m/rad, as in a "K_theta only" element) nothing
// implicit damps that rotation, so the step is symplectic Euler on
// I phi'' = -F (L/4) phi, stable only for h < 2 sqrt(I / (F L/4)):
//   omega = sqrt(0.408 N * 2.5e-4 m / 1e-11 kg*m^2) = 3194 rad/s,
//   h_max = 2 / omega = 6.3e-4 s  <  h = 1e-3 s.
// Observed: w_z is multiplied by about -7.5 per step (lambda + 1/lambda
// = 2 - (omega h)^2 gives -7.5 for omega h = 3.1), from 3e-14 rad/s at step
// 0 to 7.9e3 rad/s at step 24; step 25 fails with "ODE (2): target distance
// must be non-negative in dJointSetDBallDistance()". Consistently, 0.1 N
// passes and 0.2 N diverges at h = 1e-3 s (limit 16 I / (L h^2) = 0.16 N),
// and h = 1e-4 s or T >= 1e-4 N*m/rad pass at 0.408 N.
// (Measured for StepMethod::kOdeRows. The banded step, whose rows act
// through the same midpoint with the same start-of-step geometry, passes
// this case at h = 1 ms but diverges the same way at h = 10 ms: the body
// leaves at 450 m/s, which a rig's max_speed check reports as unstable.)
// The limitation, kept live: this test fails (and the case then joins the
// stable configurations above) when either method stops diverging here.
TEST(MultibodyWorldTest, KnownLimitationTinyRotationalStiffnessWithMidwayMarkersDiverges) {
  {
    // kOdeRows at h = 1 ms: fails at step 25 (within 30).
    MultibodyWorld world;
    SetUpPullAlongTheta(world, PullCase{"MarkerMidwayTinyT_h1ms", 0.5, 1e-6, 0.408, 1e-3}, StepMethod::kOdeRows);
    EXPECT_FALSE(StepN(world, 1e-3, 30));
  }
  {
    // The banded step at h = 10 ms: the body leaves at hundreds of m/s (a
    // rig's max_speed check, 10 m/s by default, calls it unstable), or a
    // step fails.
    MultibodyWorld world;
    const int body = SetUpPullAlongTheta(world, PullCase{"MarkerMidwayTinyT_h10ms", 0.5, 1e-6, 0.408, 1e-2},
                                         StepMethod::kBandedImplicit);
    bool failed = false;
    for (int i = 0; i < 200 && !failed; ++i) failed = !world.Step(1e-2).ok;
    EXPECT_TRUE(failed || world.GetBodyState(body).v_WBo_W.norm() > 10.0);
  }
  {
    // The same pull at h = 1 ms with the banded step passes (above).
    CheckPullAlongTheta(PullCase{"MarkerMidwayTinyT_h1ms", 0.5, 1e-6, 0.408, 1e-3});
  }
}

// ---------------------------------------------------------------------------
// A chain of rotational springs.

// N free bodies at x = k L (k = 1..N) and a kinematic body at x = 0; element
// k joins bodies k-1 (I) and k (J) at x_k = (k - 1/2) L, frame E = W (theta
// along the chain, towards J). Translations are stiff (1e9 N/m); the joints
// act as pins with rotational stiffness T about each axis.
struct Chain {
  static constexpr int kBodies = 4;
  static constexpr double kSpacing = 2e-3;       // m, L
  static constexpr double kTranslational = 1e9;  // N/m
  static constexpr double kRotational = 2.68;    // N*m/rad (thesis T_z)

  explicit Chain(MultibodyWorld& world, double damping_ratio) {
    bodies.push_back(world.AddKinematicBody(Eigen::Vector3d::Zero()));
    world.SetKinematicVelocity(bodies[0], Eigen::Vector3d::Zero());
    FieldElementParameters p;
    p.k_theta = p.k_r = p.k_z = kTranslational;
    p.k_theta_r = p.k_theta_z = p.k_rz = 0.0;
    p.t_theta = p.t_r = p.t_z = kRotational;
    p.toe_half_length = 0.0;
    p.damping_ratio = damping_ratio;
    for (int k = 1; k <= kBodies; ++k) {
      bodies.push_back(world.AddBody(SmallBody(Eigen::Vector3d(k * kSpacing, 0, 0))));
      world.AddFieldElement(bodies[k - 1], bodies[k],
                            Eigen::Vector3d((k - 0.5) * kSpacing, 0, 0),
                            Eigen::Matrix3d::Identity(), p);
    }
  }
  int tip() const { return bodies.back(); }
  double tip_rest_y() const { return 0.0; }  // m, the chain lies on the x axis

  // Small-angle tip deflection under a transverse tip load P (along y). The
  // moment at joint k is P L_k, L_k = (N - k + 1/2) L its distance to the
  // load, so joint k turns by phi_k = P L_k / T_z and moves the load point
  // by phi_k L_k; each element also shears by P / K_r. Summing,
  //   delta = P sum_k L_k^2 / T_z + N P / K_r,
  //   sum_k L_k^2 = L^2 sum_{j=0}^{N-1} (j + 1/2)^2 = L^2 (N^3/3 - N/12).
  // N = 4, L = 2 mm: sum = 21 L^2 = 8.4e-5 m^2; with P = 0.1 N:
  //   delta = 0.1 * 8.4e-5 / 2.68 + 4 * 0.1 / 1e9 = 3.13433e-6 + 4e-10 m.
  static double TipDeflection(double P) {
    double sum = 0.0;
    for (int k = 1; k <= kBodies; ++k) {
      const double Lk = (kBodies - k + 0.5) * kSpacing;
      sum += Lk * Lk;
    }
    return P * sum / kRotational + kBodies * P / kTranslational;
  }

  std::vector<int> bodies;
};

TEST(MultibodyWorldTest, ChainOfRotationalSpringsDeflectsAsClosedForm) {
  MultibodyWorld world;
  const Chain chain(world, /*damping_ratio=*/1e-3);
  const double P = 0.1;  // N
  world.SetAppliedForce(chain.tip(), Eigen::Vector3d(0, P, 0));
  const double expected = Chain::TipDeflection(P);
  EXPECT_NEAR(expected, 3.13473e-6, 1e-11);  // the hand value above
  // Steady state as in the single-element test (error halves per step).
  ASSERT_TRUE(StepN(world, 1e-3, 400));
  const double delta = world.GetBodyState(chain.tip()).p_WoBo_W.y() - chain.tip_rest_y();
  // The largest joint angle is P L_1 / T = 0.1 * 7e-3 / 2.68 = 2.6e-4 rad
  // and the tip turns by 6e-4 rad: the small-angle (and rotation-vector)
  // errors are O(phi^2) ~ 4e-7 relative.
  constexpr double kSmallAngleTolerance = 1e-5;  // relative
  EXPECT_NEAR(delta, expected, kSmallAngleTolerance * expected);
  // Joint 1 carries the moment P L_1 = 0.1 N * 7 mm = 7e-4 N*m. Its I is
  // the fixed body and J = body 1 has turned by +phi_1 about z, so
  // a = log(R_EjEi) = -phi_1 z and f_el(5) = T_z a_z = -P L_1.
  const FieldElementState s1 = world.GetFieldElementState(0);
  const double L1 = (Chain::kBodies - 0.5) * Chain::kSpacing;
  EXPECT_NEAR(s1.evaluation.elastic(5), -P * L1, kSmallAngleTolerance * P * L1);
  EXPECT_LT(world.GetBodyState(chain.tip()).v_WBo_W.norm(), 1e-9);
}

// Tip deflection at t_end of the chain under a step load, with time step h.
double ChainStepResponse(double h, double t_end) {
  MultibodyWorld world;
  const Chain chain(world, /*damping_ratio=*/0.2);
  world.SetAppliedForce(chain.tip(), Eigen::Vector3d(0, 0.1, 0));
  const int n = static_cast<int>(std::lround(t_end / h));
  EXPECT_TRUE(StepN(world, h, n));
  return world.GetBodyState(chain.tip()).p_WoBo_W.y();
}

TEST(MultibodyWorldTest, StepResponseConvergesToFirstOrder) {
  // With C = DR K (proportional damping) and negligible mass (m/h ~ 1e-3
  // N*s/m against DR K ~ 2e8 N*s/m; rotary inertia even less), every mode
  // obeys DR xdot = x_ss - x, so x(t) = x_ss (1 - exp(-t/DR)); the linearly
  // implicit step is backward Euler on it, first order:
  //   x_n = x_ss (1 - (1 + h/DR)^-n),
  //   error(t) ~ x_ss exp(-t/DR) t h / (2 DR^2)
  //            = x_ss * 0.082 * 0.5 * 1e-2 / 0.08 = 5.1e-3 x_ss at h = 1e-2 s.
  // Against a reference at h/64, error(h) / error(h/2) = (1 - 1/64) /
  // (1/2 - 1/64) = 2.03 and error(h/2) / error(h/4) = 2.07.
  constexpr double kTEnd = 0.5;      // s
  constexpr double kH = 1e-2;        // s
  constexpr double kDampingRatio = 0.2;  // s, as in ChainStepResponse
  const double reference = ChainStepResponse(kH / 64.0, kTEnd);
  const double x_h = ChainStepResponse(kH, kTEnd);
  const double x_h2 = ChainStepResponse(kH / 2.0, kTEnd);
  const double x_h4 = ChainStepResponse(kH / 4.0, kTEnd);
  const double e1 = std::abs(x_h - reference);
  const double e2 = std::abs(x_h2 - reference);
  const double e4 = std::abs(x_h4 - reference);
  EXPECT_GT(e1, e2);
  EXPECT_GT(e2, e4);
  EXPECT_GT(e1 / e2, 1.5);
  EXPECT_LT(e1 / e2, 2.5);
  EXPECT_GT(e2 / e4, 1.5);
  EXPECT_LT(e2 / e4, 2.5);
  // The discrete closed form itself, at h: (1 + h/DR)^-50 = 1.05^-50.
  const double x_ss = Chain::TipDeflection(0.1);
  const double discrete = x_ss * (1.0 - std::pow(1.0 + kH / kDampingRatio, -kTEnd / kH));
  // Mass and small-angle effects: 1e-5 relative to x_ss (see the chain test).
  constexpr double kModelTolerance = 1e-5;  // relative to x_ss
  EXPECT_NEAR(x_h, discrete, kModelTolerance * x_ss);
  // And the reference is within its own O(h/64) error of the continuous
  // solution: 5.1e-3 / 64 = 8e-5 x_ss.
  const double continuous = x_ss * (1.0 - std::exp(-kTEnd / kDampingRatio));
  EXPECT_NEAR(reference, continuous, 1.2e-4 * x_ss);
}

// ---------------------------------------------------------------------------
// Two free bodies: momentum and dissipation.

// Two free bodies of different masses joined by one thesis-default element
// (toe and couplings included) whose frame is turned 30 deg about z and
// placed off the line of centres; body 1 is then displaced by (20, -10, 5) um
// and turned by 0.01 rad, at rest.
struct StretchedPair {
  explicit StretchedPair(MultibodyWorld& world) {
    a = world.AddBody(SmallBody(Eigen::Vector3d::Zero(), 1e-5));
    b = world.AddBody(SmallBody(Eigen::Vector3d(MmToM(2.0), 0, 0), 2e-5));
    const Eigen::Matrix3d R_WE =
        Eigen::AngleAxisd(DegToRad(30.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    world.AddFieldElement(a, b, Eigen::Vector3d(MmToM(1.0), MmToM(0.1), 0), R_WE,
                          FieldElementParameters{});
    BodyState s = world.GetBodyState(b);
    s.p_WoBo_W += Eigen::Vector3d(20e-6, -10e-6, 5e-6);
    s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d(1, 2, 3).normalized()));
    world.SetBodyState(b, s);
  }
  int a = -1, b = -1;
};

Eigen::Vector3d LinearMomentum(const MultibodyWorld& world) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < world.num_bodies(); ++i) p += world.mass(i) * world.GetBodyState(i).v_WBo_W;
  return p;
}

// About W's origin: sum m p x v + R I_B R^T w (I_B as built, isotropic here).
Eigen::Vector3d AngularMomentum(const MultibodyWorld& world) {
  Eigen::Vector3d l = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d I_B = kSegmentInertia * Eigen::Matrix3d::Identity();
  for (int i = 0; i < world.num_bodies(); ++i) {
    const BodyState s = world.GetBodyState(i);
    const Eigen::Matrix3d R = world.Rotation(i);
    l += world.mass(i) * s.p_WoBo_W.cross(s.v_WBo_W) + R * I_B * R.transpose() * s.w_WB_W;
  }
  return l;
}

double KineticEnergy(const MultibodyWorld& world) {
  double t = 0.0;
  for (int i = 0; i < world.num_bodies(); ++i) {
    const BodyState s = world.GetBodyState(i);
    t += 0.5 * world.mass(i) * s.v_WBo_W.squaredNorm() +
         0.5 * kSegmentInertia * s.w_WB_W.squaredNorm();
  }
  return t;
}

TEST(MultibodyWorldTest, ActionEqualsReactionMomentaStayZero) {
  MultibodyWorld world;
  const StretchedPair pair(world);
  const double h = 1e-3;
  // Released at rest, so both totals start at zero. ODE applies each row's
  // force with J1 = -J2 (DBall rows through collinear anchors, motor rows
  // about common axes), and advances positions with the new velocities
  // (p_{n+1} x v_{n+1} = p_n x v_{n+1}); with isotropic inertia the
  // gyroscopic term vanishes and I_W is constant. So the totals stay zero up
  // to the round-off of summing the bodies' terms, measured against the
  // bodies' own momenta (overdamped motion: v ~ 20 um / DR = 5e-5 m/s, m v ~
  // 1e-9 N*s; spin I w ~ 1e-11 * 0.025 rad/s ~ 3e-13 N*m*s).
  constexpr double kRelativeRoundOff = 1e-12;
  double largest_body_momentum = 0.0;
  for (int step = 0; step < 100; ++step) {
    ASSERT_TRUE(world.Step(h).ok);
    double momentum_scale = 0.0, angular_scale = 0.0;
    for (const int i : {pair.a, pair.b}) {
      const BodyState s = world.GetBodyState(i);
      momentum_scale += world.mass(i) * s.v_WBo_W.norm();
      angular_scale += world.mass(i) * s.p_WoBo_W.cross(s.v_WBo_W).norm() +
                       kSegmentInertia * s.w_WB_W.norm();
    }
    largest_body_momentum = std::max(largest_body_momentum, momentum_scale);
    const Eigen::Vector3d p = LinearMomentum(world);
    const Eigen::Vector3d l = AngularMomentum(world);
    EXPECT_LE(p.norm(), kRelativeRoundOff * momentum_scale)
        << "step " << step << ": " << p.transpose();
    EXPECT_LE(l.norm(), kRelativeRoundOff * angular_scale)
        << "step " << step << ": " << l.transpose();
  }
  // The test is not vacuous: the bodies did move (m v ~ 1e-9 N*s).
  EXPECT_GT(largest_body_momentum, 1e-11);  // N*s
}

class MultibodyWorldDissipationTest : public ::testing::TestWithParam<double> {};

TEST_P(MultibodyWorldDissipationTest, ReleasedPairNeverGainsEnergy) {
  const double h = GetParam();
  MultibodyWorld world;
  const StretchedPair pair(world);
  const double u0 = world.FieldElementEnergy();
  ASSERT_GT(u0, 0.0);
  // Backward Euler on m xddot = -f(x) - C xdot dissipates
  //   E_n - E_{n+1} = h C v^2 + m |dv|^2/2 + K |dx|^2/2 >= 0
  // for a linear element; with the toe and the geometric nonlinearity it
  // still holds to second order in the step's increments. At these masses
  // the motion is overdamped, so U alone falls too. U0 ~ K x^2/2 ~ 1e-4 J;
  // allow round-off relative to it.
  constexpr double kRelativeRoundOff = 1e-12;
  const double kEnergyTolerance = kRelativeRoundOff * u0;  // J
  double u_previous = u0;
  double e_previous = u0;  // at rest: E = U
  for (int step = 0; step < 200; ++step) {
    ASSERT_TRUE(world.Step(h).ok) << "step " << step;
    const double u = world.FieldElementEnergy();
    const double e = u + KineticEnergy(world);
    EXPECT_LE(u, u_previous + kEnergyTolerance) << "step " << step;
    EXPECT_LE(e, e_previous + kEnergyTolerance) << "step " << step;
    u_previous = u;
    e_previous = e;
  }
  // It does relax: DR = 0.4 s, 200 steps of h.
  EXPECT_LT(u_previous, u0);
}

INSTANTIATE_TEST_SUITE_P(TimeSteps, MultibodyWorldDissipationTest,
                         ::testing::Values(1e-3, 1e-2),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return info.param == 1e-3 ? std::string("h1ms")
                                                     : std::string("h10ms");
                         });

// ---------------------------------------------------------------------------
// Ball joint feedback and penalty contact.

TEST(MultibodyWorldTest, RigidBallJointCarriesTheLoad) {
  MultibodyWorld world;
  const int body = world.AddBody(SmallBody(Eigen::Vector3d(MmToM(1.0), MmToM(2.0), 0)));
  // Anchored at the COM: the load has no moment about the joint.
  const int joint = world.AddBallJoint(body, -1, Eigen::Vector3d(MmToM(1.0), MmToM(2.0), 0));
  const Eigen::Vector3d F(0.1, -0.2, 0.05);  // N
  world.SetAppliedForce(body, F);
  ASSERT_TRUE(StepN(world, 1e-3, 50));
  // Rigid row: CFM = 1e-10 m/s/N, ERP = 0.2; at the fixed point the joint
  // error is CFM h |F| / ERP ~ 1e-13 m and the reaction is -F up to the
  // LCP solve's round-off.
  constexpr double kReactionTolerance = 1e-9;  // N
  EXPECT_TRUE(world.BallJointForceOnA(joint).isApprox(-F, kReactionTolerance / F.norm()))
      << world.BallJointForceOnA(joint).transpose();
  EXPECT_LT((world.GetBodyState(body).p_WoBo_W - Eigen::Vector3d(MmToM(1.0), MmToM(2.0), 0))
                .norm(),
            1e-12);
}

TEST(MultibodyWorldTest, HangingOnABallJointCarriesTheLoad) {
  MultibodyWorld world;
  const int body = world.AddBody(SmallBody(Eigen::Vector3d::Zero()));
  // Anchor 1 mm above the COM, load pulling down: a pendulum at rest.
  const int joint = world.AddBallJoint(body, -1, Eigen::Vector3d(0, 0, MmToM(1.0)));
  const Eigen::Vector3d F(0, 0, -0.3);  // N
  world.SetAppliedForce(body, F);
  ASSERT_TRUE(StepN(world, 1e-3, 50));
  constexpr double kReactionTolerance = 1e-9;  // N, as above
  EXPECT_NEAR((world.BallJointForceOnA(joint) + F).norm(), 0.0, kReactionTolerance)
      << world.BallJointForceOnA(joint).transpose();
}

TEST(MultibodyWorldTest, ContactPenetrationIsEq4Inverse) {
  MultibodyWorld world;
  const PenaltyContactLaw law;  // Table 1: 5000 N/mm^2.25, e = 2.25
  world.SetContactLaw(law);
  // The surface is z = z0 = 0; the body starts 1 um into it (a body starting
  // above it would fall freely for a whole step, F h / m = 10 m/s).
  constexpr double kSurfaceZ = 0.0;  // m, z0
  const int body = world.AddBody(SmallBody(Eigen::Vector3d(0, 0, kSurfaceZ - 1e-6)));
  const double F = 0.1;  // N, along -z
  world.SetAppliedForce(body, Eigen::Vector3d(0, 0, -F));
  const double h = 1e-3;
  for (int step = 0; step < 300; ++step) {
    ContactIncident c;
    c.body_a = body;
    c.body_b = -1;
    c.p_WoC_W = world.GetBodyState(body).p_WoBo_W;
    c.normal_W = Eigen::Vector3d::UnitZ();
    c.depth = kSurfaceZ - c.p_WoC_W.z();
    world.SetContacts({c});
    ASSERT_TRUE(world.Step(h).ok) << "step " << step;
  }
  // Eq. 4 at rest: k d^e = F, d = (F/k)^(1/e). In mm:
  //   d = (0.1 / 5000)^(1/2.25) mm = exp(ln(2e-5) / 2.25) mm
  //     = exp(-10.819778 / 2.25) mm = exp(-4.808790) mm = 8.1577e-3 mm.
  const double expected = std::pow(F / law.stiffness, 1.0 / law.exponent);
  EXPECT_NEAR(expected, 8.1577e-6, 1e-10);  // the hand value above
  // Near the solution each step is a damped Newton step on k d^e = F: the
  // error shrinks by B / (h k_t + B), k_t = e F / d = 2.76e4 N/m, i.e. by
  // 2.5 / 30.1 = 0.083 per step; after 300 steps only round-off is left.
  constexpr double kPenetrationTolerance = 1e-12;  // m (1e-7 relative)
  const double depth = kSurfaceZ - world.GetBodyState(body).p_WoBo_W.z();
  EXPECT_NEAR(depth, expected, kPenetrationTolerance);
  ASSERT_EQ(world.contact_results().size(), 1u);
  // The normal force then balances the push: F within k_t * tolerance.
  constexpr double kForceTolerance = 1e-7;  // N, 2.76e4 N/m * 1e-12 m, rounded up
  EXPECT_NEAR(world.contact_results()[0].normal_force, F, kForceTolerance);
}

// ---------------------------------------------------------------------------
// The two step methods, and the banded method's Coulomb friction disk.

// A body resting on the plane z = 0 (contact normal +z), pushed down by F_n
// and along the plane by F_t; the contact is re-detected every step as
// ContactPenetrationIsEq4Inverse does. Returns the world after n steps.
struct PlaneSlide {
  MultibodyWorld world;
  int body = -1;
  PlaneSlide(StepMethod method, const Eigen::Vector3d& f_tangential, double f_normal, int n,
             double h, bool disk = false) {
    world.SetStepMethod(method);
    world.SetContactFrictionDisk(disk);
    world.SetContactLaw(PenaltyContactLaw{});
    const double d0 = std::pow(f_normal / PenaltyContactLaw{}.stiffness, 1.0 / 2.25);
    body = world.AddBody(SmallBody(Eigen::Vector3d(0, 0, -d0)));
    world.SetAppliedForce(body, f_tangential - f_normal * Eigen::Vector3d::UnitZ());
    for (int step = 0; step < n; ++step) {
      ContactIncident c;
      c.body_a = body;
      c.p_WoC_W = world.GetBodyState(body).p_WoBo_W;
      c.normal_W = Eigen::Vector3d::UnitZ();
      c.depth = -c.p_WoC_W.z();
      world.SetContacts({c});
      const StepStatus st = world.Step(h);
      EXPECT_TRUE(st.ok) << st.message;
      if (!st.ok) return;
    }
  }
};

TEST(MultibodyWorldFrictionTest, StickingIsTheViscousRegularisation) {
  // Below the bound the friction row is the viscous law F_t = -c v_t with
  // c = mu_s F_n / v_s, so a push F_t < mu_s F_n creeps at the steady speed
  // v = F_t / c = v_s F_t / (mu_s F_n): here F_t = mu_s F_n / 2 gives
  // v = v_s / 2 = 5e-5 m/s, along the push.
  const PenaltyContactLaw law;
  const double f_n = 0.2;  // N
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 1, 0).normalized();
  const PlaneSlide s(StepMethod::kBandedImplicit, 0.5 * law.mu_static * f_n * dir, f_n, 200,
                     1e-3);
  const Eigen::Vector3d v = s.world.GetBodyState(s.body).v_WBo_W;
  // The body's m/h = 1e-2 N*s/m against c = 600 N*s/m: steady after a few
  // steps; c uses the elastic force at the start of each step, which
  // differs from F_n by the damping of a settled contact (round-off).
  constexpr double kSpeedTolerance = 1e-9;  // m/s (2e-5 relative)
  EXPECT_NEAR(v.dot(dir), 0.5 * law.stiction_velocity, kSpeedTolerance);
  EXPECT_NEAR((v - v.dot(dir) * dir).norm(), 0.0, kSpeedTolerance);
}

// The known limit of the bounds' box (docs/integration.md), without the disk
// correction (the default): from rest
// (no last force: a square of half-side B = mu_s F_n, its corner at
// sqrt(2) B) a push of 2 mu_s F_n along (1, 2, 0) / sqrt(5) asks the rows
// for 0.894 B along x and 1.789 B along y; y is held at B, x at its 0.894 B
// (t1 = n.unitOrthogonal() is along y here), so the first step's friction
// is sqrt(1 + 0.894^2) B = 1.342 B. The world's statistics report it.
TEST(MultibodyWorldFrictionTest, TheStatisticsReportFrictionAboveTheDisk) {
  const PenaltyContactLaw law;
  const double f_n = 0.2;  // N
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 0).normalized();
  const PlaneSlide one(StepMethod::kBandedImplicit, 2.0 * law.mu_static * f_n * dir, f_n, 1, 1e-3);
  const StepStatistics& s = one.world.statistics();
  constexpr double kRatioTolerance = 1e-3;  // the elastic F_n at the step's start against f_n (settled)
  EXPECT_NEAR(s.max_contact_friction_ratio, std::sqrt(1.8), kRatioTolerance);  // 0.894^2 = 4 / 5
  EXPECT_EQ(s.contact_friction_above_disk_steps, 1);
  // Pushed at half the bound, the contact sticks inside the disk.
  const PlaneSlide stick(StepMethod::kBandedImplicit, 0.5 * law.mu_static * f_n * dir, f_n, 50, 1e-3);
  EXPECT_LT(stick.world.statistics().max_contact_friction_ratio, 0.5 + kRatioTolerance);
  EXPECT_EQ(stick.world.statistics().contact_friction_above_disk_steps, 0);
}

// With the disk correction (SetContactFrictionDisk, docs/integration.md)
// the same push: from rest (no last force: a square of
// half-side B = mu_s F_n, its corner at sqrt(2) B) a push P = 2 B along
// (1, 2, 0) / sqrt(5) asks the rows for P_x = 2/sqrt(5) B = 0.894 B along x
// and 4/sqrt(5) B along y. The square holds y at B; x sticks, the viscous
// row lambda = c v with m v / h = P_x - lambda, so lambda_x = P_x c / (c +
// m/h) (c = mu_s F_n / v_s = 600 N*s/m, m/h = 1e-2 N*s/m), and |F*| =
// sqrt(lambda_x^2 + B^2) = 1.342 B, outside the disk. The step is solved
// again with the corner on the disk along F*: bounds B lambda_x / |F*|
// (2/3 B) along x and B B / |F*| (sqrt(5)/3 B) along y, both below what the
// push asks, so F_t = -B F* / |F*| and |F_t| = B.
TEST(MultibodyWorldFrictionTest, TheFrictionIsSolvedAgainOntoTheDisk) {
  const PenaltyContactLaw law;
  const double f_n = 0.2;  // N
  const double h = 1e-3;   // s
  const double bound = law.mu_static * f_n;
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 0).normalized();
  const PlaneSlide one(StepMethod::kBandedImplicit, 2.0 * bound * dir, f_n, 1, h, /*disk=*/true);
  const StepStatistics& s = one.world.statistics();
  // The elastic F_n at the step's start is f_n to rounding (the body starts
  // at the Eq. 4 depth of f_n, at rest), so B is mu_s f_n to rounding.
  constexpr double kRatioTolerance = 1e-9;
  EXPECT_NEAR(s.max_contact_friction_ratio, 1.0, kRatioTolerance);
  EXPECT_EQ(s.contact_friction_above_disk_steps, 0);
  EXPECT_EQ(s.contact_friction_disk_resolves, 1);
  ASSERT_EQ(one.world.contact_results().size(), 1u);
  const double c = law.mu_static * f_n / law.stiction_velocity;
  const double m_over_h = kSegmentMass / h;
  const double lambda_x = 2.0 * bound * dir.x() * c / (c + m_over_h);
  const double f_star = std::hypot(lambda_x, bound);
  const Eigen::Vector3d f = one.world.contact_results()[0].f_on_a_W;
  constexpr double kForceTolerance = 1e-9 * 0.06;  // N: kRatioTolerance of B = 0.06 N
  EXPECT_NEAR(f.x(), -bound * lambda_x / f_star, kForceTolerance);
  EXPECT_NEAR(f.y(), -bound * bound / f_star, kForceTolerance);
  // Pushed at half the bound, the contact sticks inside the disk: no
  // correction.
  const PlaneSlide stick(StepMethod::kBandedImplicit, 0.5 * bound * dir, f_n, 50, h, /*disk=*/true);
  EXPECT_LT(stick.world.statistics().max_contact_friction_ratio, 0.5 + 1e-3);
  EXPECT_EQ(stick.world.statistics().contact_friction_above_disk_steps, 0);
  EXPECT_EQ(stick.world.statistics().contact_friction_disk_resolves, 0);
}

// A push of 2 mu_s F_n at an angle to any fixed tangent axes: the body
// slides and speeds up past v_d, where mu = mu_d. The friction force is
// then mu_d F_n, opposite to the slip: a disk. (A friction pyramid on
// fixed axes bounds each by mu F_n and gives up to sqrt(2) mu_d F_n.) The
// friction rows' axes follow the slip of the step before, so the force
// lags the slip's turn by a step; past v_d mu = mu_d exactly and the push
// is constant, so the turn dies out. Checks the force after 100 steps.
void ExpectSlidingOnTheDisk(bool disk, double relative_tolerance) {
  const PenaltyContactLaw law;
  const double f_n = 0.2;  // N
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 0).normalized();
  const PlaneSlide s(StepMethod::kBandedImplicit, 2.0 * law.mu_static * f_n * dir, f_n, 100,
                     1e-3, disk);
  ASSERT_EQ(s.world.contact_results().size(), 1u);
  const ContactResult& c = s.world.contact_results()[0];
  const Eigen::Vector3d v = s.world.GetBodyState(s.body).v_WBo_W;
  ASSERT_GT(v.norm(), law.friction_velocity);  // past v_d: mu = mu_d
  const Eigen::Vector3d f_t = c.f_on_a_W - c.normal_force * Eigen::Vector3d::UnitZ();
  EXPECT_LE(s.world.contact_results()[0].f_on_a_W.head<2>().norm(),
            law.mu_dynamic * s.world.contact_results()[0].normal_force * (1.0 + 1e-9));
  EXPECT_NEAR(f_t.norm(), law.mu_dynamic * c.normal_force,
              relative_tolerance * law.mu_dynamic * c.normal_force);
  EXPECT_GT(-f_t.normalized().dot(v.normalized()), 1.0 - relative_tolerance);
  EXPECT_NEAR(c.normal_force, f_n, 1e-6 * f_n);
  if (disk) {  // every step within the disk (the statistics check each)
    EXPECT_LT(s.world.statistics().max_contact_friction_ratio, 1.0 + 1e-9);
    EXPECT_EQ(s.world.statistics().contact_friction_above_disk_steps, 0);
  }
}

// Default: the rows' box inscribed in the disk at the last force; with the
// stiction's c across the slip both rows reach their bounds and the box
// holds the last force's direction as the slip turns, so the force settles
// slowly (measured: 0.33 % short of mu_d F_n after 100 steps, 2.5 % after
// 20).
TEST(MultibodyWorldFrictionTest, SlidingFrictionIsTheCoulombDiskNotAPyramid) {
  constexpr double kRelativeTolerance = 1e-2;
  ExpectSlidingOnTheDisk(/*disk=*/false, kRelativeTolerance);
}

// With the disk correction the row across a sliding contact's slip is a
// damper mu F_n / |v_t| (the disk's sliding force linearised): the force
// turns with the slip and is mu_d F_n against it to rounding after 100
// steps.
TEST(MultibodyWorldFrictionTest, SlidingFrictionOnTheDiskCorrectionFollowsTheSlip) {
  constexpr double kRelativeTolerance = 1e-6;
  ExpectSlidingOnTheDisk(/*disk=*/true, kRelativeTolerance);
}

// A chain of 6 segments along x, its end segments on rigid ball joints,
// pressed onto the plane z = 0 (one contact per inner segment) and pushed
// sideways by loads on two inner segments: the same linearly implicit rows
// solved both ways.
std::vector<Eigen::Vector3d> RunPressedChain(StepMethod method, double mu,
                                             StepStatistics* statistics,
                                             double* max_speed = nullptr) {
  MultibodyWorld world;
  world.SetStepMethod(method);
  PenaltyContactLaw law;
  law.mu_static = mu;
  law.mu_dynamic = mu / 3.0;
  world.SetContactLaw(law);
  FieldElementParameters p;
  p.k_theta = 4e5;
  p.k_theta_r = 1e4;
  p.k_theta_z = 2e4;
  p.k_r = 2e5;
  p.k_rz = 5e3;
  p.k_z = 1e5;
  p.t_theta = 2e-2;
  p.t_r = 3e-2;
  p.t_z = 1e-2;
  p.toe_half_length = 2e-5;
  p.damping_ratio = 0.2;
  const int n = 6;
  const double dx = MmToM(1.0), z0 = -5e-6;
  std::vector<int> body;
  for (int i = 0; i < n; ++i) body.push_back(world.AddBody(SmallBody({i * dx, 0, z0})));
  for (int i = 0; i + 1 < n; ++i)
    world.AddFieldElement(body[i + 1], body[i], {(i + 0.5) * dx, 0, z0},
                          Eigen::Matrix3d::Identity(), p);
  world.AddBallJoint(body[0], -1, {0, 0, z0});
  world.AddBallJoint(body[n - 1], -1, {(n - 1) * dx, 0, z0});
  world.SetAppliedForce(body[2], Eigen::Vector3d(0.05, 0.3, -0.2));
  world.SetAppliedForce(body[3], Eigen::Vector3d(0.0, 0.2, -0.1));
  const double h = 2e-3;
  for (int step = 0; step < 150; ++step) {
    std::vector<ContactIncident> contacts;
    for (int i = 1; i + 1 < n; ++i) {
      ContactIncident c;
      c.body_a = body[i];
      c.p_WoC_W = world.GetBodyState(body[i]).p_WoBo_W;
      c.normal_W = Eigen::Vector3d::UnitZ();
      c.depth = -c.p_WoC_W.z();
      c.tag = i;
      contacts.push_back(c);
    }
    world.SetContacts(contacts);
    const StepStatus st = world.Step(h);
    EXPECT_TRUE(st.ok) << st.message;
    if (!st.ok) break;
    if (max_speed != nullptr)
      for (int b : body) *max_speed = std::max(*max_speed, world.GetBodyState(b).v_WBo_W.norm());
  }
  std::vector<Eigen::Vector3d> p_out;
  for (int b : body) p_out.push_back(world.GetBodyState(b).p_WoBo_W);
  *statistics = world.statistics();
  return p_out;
}

TEST(MultibodyWorldStepMethodTest, BandedAndOdeRowsAgreeWithoutFriction) {
  // Without friction both methods solve the same linear system per step
  // (ODE's DBall rows along the eigenvectors of h K_t + C carry the same
  // 3x3 law as the banded solve's full block, and act through the same
  // point); they differ by the solvers' round-off and the rigid joint's
  // error correction (ERP), which the banded prediction leaves out.
  StepStatistics banded_stats, ode_stats;
  double max_speed = 0.0;
  const auto banded =
      RunPressedChain(StepMethod::kBandedImplicit, 0.0, &banded_stats, &max_speed);
  const auto ode = RunPressedChain(StepMethod::kOdeRows, 0.0, &ode_stats);
  constexpr double kAgreement = 1e-10;  // m, on motions of ~0.1 mm
  double travel = 0.0;
  for (size_t i = 0; i < banded.size(); ++i) {
    EXPECT_LT((banded[i] - ode[i]).norm(), kAgreement) << "segment " << i;
    travel = std::max(travel, (banded[i] - Eigen::Vector3d(i * MmToM(1.0), 0, -5e-6)).norm());
  }
  EXPECT_GT(travel, 1e-6);  // the chain did move
  // ODE's step reproduces the banded prediction of the velocities, up to
  // the round-off of its dense solve on the bare segments (1/m = 1e5,
  // 1/I = 1e11 against the rigid rows' CFM of 1e-10). Measured: 4e-12 m/s
  // and 2e-8 rad/s on speeds of 6e-4 m/s (0.6 rad/s over the 1 mm levers).
  EXPECT_LT(banded_stats.max_velocity_mismatch, 1e-7 * max_speed);
  EXPECT_LT(banded_stats.max_angular_velocity_mismatch, 1e-6 * max_speed / MmToM(1.0));
  EXPECT_EQ(banded_stats.unconverged_active_sets, 0);
  EXPECT_EQ(banded_stats.steps, 150);
}

TEST(MultibodyWorldStepMethodTest, WithFrictionTheDiskHoldsMoreThanThePyramid) {
  // With friction the methods differ by design: ODE's pyramid bounds the
  // friction by the normal force of a friction-free sub-solve, the banded
  // step by the implicit normal force, on a disk. Both stay close.
  StepStatistics banded_stats, ode_stats;
  const auto banded = RunPressedChain(StepMethod::kBandedImplicit, 0.3, &banded_stats);
  const auto ode = RunPressedChain(StepMethod::kOdeRows, 0.3, &ode_stats);
  const auto frictionless = RunPressedChain(StepMethod::kBandedImplicit, 0.0, &banded_stats);
  const Eigen::Vector3d p0(2 * MmToM(1.0), 0, -5e-6);
  const double slide_banded = (banded[2] - p0).head<2>().norm();
  const double slide_ode = (ode[2] - p0).head<2>().norm();
  const double slide_free = (frictionless[2] - p0).head<2>().norm();
  EXPECT_LT(slide_banded, slide_free);
  EXPECT_LT(slide_ode, slide_free);
  // The friction's effect is slide_free - slide (measured 1.25e-5 m of
  // 8.67e-5); the two methods' friction agrees to 1.1 % of it (banded
  // 7.4245e-5 m, ODE 7.4383e-5 m), the disk holding the more. 5 % of the
  // effect fails a friction off by a twentieth in either method (the old
  // 25 % of slide_free exceeded the whole effect).
  constexpr double kFrictionAgreement = 0.05;
  EXPECT_LT(slide_banded, slide_ode);
  EXPECT_NEAR(slide_banded, slide_ode, kFrictionAgreement * (slide_free - slide_banded));
}

// ---------------------------------------------------------------------------
// A Maxwell branch on the element (engine/maxwell_branch.h): creep under a
// constant pull, the standard linear solid's closed form.

// A kinematic body J at rest at the origin and a free body I (returned)
// 1 mm away along x = theta, joined by an element of K_theta = K (N/m) with
// its markers halfway, negligible damping (DR = 1e-8 s: C / (h K) <= 1e-5)
// and light rotational springs. I's start position is kPulledStart.
const Eigen::Vector3d kPulledStart(1e-3, 0, 0);  // m
int AddPulledElement(MultibodyWorld& world, double K) {
  const int fixed = world.AddKinematicBody(Eigen::Vector3d::Zero());
  world.SetKinematicVelocity(fixed, Eigen::Vector3d::Zero());
  const int body = world.AddBody(SmallBody(kPulledStart));
  FieldElementParameters params = OnlyKTheta(K);
  params.damping_ratio = 1e-8;
  params.t_theta = params.t_r = params.t_z = 1e-3;
  world.AddFieldElement(body, fixed, 0.5 * kPulledStart, Eigen::Matrix3d::Identity(), params);
  return body;
}

struct CreepRun {
  std::vector<double> x;       // m, I's displacement along theta after each step
  std::vector<double> energy;  // J, FieldElementEnergy after each step
  double final_branch_force = 0.0;
};

// J kinematic at the origin, I free 1 mm away along x = theta, an element
// with K_theta = K and a branch k on theta (tau); I pulled by F from rest,
// the branch relaxed at the start.
CreepRun RunCreep(double h, int steps, bool with_branch = true) {
  MultibodyWorld world;
  const Eigen::Vector3d p0 = kPulledStart;
  const int body = AddPulledElement(world, 400e3);
  if (with_branch) {
    MaxwellBranch b;
    b.stiffness(0) = 200e3;  // N/m
    b.relaxation_time = 0.5;  // s
    world.SetFieldElementMaxwellBranch(0, b);
  }
  world.SetAppliedForce(body, Eigen::Vector3d(0.4, 0, 0));  // N
  CreepRun run;
  for (int n = 0; n < steps; ++n) {
    const StepStatus st = world.Step(h);
    EXPECT_TRUE(st.ok) << st.message;
    if (!st.ok) break;
    run.x.push_back(world.GetBodyState(body).p_WoBo_W.x() - p0.x());
    run.energy.push_back(world.FieldElementEnergy());
  }
  run.final_branch_force = world.GetFieldElementState(0).maxwell_force(0);
  return run;
}

TEST(MultibodyWorldMaxwellTest, CreepFollowsTheDiscreteStandardLinearSolid) {
  // Quasi-static (m / h^2 = 0.1 N/m and C / h = 4e-4 N/m beside K = 4e5):
  // K x + f_b = F with the branch's step law f_b(n+1) = k' (x(n+1) - s(n)),
  // k' = k / (1 + h/tau), and s(n+1) = (s(n) + (h/tau) x(n+1)) / (1 + h/tau):
  //     x(n+1) = (F + k' s(n)) / (K + k'),
  // from x = F / (K + k') at the first step towards F / K.
  const double K = 400e3, k = 200e3, tau = 0.5, F = 0.4, h = 0.01;
  const CreepRun run = RunCreep(h, 300);
  const double kp = k / (1.0 + h / tau);
  double s = 0.0;
  // The mass and damping terms above, relative 1e-5 of x ~ 1e-6 m, and the
  // positions' round-off at 1 mm (1e-19 m): a wrong step stiffness (k
  // instead of k', 2 % of the branch) would miss by 1e-8 m.
  constexpr double kDiscreteTolerance = 1e-11;  // m
  for (size_t n = 0; n < run.x.size(); ++n) {
    const double x = (F + kp * s) / (K + kp);
    EXPECT_NEAR(run.x[n], x, kDiscreteTolerance) << "step " << n;
    s = (s + (h / tau) * x) / (1.0 + h / tau);
  }
  // After 3 s (4 creep times tau (K + k)/K = 0.75 s): within exp(-4) of F/K.
  EXPECT_NEAR(run.x.back(), F / K, 0.02 * (F / K - F / (K + k)));
  EXPECT_NEAR(run.final_branch_force, k * (run.x.back() - s), 1e-9);
}

TEST(MultibodyWorldMaxwellTest, CreepConvergesToTheContinuousSolidAtFirstOrder) {
  // Continuous quasi-static solid: s' = (F/K - s) / tau_c, tau_c = tau (K +
  // k) / K, s(0) = 0, and x = (F + k s) / (K + k):
  //     x(t) = F/K - (F/K - F/(K + k)) exp(-t / tau_c).
  const double K = 400e3, k = 200e3, tau = 0.5, F = 0.4, t = 0.75;
  const double tau_c = tau * (K + k) / K;
  const double exact = F / K - (F / K - F / (K + k)) * std::exp(-t / tau_c);
  const double e1 = RunCreep(0.01, 75).x.back() - exact;
  const double e2 = RunCreep(0.005, 150).x.back() - exact;
  EXPECT_LT(std::abs(e1), 0.01 * (F / K));  // 1 % of the creep's end value
  constexpr double kFirstOrderRatioTolerance = 0.1;
  EXPECT_NEAR(e1 / e2, 2.0, 2.0 * kFirstOrderRatioTolerance);
}

TEST(MultibodyWorldMaxwellTest, ThePullDoesMoreWorkThanIsStored) {
  // The work of the constant pull, F x(t), against the stored energy (the
  // element's and the branch's): their difference is what the dashpot and
  // the scheme dissipated, never negative and never decreasing.
  const double F = 0.4;
  const CreepRun run = RunCreep(0.01, 200);
  double previous = 0.0;
  for (size_t n = 0; n < run.x.size(); ++n) {
    const double dissipated = F * run.x[n] - run.energy[n];
    EXPECT_GE(dissipated, previous - 1e-18) << "step " << n;  // J, round-off of 1e-7 J terms
    previous = dissipated;
  }
  EXPECT_GT(previous, 0.0);
}

TEST(MultibodyWorldMaxwellTest, AnEmptyBranchChangesNothingAndLimitsAreEnforced) {
  // Without a branch, an empty one set and the plain world step identically.
  const CreepRun plain = RunCreep(0.01, 50, false);
  const Eigen::Vector3d p0 = kPulledStart;
  MultibodyWorld world;
  const int body = AddPulledElement(world, 400e3);
  world.SetFieldElementMaxwellBranch(0, MaxwellBranch{});
  world.SetAppliedForce(body, Eigen::Vector3d(0.4, 0, 0));
  ASSERT_TRUE(StepN(world, 0.01, 50));
  EXPECT_EQ(world.GetBodyState(body).p_WoBo_W.x() - p0.x(), plain.x.back());
  // Limits: no tangents and no ODE rows with a branch, no invalid branch.
  MaxwellBranch b;
  b.stiffness(0) = 1e3;
  world.SetFieldElementMaxwellBranch(0, b);
  EXPECT_THROW(world.EnableTangents(2), std::invalid_argument);
  EXPECT_THROW(world.SetStepMethod(StepMethod::kOdeRows), std::invalid_argument);
  b.relaxation_time = 0.0;
  EXPECT_THROW(world.SetFieldElementMaxwellBranch(0, b), std::invalid_argument);
  world.SetFieldElementMaxwellBranch(0, MaxwellBranch{});
  world.EnableTangents(2);
  b.relaxation_time = 1.0;
  EXPECT_THROW(world.SetFieldElementMaxwellBranch(0, b), std::invalid_argument);
}

// ---------------------------------------------------------------------------
// Grip slip (SetBallJointSlipForce): a ball joint that slides beyond a force.

struct GripRun {
  std::vector<double> force;  // N, the pull on I along x at each step
  std::vector<double> x;      // m, I's displacement along x after each step
  std::vector<double> grip;   // N, the grip's force on I along x
  int slip_steps = 0;
};

// J kinematic at the origin, I 1 mm away along x with an element (K along
// x) to J, and held at its centre by a ball joint to the world, a grip of
// slip force F_s (0: the ordinary rigid ODE joint). I is pulled along x by
// a force ramped 0 -> F_max -> 0 over 2 n steps.
GripRun RunGrip(double slip_force, double f_max, int n) {
  MultibodyWorld world;
  const Eigen::Vector3d p0 = kPulledStart;
  const int body = AddPulledElement(world, 400e3);
  const int grip = world.AddBallJoint(body, -1, p0);
  if (slip_force > 0.0) world.SetBallJointSlipForce(grip, slip_force);
  GripRun run;
  for (int k = 1; k <= 2 * n; ++k) {
    const double f = f_max * (k <= n ? k : 2 * n - k) / n;
    world.SetAppliedForce(body, Eigen::Vector3d(f, 0, 0));
    const StepStatus st = world.Step(0.01);
    EXPECT_TRUE(st.ok) << st.message;
    if (!st.ok) break;
    run.force.push_back(f);
    run.x.push_back(world.GetBodyState(body).p_WoBo_W.x() - p0.x());
    run.grip.push_back(world.BallJointForceOnA(grip).x());
  }
  run.slip_steps = world.BallJointSlipSteps(grip);
  return run;
}

TEST(MultibodyWorldGripTest, SlipIsElasticPerfectlyPlasticAndNeverRecovered) {
  // Quasi-static (m / h^2 and C / h are 1e-6 and 1e-9 of K): the grip holds
  // while |F - K x| <= F_s, else slides until |F - K x| = F_s. Loading to
  // F_max: x = max(0, F - F_s) / K. Unloading from x_max = (F_max - F_s)/K:
  // held until F < K x_max - F_s, then x = (F + F_s) / K, ending at F_s/K
  // for F = 0 (the slip back stops at the threshold; the rest is kept).
  const double K = 400e3, F_s = 0.1, F_max = 0.3;  // N/m, N, N
  const int n = 60;
  const GripRun run = RunGrip(F_s, F_max, n);
  ASSERT_EQ(run.x.size(), 2u * n);
  const double x_max = (F_max - F_s) / K;
  constexpr double kQuasiStaticTolerance = 1e-12;  // m (1e-6 of x_max)
  for (size_t k = 0; k < run.x.size(); ++k) {
    const double F = run.force[k];
    const double expected = k < static_cast<size_t>(n)
                                ? std::max(0.0, F - F_s) / K
                                : std::min(x_max, (F + F_s) / K);
    EXPECT_NEAR(run.x[k], expected, kQuasiStaticTolerance) << "step " << k << ", F = " << F;
    // The grip carries F - K x, at most F_s on its axis (action = -reaction
    // with the element: their sum balances the pull).
    EXPECT_LE(std::abs(run.grip[k]), F_s * (1.0 + 1e-9)) << k;
    EXPECT_NEAR(run.grip[k] - K * run.x[k] + F, 0.0, 1e-6) << k;
  }
  EXPECT_NEAR(run.x.back(), F_s / K, kQuasiStaticTolerance);
  // It slid on the way up (F > F_s) and on the way down (F < K x_max - F_s).
  EXPECT_GT(run.slip_steps, n / 2);
}

TEST(MultibodyWorldGripTest, AGripThatNeverSlipsIsTheRigidJoint) {
  // Slip force infinite: the same rows as ODE's rigid ball joint, solved in
  // the banded step instead; I stays put (the pull goes into the joint) and
  // both report the same reaction.
  const GripRun grip = RunGrip(INFINITY, 0.3, 20), rigid = RunGrip(0.0, 0.3, 20);
  ASSERT_EQ(grip.x.size(), rigid.x.size());
  for (size_t k = 0; k < grip.x.size(); ++k) {
    EXPECT_NEAR(grip.x[k], rigid.x[k], 1e-12) << k;
    EXPECT_NEAR(grip.grip[k], rigid.grip[k], 1e-6) << k;
  }
  EXPECT_EQ(grip.slip_steps, 0);
  // Limits: no ODE rows, no tangents, a positive force.
  MultibodyWorld world;
  const int body = world.AddBody(SmallBody(Eigen::Vector3d::Zero()));
  const int joint = world.AddBallJoint(body, -1, Eigen::Vector3d::Zero());
  EXPECT_THROW(world.SetBallJointSlipForce(joint, 0.0), std::invalid_argument);
  EXPECT_THROW(world.SetBallJointSlipForce(joint, NAN), std::invalid_argument);
  world.SetBallJointSlipForce(joint, 1.0);
  EXPECT_THROW(world.SetStepMethod(StepMethod::kOdeRows), std::invalid_argument);
  EXPECT_THROW(world.EnableTangents(1), std::invalid_argument);
}

TEST(MultibodyWorldGripTest, SlipDampingSetsTheSlideRate) {
  // The pull F > F_s from rest, a slip damper c: each step the grip carries
  // F_s + c v and the element K (x(n) + h v) (linearly implicit), so
  //     v = (F - F_s - K x(n)) / (h K + c),   x(n+1) = x(n) + h v,
  // towards (F - F_s) / K with the time constant c / K (+ h).
  const double K = 400e3, F_s = 0.1, F = 0.3, c = 4e3, h = 0.01;
  MultibodyWorld world;
  const Eigen::Vector3d p0 = kPulledStart;
  const int body = AddPulledElement(world, K);
  const int grip = world.AddBallJoint(body, -1, p0);
  world.SetBallJointSlipForce(grip, F_s, c);
  EXPECT_THROW(world.SetBallJointSlipForce(grip, F_s, -1.0), std::invalid_argument);
  world.SetAppliedForce(body, Eigen::Vector3d(F, 0, 0));
  double x = 0.0;
  // m / h = 1e-3 N*s/m beside h K + c = 8e3: 1e-7 of the step.
  constexpr double kTolerance = 1e-12;  // m
  for (int n = 0; n < 20; ++n) {
    ASSERT_TRUE(world.Step(h).ok);
    x += h * (F - F_s - K * x) / (h * K + c);
    EXPECT_NEAR(world.GetBodyState(body).p_WoBo_W.x() - p0.x(), x, kTolerance) << "step " << n;
  }
  EXPECT_NEAR(x, (F - F_s) / K, 1e-3 * (F - F_s) / K);  // 20 steps of 2 time constants
}

}  // namespace
}  // namespace tessera
