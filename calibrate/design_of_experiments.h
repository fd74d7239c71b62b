#pragma once
// The thesis's calibration by designs of experiments (sections 3.4, 4.2.3),
// the baseline the Ceres fit (calibrate/fit.h) is measured against:
//
//   "Initial values for the 9 stiffness and the damping ratio values were
//    estimated and screened using a 32 run resolution IV 2-level fractional
//    factorial design ... optimized using a ... central composite design,
//    minimizing the objective of the RMS. Another resolution IV design was
//    performed to screen the variables down to 4 significant terms (p < .05)
//    ... again optimized using a central composite design (CCD). Additional
//    CCD's were performed until the objective function produced less than a
//    5% reduction in error."
//
// One round, around the current centre c (scaled unknowns u of
// ParameterVector; a factor's coded level x maps to u = c + x * half_width,
// clamped to the unknown's bounds; every regression uses the coded levels of
// the points actually run, so clamping only costs orthogonality):
//  1. Screening: a 2-level resolution IV fractional factorial in 32 runs
//     (full 2^k factorial for k <= 5) plus `center_points` centre runs.
//     Main-effects model y = b0 + sum b_i x_i fitted by ordinary least
//     squares; each b_i tested with a two-sided Student t-test on n - k - 1
//     degrees of freedom (StudentTTwoSidedP).
//  2. The factors with p < alpha, most significant first, at most
//     max_ccd_factors of them (always_include added first); when none is
//     significant, the one with the largest |t|. In round 1 with
//     first_ccd_factors: those, whatever the screening says (the thesis's
//     155-run CCD on the 9 stiffnesses and the damping ratio).
//  3. A central composite design on them (the resolution >= V cube of
//     CcdFactorialDesign: the full 2^kc for kc <= 5; + 2 kc axial points at
//     +-axial distance + centre runs), the other factors at the centre; a full
//     quadratic response surface fitted by least squares.
//  4. Its minimum on the factorial cube [-1, 1]^kc (within the bounds): the
//     stationary point when the Hessian is positive definite and the point is
//     inside; otherwise a projected coordinate descent on the quadratic from
//     the best CCD point. That point is simulated.
//  5. The round's best point (over the centre, the screening and CCD runs and
//     the predicted optimum) is the next centre. The round's improvement is
//     (rms_before - rms_after) / rms_before; the loop stops when it is below
//     min_improvement (5 %) or after max_rounds.
// Runs are in the standard (Yates) order, not randomised: the simulation has
// no drift to randomise against, and the result is deterministic (no seed).
// Repeated points (the replicated centre runs; the centre carried to the next
// round) are evaluated once: the response is deterministic, so replicates
// would only repeat simulations. Evaluations of a design run in parallel on
// `threads` std::threads; the response must be thread-safe.
//
// Failures: a response that is not finite (RunThesisDoe: any failed or
// unstable simulation, or parameters the field element rejects) is replaced by
// `failure_penalty` (mm) in the regressions, counted, and never chosen as a
// centre.
//
// Screening generators (base factors A..E in Yates order, letters skip I;
// the generated factors' columns are products of base columns):
//   k = 6:  F=ABCDE (resolution VI)            -- Minitab's catalogue
//   k = 7:  F=ABCD G=ABDE                      -- Minitab's catalogue
//   k = 8:  F=ABC G=ABD H=BCDE                 -- Minitab's catalogue
//   k = 9:  F=BCDE G=ACDE H=ABDE J=ABCE        -- Box, Hunter & Hunter /
//   k = 10: F=ABCD G=ABCE H=ABDE J=ACDE K=BCDE    NIST Dataplot DEXRES4
//   k = 11: F=ABC G=BCD H=CDE J=ACD K=ADE L=BDE
//   k = 12: F=ABC G=ABD H=ABE J=ACD K=ACE L=ADE M=BCD
//   k = 13..16: the k = 12 set + N=BCE, O=BDE, P=CDE, Q=ABCDE
// (the 12-factor tissue + iDisp problem of one fitted trial is the
// 2^(12-7)_IV design). Every design is resolution >= IV: no main effect is
// aliased with another main effect or with a two-factor interaction
// (tests/calibrate/design_of_experiments_test.cc checks the defining
// relations and the column orthogonality).
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "calibrate/parameter_vector.h"
#include "calibrate/specimen_objective.h"

