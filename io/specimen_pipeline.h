#pragma once
// From a specimen description to a ready v-block rig: the meniscus mesh
// (parametric, or an STL file read and repaired), its angular segmentation,
// the circumferential chain of field elements and the fitted v-block.
#include <string>

#include "engine/angular_segmentation.h"
#include "engine/tissue_model.h"
#include "fixtures/specimen.h"
#include "fixtures/vblock_rig.h"

namespace tessera {

struct PreparedSpecimen {
  SpecimenDescription description;
  TriangleMesh mesh;                 // frame M, metres
  AngularSegmentation segmentation;
  TissueModel tissue;
  VBlockRig rig;
};

// @throws std::invalid_argument (bad description, or an unusable geometry
// file: StlFileError), with the specimen's file name in the message.
PreparedSpecimen PrepareSpecimen(const SpecimenDescription& description);

// Everything a batch's run of the specimen would reject as bad input,
// checked before any run starts: every trial's data read and preprocessed
// (a trigger that never fires included) and the geometry built
// (PrepareSpecimen). @throws std::invalid_argument (TrialFileError for a
// bad data file) naming the file.
void CheckSpecimenInputs(const SpecimenDescription& description);

// The named parameter set of the specimen, or, when `name` is a path to a
// YAML file, the set it holds. @throws std::invalid_argument when unknown.
ParameterSet SelectParameterSet(const SpecimenDescription& description,
                                const std::string& name);

}  // namespace tessera
