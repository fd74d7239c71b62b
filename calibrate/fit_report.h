#pragma once
// Reports of a specimen fit: fit.json (everything in FitSummary, parameters
// in the thesis's units) and the cross-specimen table in the layout of
// thesis Tables 4-8 (CSV and Markdown).
#include <string>
#include <vector>

#include "calibrate/fit.h"
#include "io/json_writer.h"

namespace tessera {

JsonValue FitSummaryToJson(const std::string& specimen, const FitSummary& s);

// The cross-specimen table in the layout of thesis Tables 4-8: one column
// pair (initial, optimized) per specimen; rows: the 11 tissue parameters with
// units, iDisp per fitted trial, then per trial its RMSE, maximum displacement
// and NRMS. Built from per-specimen columns so that a resumed batch can
// assemble it from the columns of specimens fitted earlier.
struct FitTableColumn {
  std::string specimen;
  std::vector<std::string> labels, initial, optimized;
};
FitTableColumn MakeFitTableColumn(const std::string& specimen, const FitSummary& s);
// Tab-separated text: a line per row "label<TAB>initial<TAB>optimized".
std::string FitTableColumnToText(const FitTableColumn& c);

// The fit's convergence history, one line per Ceres iteration of every start:
// "start iteration accepted cost_mm2 rmse_mm simulations tangent_simulations
// simulation_equivalents coarse_simulations coarse" (tab-separated, with a
// header; accepted 1 or 0 (a rejected step's cost is its candidate's); rmse
// over the fit trials' residuals; simulations at the fit's time step since
// the fit began, how many of them carried tangents, their cost in plain
// simulations: the plain ones, each tangent one weighted by
// kTangentSimulationWeight (a fixed weight, so that the history of a given
// build and input does not depend on the machine's speed; the fit's
// measured ratio is fit.json's tangent_cost_ratio), each coarse-pass one by
// its measured coarse_cost_ratio; the coarse-pass simulations so far; coarse 1 where the
// iteration was a coarse pass's, whose cost is the coarse model's).
std::string FitHistoryTsv(const FitSummary& s);
// A simulation with tangents of all 12 free parameters in plain
// simulations: the upper end of the measured wall-time ratios (1.65 on the
// 2R lateral narrow sine, session 9; 1.74-2.00 in the shipped fits at the
// default step, session 16), so that comparisons never favour tangents.
constexpr double kTangentSimulationWeight = 2.0;
// From such a text: the simulations after which the RMSE of an accepted
// point of a fine pass (not a coarse one's) first reached `rmse_mm` or less
// (simulations -1 when it never did); histories without the tangent or
// coarse columns count none.
struct SimulationsReached {
  long simulations = -1;
  long tangent_simulations = 0;
  long coarse_simulations = 0;
  double equivalents = -1.0;  // plain-simulation equivalents
};
SimulationsReached SimulationsToReach(const std::string& history_tsv, double rmse_mm);
FitTableColumn FitTableColumnFromText(const std::string& specimen, const std::string& text);
std::string FitTableCsv(const std::vector<FitTableColumn>& columns);
std::string FitTableMarkdown(const std::vector<FitTableColumn>& columns);

const char* FitTerminationName(FitTermination t);

// A number for a report cell: 4 significant digits (%.4g).
std::string FormatCell(double v);  // "-" when not finite

// Whether a cost Ceres reports is a candidate whose simulation failed (it
// holds such a candidate at the largest double): history.tsv and the
// progress line say "failed" for it.
inline bool IsFailedCandidateCost(double cost) { return !(cost < 1e300); }

}  // namespace tessera
