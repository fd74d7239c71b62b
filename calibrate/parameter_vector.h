#pragma once
// The unknowns of a specimen fit: the 9 stiffnesses, DR and x_l (shared by
// all trials) and one iDisp per fitted trial, with their scaling and bounds.
//
// Scaling: the tissue parameters are positive and span orders of magnitude
// (K_theta 300-6000 N/mm, K_theta_r 2-50 N/mm), so the optimiser sees
// u = ln(p / p_unit), p_unit the parameter's thesis unit (1 N/mm, 1 N*mm/deg,
// 1 s, 1 mm); iDisp is linear, u = iDisp / 1 mm. A step of 1e-3 in u is
// then 0.1 % of any stiffness or 1 um of iDisp.
#include <string>
#include <vector>

#include "fixtures/specimen.h"

namespace tessera {

struct ParameterSpec {
  std::string name;          // FieldElementParameters::Names(), or initial_displacement:<trial>
  std::string unit;          // the thesis's unit, for reports
  double value = 0.0;        // in that unit
  double lower = 0.0;        // bounds, in that unit
  double upper = 0.0;
  bool log_scaled = true;
  bool frozen = false;
};

// The thesis's unit of tissue parameter i (FieldElementParameters::Names()
// order: "N/mm", "N*mm/deg", "mm" for x_l, "s" for DR) and its value per SI
// unit (1e-3 N/mm per N/m, ...): the units of Tables 4-9 and of the
// specimen files. @throws std::out_of_range for i outside [0, kCount).
const char* ThesisUnit(int i);
double ThesisUnitsPerSi(int i);

// Ranges, checked by FitOptions::IsValid: the stiffness factors finite and
// >= 1; 0 < damping_ratio_min <= damping_ratio_max; 0 < toe_min <= toe_max;
// idisp_min <= idisp_max; all finite.
struct ParameterBounds {
  // Tissue stiffnesses: [start / factor_below, start * factor_above]
  // (dimensionless factors).
  double stiffness_factor_below = 100.0;
  double stiffness_factor_above = 30.0;
  double damping_ratio_min = 0.02, damping_ratio_max = 2.0;   // s
  double toe_min = 1e-4, toe_max = 0.5;                        // mm
  double idisp_min = -2.0, idisp_max = 2.0;                    // mm
};

class ParameterVector {
 public:
  // From a start set and the fitted trials' names; `frozen` names parameters
  // (FieldElementParameters::Names(), "initial_displacement" for all iDisps)
  // held at their start values. @throws std::invalid_argument for an unknown
  // name in `frozen` or a start value outside its bounds.
  ParameterVector(const ParameterSet& start, const std::vector<std::string>& trials,
                  const std::vector<std::string>& frozen, const ParameterBounds& bounds);

  const std::vector<ParameterSpec>& specs() const { return specs_; }
  int num_free() const;
  // Optimiser coordinates of the free parameters.
  std::vector<double> FreeUnknowns() const;
  std::vector<double> LowerUnknowns() const;
  std::vector<double> UpperUnknowns() const;
  void SetFreeUnknowns(const double* u);
  // Indices into specs() of the free parameters, in unknown order.
  const std::vector<int>& free_indices() const { return free_; }

  FieldElementParameters Tissue() const;   // SI
  std::vector<double> Idisp() const;       // m, one per trial
  // Rates of Tissue() and Idisp() along free unknown k (SI per unit of
  // u_k): the value itself for a log-scaled tissue parameter (p = p_unit
  // e^u), 1 mm for an iDisp (u = iDisp / 1 mm). The Jacobian's chain rule.
  FieldElementParameters TissueRate(int k) const;
  std::vector<double> IdispRate(int k) const;
  ParameterSet AsParameterSet(int trial) const;
  // The same parameters with every tissue parameter held at its value here:
  // the unknowns left are the free iDisps (none if they are frozen here).
  ParameterVector IdispsOnly() const;
  // The same parameters with every iDisp held at its value here: the
  // unknowns left are the free tissue parameters (calibrate/
  // idisp_projection.h: the iDisps projected out of a fit).
  ParameterVector TissueOnly() const;
  // True when some iDisp is free here.
  bool HasFreeIdisp() const;
  // Sets the parameter named `name` (specs()[i].name, e.g. "k_theta" or
  // "initial_displacement:<trial>") to `value`, in its unit (specs()[i].
  // unit), frozen or not; its bounds stay. @throws std::invalid_argument for
  // an unknown name or a value outside the bounds.
  void SetValue(const std::string& name, double value);

 private:
  double ToUnknown(const ParameterSpec& s, double v) const;
  double FromUnknown(const ParameterSpec& s, double u) const;
  std::vector<ParameterSpec> specs_;  // 11 tissue, then one iDisp per trial
  std::vector<int> free_;
};

}  // namespace tessera
