#pragma once
// The contact stiffness that puts an indentation's final depth where the
// experiment measured it (thesis 3.3, "Cartilage Model": the test is there
// to "establish baseline values for the contact parameters when modeling
// cartilage"; Table 11 gives one depth per site, at the end of its ramp).
//
// With one measured depth per trial only the stiffness k of Eq. 4's law
// k d^e can be fitted; the exponent e (and the damping) stay as given: a
// curve of depths would be needed to separate e from k. Fitted: u = ln k
// (k in N/m^e), bounded to [ln k_min, ln k_max], by Ceres (Levenberg-
// Marquardt, central differences in u) on the one residual
//     r(u) = (delta_end(u) - delta_measured) / delta_measured,
// delta_end the depth at the end of the profile (fixtures/indentation_rig.h).
// A simulation that fails or leaves the model's range makes the
// evaluation fail, which Ceres takes as an unsuccessful step.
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
  // N/m^e bounds of k (SI; e the rig's exponent): 1e-3 to 1e6 N/mm^e at
  // e = 2.25 are about 5.6e3 and 5.6e12 N/m^2.25. Defaults: those at the
  // rig's exponent (0: derived so).
  double stiffness_min = 0.0;
  double stiffness_max = 0.0;
  // Stop when the depth is within this fraction of the measured one
  // (1e-6: far below the depth's own digits, 3 in Table 11), or after
  // max_iterations Ceres iterations.
  double depth_tolerance = 1e-6;
  int max_iterations = 50;
};

enum class IndentationFitTermination { kConverged, kNoConvergence, kFailed };

struct IndentationFitSummary {
  IndentationFitTermination termination = IndentationFitTermination::kFailed;
  std::string message;
  double stiffness = 0.0;       // N/m^e, the fitted k
  double exponent = 0.0;        // e, as given
  double final_depth = 0.0;     // m, at the fitted k
  double measured_depth = 0.0;  // m
  int iterations = 0;
  int simulations = 0;
  double wall_time = 0.0;       // s
  bool ok() const { return termination == IndentationFitTermination::kConverged; }
};

// Starts from rig.contact.stiffness (clamped to the bounds).
// @throws std::invalid_argument for a measured depth outside (0, min(h, R)),
// options out of range or what RunIndentationTrial rejects.
IndentationFitSummary FitContactStiffnessToDepth(const IndentationRig& rig, const LoadProfile& load,
                                                 double measured_depth,
                                                 const IndentationFitOptions& options = {});

const char* IndentationFitTerminationName(IndentationFitTermination t);

}  // namespace tessera
