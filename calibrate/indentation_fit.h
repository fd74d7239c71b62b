#pragma once
// The contact stiffness that puts an indentation's final depth where the
// experiment measured it (thesis 3.3, "Cartilage Model": the test is there
// to "establish baseline values for the contact parameters when modeling
// cartilage"; Table 11 gives one depth per site, at the end of its ramp).
//
// With one measured depth per trial only the stiffness k of Eq. 4's law
// k d^e can be fitted; the exponent e (and the damping) stay as given: a
// curve of depths would be needed to separate e from k.
//
// Method: a bracketed root find on u = ln k (k in N/m^e) of
//     f(u) = ln(delta_end(u) / delta_measured),
// delta_end the depth at the end of the profile (IndentationSummary::
// end_depth, fixtures/indentation_rig.h: the last step, whether or not the
// profile's duration is a multiple of the output period).
// The depth falls as k grows (near the answer f is close to linear in u,
// slope -1/(e + 1), from F ~ k delta^(e + 1)), and a run that leaves the
// model's range or fails counts as too soft (its depth reached the bone or
// beyond). From the start (rig.contact.stiffness clamped to the bounds) u
// steps by kBracketStep (ln units) towards the answer until the sign of f
// changes or a bound is reached; then false position with the Illinois
// modification (bisection where an end has no depth) until |delta_end /
// delta_measured - 1| <= depth_tolerance. Ceres is not used: for one
// monotone unknown a bracket is the robust method (a least-squares
// minimizer's failed start or difference step ends its solve at the start).
//
// For pieces fixed to the bone the answer is known in closed form (tests/
// calibrate/indentation_fit_test.cc): at rest, k = P / sum_i d_i^e (R -
// delta) / (R - d_i) at the measured depth.
#include <string>

#include "fixtures/indentation_rig.h"
#include "fixtures/specimen.h"

namespace tessera {

struct IndentationFitOptions {
  IndentationOptions simulation;  // the runs' options (fixtures/indentation_rig.h)
  // Bounds of k in N/mm^e (the site file's unit; e the rig's exponent).
  // 1e-3 to 1e6: Table 1's 5000 and cartilage's tens lie well inside.
  double stiffness_min_N_per_mm_pow = 1e-3;
  double stiffness_max_N_per_mm_pow = 1e6;
  // Stop when the depth is within this fraction of the measured one
  // (1e-6: far below the depth's own digits, 3 in Table 11), or after
  // max_simulations runs.
  double depth_tolerance = 1e-6;
  int max_simulations = 80;
};

enum class IndentationFitTermination {
  kConverged,      // within depth_tolerance
  kOutOfBounds,    // the answer lies beyond a stiffness bound
  kNoConvergence,  // max_simulations reached
};

struct IndentationFitSummary {
  IndentationFitTermination termination = IndentationFitTermination::kNoConvergence;
  // Why it stopped; a fit that did not converge after runs that did not
  // complete adds how many and the last one's k and message (e.g. "a piece
  // on the grid's edge came into contact ...": a patch too small for every
  // k tried reads as that, not only as a bound).
  std::string message;
  double start_stiffness = 0.0;  // N/m^e, the start after clamping to the bounds
  double stiffness = 0.0;        // N/m^e: the answer, or the best run found
  double exponent = 0.0;         // e, as given
  // m, of the run at `stiffness`; NaN when no run completed.
  double final_depth = 0.0;
  double measured_depth = 0.0;   // m
  int simulations = 0;
  double wall_time = 0.0;        // s
  bool ok() const { return termination == IndentationFitTermination::kConverged; }
};

// @throws std::invalid_argument for a measured depth outside (0, min(h, R)),
// a profile that ends at no load, options out of range, or what
// RunIndentationTrial rejects (checked before the first run:
// ValidateIndentationTrial).
IndentationFitSummary FitContactStiffnessToDepth(const IndentationRig& rig, const LoadProfile& load,
                                                 double measured_depth,
                                                 const IndentationFitOptions& options = {});

const char* IndentationFitTerminationName(IndentationFitTermination t);

}  // namespace tessera