namespace tessera {

// ---------------------------------------------------------------- designs

struct TwoLevelDesign {
  int factors = 0;
  int runs = 0;
  int resolution = 0;                  // 0: full factorial (no alias)
  std::string name;                    // e.g. "2^(12-7) IV"
  std::vector<std::string> generators; // e.g. "F=ABC"
  Eigen::MatrixXd matrix;              // runs x factors, entries -1 / +1
};

// The 32-run resolution IV screening design for k factors (above), or the
// full 2^k factorial for k <= 5. @throws std::invalid_argument unless
// 1 <= k <= 16.
TwoLevelDesign ScreeningDesign(int k);

// Factor letters A, B, ..., H, J, ... (I skipped), index 0-based.
std::string FactorLetter(int index);

// The defining relation of a regular design: every word (product of
// generators, as the set of factor indices it holds), excluding the identity.
std::vector<std::vector<int>> DefiningRelation(const TwoLevelDesign& design);
// Length of the shortest word (0 for a full factorial).
int Resolution(const TwoLevelDesign& design);

enum class CcdType { kFaceCentred, kRotatable };
enum class CcdFactorial {
  kFull,        // the full 2^k
  kResolutionV  // CcdFactorialDesign(k): the same for k <= 5, a fraction above
};

// The cube of a central composite design on k factors at resolution >= V
// (every main effect and two-factor interaction of the quadratic model
// estimable): the full 2^k for k <= 5, else
//   k = 6: 2^(6-1) VI  F=ABCDE           (32 runs)
//   k = 7: 2^(7-1) VII G=ABCDEF          (64)
//   k = 8: 2^(8-2) V   G=ABCD H=ABEF     (64)
//   k = 9: 2^(9-2) VI  H=ACDFG J=BCEFG   (128)
//   k = 10: 2^(10-3) V H=ABCG J=BCDE K=ACDF (128)
// (the resolutions are computed from the defining relation, and tested).
// @throws std::invalid_argument unless 1 <= k <= 10.
TwoLevelDesign CcdFactorialDesign(int k);

// Central composite design in coded units: the factorial points (the full
// 2^k, or CcdFactorialDesign(k); Yates order), then 2k axial points (+-alpha
// on each axis: 1 face-centred, F^(1/4) rotatable for F factorial points),
// then `center_points` zeros. Rows: F + 2k + c. The thesis's 155-run CCD of
// its first round is the 10-factor one on the 2^(10-3) V fraction with 7
// centre runs: 128 + 20 + 7.
// @throws std::invalid_argument unless 1 <= k <= 10 and center_points >= 0.
Eigen::MatrixXd CentralCompositeDesign(int k, CcdType type, int center_points,
                                       double* alpha = nullptr,
                                       CcdFactorial factorial = CcdFactorial::kFull);

// ---------------------------------------------------------------- statistics

// Regularized incomplete beta function I_x(a, b) (a, b > 0, 0 <= x <= 1), by
// its continued fraction (modified Lentz), accurate to ~1e-14.
double RegularizedIncompleteBeta(double a, double b, double x);
// Student t cumulative distribution with `dof` (> 0, real) degrees of freedom.
double StudentTCdf(double t, double dof);
// Two-sided p-value P(|T| >= |t|) = I_{dof/(dof+t^2)}(dof/2, 1/2).
double StudentTTwoSidedP(double t, double dof);

struct MainEffects {
  Eigen::VectorXd coefficients;  // b0, b_1..b_k (response per coded unit)
  Eigen::VectorXd standard_errors;
  Eigen::VectorXd t;             // coefficient / standard error
  Eigen::VectorXd p;             // two-sided
  int dof = 0;                   // n - k - 1
  double residual_variance = 0.0;
  bool ok = false;               // false: rank deficient or dof < 1
};
// OLS of y on [1, X] (X: runs x k coded levels) with t-tests. With a zero
// residual variance a non-zero coefficient has p = 0 and a zero one p = 1.
MainEffects FitMainEffects(const Eigen::MatrixXd& x, const Eigen::VectorXd& y);

// Full quadratic model in k coded factors:
//   q(x) = b0 + sum_i b_i x_i + sum_i b_ii x_i^2 + sum_{i<j} b_ij x_i x_j,
// coefficients in that order (1 + k + k + k(k-1)/2 of them).
struct QuadraticSurface {
  int k = 0;
  Eigen::VectorXd coefficients;
  static int NumTerms(int k) { return 1 + 2 * k + k * (k - 1) / 2; }
  static Eigen::RowVectorXd Terms(const Eigen::VectorXd& x);  // the model row
  double Value(const Eigen::VectorXd& x) const;
  Eigen::VectorXd Gradient(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd Hessian() const;
};
// Least squares (column-pivoted QR). False (and *error) when the design does
// not determine every coefficient.
bool FitQuadraticSurface(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                         QuadraticSurface* surface, std::string* error = nullptr);

// Minimum of the quadratic on the box [lower, upper]: the stationary point
// when the Hessian is positive definite and it lies inside (*stationary =
// true), else projected coordinate descent (exact minimisation along one axis
// at a time, clamped; monotone) from `start`.
Eigen::VectorXd MinimizeQuadraticOnBox(const QuadraticSurface& surface,
                                       const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                       const Eigen::VectorXd& start, bool* stationary = nullptr);

// ---------------------------------------------------------------- the loop

struct DoeOptions {
  // Factor ranges: half-width of the two levels around the centre, in scaled
  // unknowns: ln 2 for log-scaled parameters (levels centre / 2 and * 2),
  // 0.3 mm for iDisp (linear).
  double log_half_width = 0.69314718055994530942;
  double linear_half_width = 0.3;       // mm
  int center_points = 2;                // screening centre runs (>= 0)
  double alpha = 0.05;                  // significance level of the t-tests
  int max_ccd_factors = 5;              // 1..10 (the CCD's cube: the full 2^kc for kc <= 5,
                                        // CcdFactorialDesign's resolution >= V fraction above)
  CcdType ccd_type = CcdType::kFaceCentred;
  int ccd_center_points = 2;            // (>= 0; face-centred needs >= 1)
  // Parameter names (ParameterVector spec names, e.g. "damping_ratio") always
  // taken into the CCD, as the thesis kept the damping ratio.
  std::vector<std::string> always_include;
  // The thesis's first round: "These still rough values were then optimized
  // using a 155 run central composite design" -- on the 9 stiffnesses and the
  // damping ratio it had just screened -- before the rounds that screen
  // "down to 4 significant terms ... and the damping ratio". Names of round
  // 1's CCD factors (all of them, whatever the screening says; at most 10),
  // with first_ccd_center_points centre runs; empty: round 1 chooses its
  // factors like the others.
  std::vector<std::string> first_ccd_factors;
  int first_ccd_center_points = 7;
  double min_improvement = 0.05;        // stop below this relative RMS reduction
  int max_rounds = 4;                   // screening + CCD rounds (>= 1)
  int threads = 2;                      // parallel evaluations of a design
  double failure_penalty = 10.0;        // mm, response of a failed simulation
  // Called after every stage ("start", "screening", "ccd", "optimum") with
  // the round (1-based; 0 for "start"), evaluations so far and the best
  // response so far.
  std::function<void(int round, const std::string& stage, long evaluations, double best)> progress;
  bool IsValid(std::string* error) const;

