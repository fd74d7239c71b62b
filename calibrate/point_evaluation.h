#pragma once
// A specimen's residuals at several points of a fit's scaled unknowns, one
// simulation per (point, trial) pair, the pairs in parallel.
//
// The points are free unknowns of a ParameterVector (as SetFreeUnknowns
// takes them): a finite-difference Jacobian's probes about a point, a
// central-difference covariance's, the profile along a trade-off. Each
// (point, trial) pair is one simulation, and all pairs share the threads,
// so the trials of one point (a joint fit's sines) run side by side as the
// points do.
//
// A pair whose inputs, the tissue parameters and the trial's own iDisp, are
// bit for bit those of the reference point is not simulated again: it gets
// the reference's residuals for that trial, which are the same to the bit
// (a simulation is a function of its inputs: one ODE world each, nothing
// shared, SpecimenObjective). A probe of one trial's iDisp thus simulates
// that trial alone, and the results are those of one
// SpecimenObjective::Evaluate per point, with fewer simulations.
// Units: residuals in mm (simulated - measured), as SpecimenObjective's.
#include <vector>

#include "calibrate/parameter_vector.h"
#include "calibrate/specimen_objective.h"

namespace tessera {

// True when a trial simulated with (a, idisp_a) and with (b, idisp_b) has
// the same inputs, bit for bit (idisp in m).
bool SameTrialInputs(const FieldElementParameters& a, double idisp_a,
                     const FieldElementParameters& b, double idisp_b);

// Fills (*residuals)[p] (objective.num_residuals() each) and (*ok)[p] (1:
// every trial of point p succeeded) for every points[p], `parameters`
// supplying the frozen values and the scaling. reference: the index of the
// point the others are compared with (< 0: none, every pair runs). With
// reference_known, (*residuals)[reference] holds the reference's residuals
// on entry (all its trials succeeded) and it is not simulated. Never throws
// for parameters that make a simulation fail (that point's ok is 0).
// @throws std::invalid_argument for a reference out of range, or a known
// reference whose residuals have the wrong size.
void EvaluateAtPoints(const SpecimenObjective& objective, const ParameterVector& parameters,
                      const std::vector<std::vector<double>>& points, int reference,
                      bool reference_known, int threads,
                      std::vector<std::vector<double>>* residuals, std::vector<char>* ok);

}  // namespace tessera
