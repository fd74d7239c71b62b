#include "io/indentation_yaml.h"

#include <set>

#include "engine/units.h"
#include "io/yaml_map_reader.h"

namespace tessera {
namespace {

using namespace yaml_reader;
namespace u = units;

// [1, 1e5] kg/m^3 as the meniscus's segmentation (io/specimen_yaml.cc).
const Range kDensityRange = Between(1, false, 1e5, false);

void ReadLayer(const MapReader& top, IndentationRig* rig) {
  if (!top.Has("layer")) top.Missing("layer", " (the cartilage layer: thickness_mm at least)");
  const CartilageGridGeometry d;
  const MapReader r =
      top.Sub("layer", {"thickness_mm", "piece_size_mm", "patch_radius_mm", "density_kg_per_m3"});
  CartilageGridGeometry& g = rig->grid;
  g.thickness = u::MmToM(r.Number("thickness_mm", Between(0, true, 100, false), "mm"));
  g.piece_size = u::MmToM(r.Number("piece_size_mm", u::MToMm(d.piece_size), Between(0, true, 10, false), "mm"));
  g.patch_radius =
      u::MmToM(r.Number("patch_radius_mm", u::MToMm(d.patch_radius), Between(0, false, 100, false), "mm"));
  // The grid's own bound (engine/cartilage_grid.h), here with the key.
  if (!(g.patch_radius / g.piece_size <= kMaxPatchRadiusOverPieceSize))
    r.OutOfRange(r.Has("patch_radius_mm") ? "patch_radius_mm" : "piece_size_mm",
                 "patch_radius_mm / piece_size_mm must be at most " + Num(kMaxPatchRadiusOverPieceSize) +
                     " (about 3e5 pieces)");
  g.density = r.Number("density_kg_per_m3", d.density, kDensityRange, "kg/m^3");  // already SI
}

void ReadIndenter(const MapReader& top, IndentationRig* rig) {
  if (!top.Has("indenter")) top.Missing("indenter", " (radius_mm at least)");
  const IndentationRig d;
  const MapReader r = top.Sub("indenter", {"radius_mm", "moving_mass_g"});
  rig->indenter_radius = u::MmToM(r.Number("radius_mm", Between(0, true, 1000, false), "mm"));
  rig->moving_mass =
      u::kKilogramPerGram * r.Number("moving_mass_g", d.moving_mass / u::kKilogramPerGram, Positive(), "g");
}

// The contact law: Table 1's without friction by default (IndentationRig::
// FrictionlessTable1Law; ContactParameters' defaults are Table 1's).
PenaltyContactLaw ReadIndenterContact(const MapReader& top) {
  ContactParameters d;
  d.mu_static = 0.0;
  d.mu_dynamic = 0.0;
  return ToPenaltyContactLaw(ReadContactSection(top, d));
}

void ReadBond(const Context& c, const MapReader& top, IndentationRig* rig) {
  if (!top.Has("bond")) return;  // the pieces fixed to the bone (the thesis's model)
  std::vector<std::string> allowed;
  for (const ParameterKey& k : ParameterKeys()) allowed.push_back(k.key);
  const MapReader r = top.Sub("bond", allowed);
  // Missing keys: the field element's defaults (the thesis's initial set).
  const FieldElementParameters p = ReadTissueKeys(r, FieldElementParameters());
  std::string error;
  if (!p.IsValid(&error)) Fail(c, top.KeyMark("bond"), top.PathOf("bond"), "out of range: " + error);
  rig->bond = p;
}

void ReadTrials(const Context& c, const MapReader& top, IndentationSiteDescription* out) {
  if (!top.Has("trials")) top.Missing("trials", " (a list with at least one trial)");
  const YAML::Node list = top.Value("trials");
  if (!list.IsSequence())
    Fail(c, top.ValueMark("trials"), top.PathOf("trials"),
         "wrong type: expected a list of trials, got " + DescribeNode(list));
  if (list.size() == 0)
    Fail(c, top.ValueMark("trials"), top.PathOf("trials"), "out of range: the list of trials is empty");
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string path = top.PathOf("trials") + "[" + std::to_string(i) + "]";
    const MapReader r(c, list[i], MapReader::Mark(list[i], top.ValueMark("trials")), path,
                      {"name", "load", "thesis_depth_mm"});
    IndentationTrialDescription t;
    t.name = r.FileName("name");
    if (!names.insert(t.name).second) r.OutOfRange("name", "trial '" + t.name + "' given twice");
    t.load = ReadLoad(c, r);
    // An indentation pushes: a recorded command must not pull (a sine's
    // minimum and a ramp's preload are >= 0 by the load's own ranges).
    for (size_t k = 0; k < t.load.forces.size(); ++k)
      if (!(t.load.forces[k] >= 0.0))
        Fail(c, r.ValueMark("load"), r.PathOf("load") + ".forces_N[" + std::to_string(k) + "]",
             "out of range: an indentation's force must be >= 0, got " + Num(t.load.forces[k]) + " N");
    if (auto d = r.OptionalNumber("thesis_depth_mm", Positive(), "mm")) {
      // The model's range (fixtures/indentation_rig.h): above the bone and
      // with the sphere's centre above the surface.
      if (!(u::MmToM(*d) < out->rig.DepthLimit()))
        r.OutOfRange("thesis_depth_mm", "must be below both the layer's thickness and the indenter's radius");
      t.thesis_depth = u::MmToM(*d);
    }
    out->trials.push_back(std::move(t));
  }
}

}  // namespace

IndentationSiteDescription ParseIndentationSiteYaml(const std::string& text,
                                                    const std::string& source_name) {
  Context c;
  c.source = source_name;
  const YAML::Node root = LoadRoot(c, text);
  const MapReader top(c, root, MapReader::Mark(root, YAML::Mark()), "",
                      {"schema_version", "site", "knee", "side", "layer", "indenter", "contact", "bond",
                       "trials"});
  RequireSchemaVersion(top);
  IndentationSiteDescription out;
  out.source_file = source_name;
  out.name = top.FileName("site");
  if (auto knee = top.OptionalString("knee")) out.knee = *knee;
  if (!top.Has("side")) top.Missing("side", " (medial or lateral)");
  out.side = top.Enum("side", {"medial", "lateral"}) == 0 ? MeniscusSide::kMedial : MeniscusSide::kLateral;
  ReadLayer(top, &out.rig);
  ReadIndenter(top, &out.rig);
  out.rig.contact = ReadIndenterContact(top);
  ReadBond(c, top, &out.rig);
  ReadTrials(c, top, &out);
  return out;
}

IndentationSiteDescription LoadIndentationSiteYaml(const std::string& path) {
  return ParseIndentationSiteYaml(ReadWholeFile(path), path);
}

}  // namespace tessera