  // The thesis's procedure (3.4) for the 12 unknowns of one fitted trial:
  // round 1 screens all, then a 155-run CCD (128 + 20 + 7, the 2^(10-3) V
  // cube) on the 9 stiffnesses and the damping ratio; later rounds screen and
  // run a CCD on the 4 most significant factors plus the damping ratio.
  // Without `thesis_first_round` round 1 is like the later ones (the leaner
  // variant).
  static DoeOptions Thesis(bool thesis_first_round = true);
};

enum class DoeTermination {
  kConverged,      // a round improved the RMS by less than min_improvement
  kMaxRounds,      // max_rounds done, still improving
  kFailed,         // the start could not be evaluated
};
const char* ToString(DoeTermination t);

struct DoeEffect {
  int factor = 0;                 // index into the unknowns
  std::string name;
  double coefficient = 0.0;       // mm per coded unit (half the classical effect)
  double t = 0.0;
  double p = 1.0;
  bool significant = false;       // p < alpha
};

struct DoeRound {
  int round = 0;                  // 1-based
  std::vector<double> center;     // unknowns at the start of the round
  double rms_before = 0.0;        // mm, at the centre
  double rms_after = 0.0;         // mm, best of the round
  double improvement = 0.0;       // (before - after) / before
  std::string screening_design;   // e.g. "2^(12-7) IV F=ABC G=ABD ... + 2 centre"
  int screening_runs = 0;         // design points, centre runs included
  int screening_dof = 0;
  std::vector<DoeEffect> effects; // every factor, in unknown order
  std::vector<int> ccd_factors;   // chosen factors, in choice order
  std::string ccd_design;         // e.g. "face-centred CCD k=5: 32 + 10 + 2"
  int ccd_runs = 0;
  bool surface_ok = false;        // the quadratic could be fitted
  bool stationary_point = false;  // its minimum was the interior stationary point
  std::vector<double> surface_optimum;  // unknowns of the predicted minimum
  double predicted_rms = 0.0;     // the surface at it, mm
  double optimum_rms = 0.0;       // simulated there, mm (penalty if failed)
  std::string best_from;          // "optimum", "screening", "ccd" or "centre"
  std::vector<double> best;       // unknowns of the round's best point
  long evaluations = 0;           // new (not repeated) evaluations this round
  long failures = 0;
};

// The abstract core: a response over the scaled unknowns, lower is better;
// non-finite means failed.
using DoeResponse = std::function<double(const std::vector<double>& u)>;

struct DoeProblem {
  std::vector<double> start, lower, upper;  // unknowns
  std::vector<double> half_width;           // per unknown, > 0
  std::vector<std::string> names;           // per unknown (reports, always_include)
};

struct DoeResult {
  DoeTermination termination = DoeTermination::kFailed;
  std::string message;
  std::vector<double> initial_unknowns, final_unknowns;
  double initial_response = 0.0, final_response = 0.0;
  long evaluations = 0;           // distinct points evaluated (repeats reused)
  long repeated = 0;              // design points answered from earlier evaluations
  long failures = 0;
  std::vector<DoeRound> rounds;
  double wall_time = 0.0;         // s
};

// @throws std::invalid_argument for bad options or an inconsistent problem
// (sizes, half widths, start outside the bounds, more than 16 unknowns).
DoeResult RunDoe(const DoeResponse& response, const DoeProblem& problem, const DoeOptions& options);

struct DoeSummary {
  DoeTermination termination = DoeTermination::kFailed;
  std::string message;
  ParameterVector initial;
  ParameterVector final_parameters;
  double initial_rms = 0.0;       // mm, RMS of the displacement residuals
  double final_rms = 0.0;         // mm
  long simulations = 0;           // trial simulations (objective.simulations() delta)
  long evaluations = 0;           // parameter sets evaluated (each simulates every trial)
  long failures = 0;              // failed evaluations (penalised)
  std::vector<DoeRound> rounds;
  double wall_time = 0.0;         // s
  DoeSummary(const ParameterVector& p) : initial(p), final_parameters(p) {}
};

// The thesis's DOE on a specimen objective from `start` (its free unknowns
// are the factors; iDisps linear, the rest log-scaled). Response: the RMS of
// all displacement residuals (mm) of the objective's trials.
// @throws std::invalid_argument as RunDoe, or when start's iDisp count differs
// from the objective's trial count.
DoeSummary RunThesisDoe(const SpecimenObjective& objective, const ParameterVector& start,
                        const DoeOptions& options);

}  // namespace tessera
