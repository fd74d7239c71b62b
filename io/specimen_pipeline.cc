#include "io/specimen_pipeline.h"

#include <cmath>
#include <stdexcept>

#include "engine/parametric_meniscus.h"
#include "io/stl_reader.h"
#include "io/trial_data.h"

namespace tessera {

namespace {

// Runs one stage of the preparation; an std::invalid_argument it throws (the
// engine's checks of what the loader's ranges let through, e.g. a radial
// width beyond the centre-line's curvature, or cells too wide for the
// v-block's fit) comes back naming the specimen's file and the YAML section
// of that stage. StlFileError keeps its type (and the STL file's name).
template <typename Stage>
void Run(const SpecimenDescription& d, const char* section, Stage stage) {
  try {
    stage();
  } catch (const StlFileError& e) {
    throw StlFileError(d.source_file + ": " + section + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(d.source_file + ": " + section + ": cannot build the specimen: " + e.what());
  }
}

}  // namespace

PreparedSpecimen PrepareSpecimen(const SpecimenDescription& d) {
  PreparedSpecimen p;
  p.description = d;
  if (!d.parametric && !d.stl) throw std::invalid_argument(d.source_file + ": specimen has no geometry");
  Run(d, "geometry", [&] { p.mesh = d.parametric ? MakeParametricMeniscusMesh(*d.parametric) : LoadStlMeniscus(*d.stl); });
  AngularSegmentationOptions seg;
  seg.cell_angle = d.segmentation.cell_angle;
  seg.center_offset = d.segmentation.center_offset;
  seg.density = d.segmentation.density;
  if (d.segmentation.start_angle) seg.start_angle = *d.segmentation.start_angle;
  Run(d, "segmentation", [&] {
    p.segmentation = SegmentAngularly(p.mesh, seg);
    p.tissue = BuildCircumferentialChain(p.segmentation);
  });
  Run(d, "vblock", [&] { p.rig = MakeVBlockRig(d, p.tissue); });
  return p;
}

ParameterSet SelectParameterSet(const SpecimenDescription& d, const std::string& name) {
  const auto it = d.parameter_sets.find(name);
  if (it == d.parameter_sets.end()) {
    std::string known;
    for (const auto& kv : d.parameter_sets) known += (known.empty() ? "" : ", ") + kv.first;
    throw std::invalid_argument(d.source_file + ": no parameter set '" + name +
                                "' (known: " + known + ")");
  }
  return it->second;
}

void CheckSpecimenInputs(const SpecimenDescription& d) {
  for (const TrialDescription& t : d.trials)
    if (t.data) {
      const MeasuredTrial m = LoadMeasuredTrial(*t.data);
      if (!m.trial.summary.ok()) throw std::invalid_argument(t.data->file + ": " + m.trial.summary.message);
    }
  PrepareSpecimen(d);
}

}  // namespace tessera
