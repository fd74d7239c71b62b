#pragma once
// Nominal parameter sets across specimens (thesis Table 9) and every
// specimen rerun with each of them (Table 10). The 9 stiffnesses and DR get
// nominal values: the mean, the median and the average of the two; x_l and
// iDisp do not (5.2.1: x_l depends on the segmentation, iDisp compensates the
// mounting), so each specimen keeps its own fitted x_l and iDisp.
#include <string>
#include <vector>

#include "engine/field_element_parameters.h"

namespace tessera {

struct NominalSets {
  // Every parameter, x_l and DR included, takes each statistic over the
  // sets (x_l is not nominal in the thesis: callers apply WithOwnToe).
  FieldElementParameters mean, median, average;
  int specimens = 0;
};

// @throws std::invalid_argument for an empty list.
NominalSets ComputeNominalSets(const std::vector<FieldElementParameters>& optimized);

// The set `nominal` with the specimen's own toe half-length.
FieldElementParameters WithOwnToe(const FieldElementParameters& nominal,
                                  const FieldElementParameters& own);

}  // namespace tessera
