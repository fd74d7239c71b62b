#include "io/specimen_yaml.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "engine/units.h"
#include "io/atomic_file.h"
#include "io/trial_csv.h"
#include "io/trial_data.h"
#include "io/yaml_file.h"
#include "io/yaml_map_reader.h"

namespace tessera {

namespace fs = std::filesystem;

namespace {

std::string FormatMessage(const std::string& file, int line, int column, const std::string& key,
                          const std::string& what) {
  std::ostringstream s;
  s << file << ":" << line << ":" << column << ": key '" << key << "': " << what;
  return s.str();
}

}  // namespace

SpecimenYamlError::SpecimenYamlError(std::string file, int line, int column, std::string key,
                                     std::string what)
    : std::invalid_argument(FormatMessage(file, line, column, key, what)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)),
      reason_(std::move(what)) {}

namespace {

namespace u = units;


// The thesis's "Initial" column (Tables 4-7), in the file's units. The
// "initial" parameter set defaults to these; every other set inherits from
// "initial" key by key.
struct ThesisInitial {
  static constexpr double k_theta = 408;      // N/mm
  static constexpr double k_theta_r = 52.5;   // N/mm
  static constexpr double k_theta_z = 55;     // N/mm
  static constexpr double k_r = 282;          // N/mm
  static constexpr double k_rz = 50.25;       // N/mm
  static constexpr double k_z = 330;          // N/mm
  static constexpr double t_theta = 46.25;    // N*mm/deg
  static constexpr double t_r = 39.75;        // N*mm/deg
  static constexpr double t_z = 46.75;        // N*mm/deg
  static constexpr double toe = 0.01;         // mm (x_l)
  static constexpr double damping = 0.4;      // s (DR)
  static constexpr double idisp = -0.1;       // mm (iDisp)
};

using namespace yaml_reader;  // the common reader (io/yaml_map_reader.h)

// ---------------------------------------------------------------------------
// Sections.

ParametricMeniscus ReadParametric(const MapReader& g) {
  const ParametricMeniscus d;
  MapReader r = g.Sub("parametric", {"centerline_semi_axis_x_mm", "centerline_semi_axis_y_mm", "arc_span_deg",
                                     "radial_width_mm", "height_periphery_mm", "height_inner_mm",
                                     "sweep_divisions"});
  ParametricMeniscus p;
  p.centerline_semi_axis_x = u::MmToM(r.Number("centerline_semi_axis_x_mm", u::MToMm(d.centerline_semi_axis_x), Positive(), "mm"));
  p.centerline_semi_axis_y = u::MmToM(r.Number("centerline_semi_axis_y_mm", u::MToMm(d.centerline_semi_axis_y), Positive(), "mm"));
  p.arc_span = u::DegToRad(r.Number("arc_span_deg", u::RadToDeg(d.arc_span), Between(0, true, 360, true), "deg"));
  p.radial_width = u::MmToM(r.Number("radial_width_mm", u::MToMm(d.radial_width), Positive(), "mm"));
  p.height_periphery = u::MmToM(r.Number("height_periphery_mm", u::MToMm(d.height_periphery), Positive(), "mm"));
  const double inner_mm = r.Number("height_inner_mm", u::MToMm(d.height_inner), Positive(), "mm");
  if (inner_mm > u::MToMm(p.height_periphery)) {
    if (r.Has("height_inner_mm")) {
      r.OutOfRange("height_inner_mm", "must be <= height_periphery_mm (" + Num(u::MToMm(p.height_periphery)) + " mm), got " + Num(inner_mm) + " mm");
    }
    r.OutOfRange("height_periphery_mm", "must be >= height_inner_mm (" + Num(inner_mm) + " mm)");
  }
  p.height_inner = u::MmToM(inner_mm);
  p.sweep_divisions = r.Integer("sweep_divisions", d.sweep_divisions, 2, 100000);
  return p;
}

Eigen::Matrix3d RotationFromDegrees(const std::vector<double>& rxyz) {
  // Rotations about the fixed x, then y, then z axes: R = Rz * Ry * Rx.
  return (Eigen::AngleAxisd(u::DegToRad(rxyz[2]), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(u::DegToRad(rxyz[1]), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(u::DegToRad(rxyz[0]), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

StlMeniscus ReadStl(const Context& c, const MapReader& g) {
  const StlMeniscus d;
  MapReader r = g.Sub("stl", {"file", "unit", "scale", "rotation_deg", "translation_mm", "center_on_com"});
  StlMeniscus s;
  s.path = ResolveExistingFile(c, r, "file");
  if (!r.Has("unit")) r.Missing("unit", " (mm or m: the length unit of the STL file's coordinates)");
  s.metres_per_unit = r.Enum("unit", {"mm", "m"}) == 0 ? u::kMetrePerMillimetre : 1.0;
  s.scale = r.Number("scale", d.scale, Positive(), "");
  if (auto rot = r.OptionalNumbers("rotation_deg", 3, AnyFinite(), "deg")) s.rotation = RotationFromDegrees(*rot);
  if (auto t = r.OptionalNumbers("translation_mm", 3, AnyFinite(), "mm")) {
    s.translation = Eigen::Vector3d(u::MmToM((*t)[0]), u::MmToM((*t)[1]), u::MmToM((*t)[2]));
  }
  s.center_on_com = r.Bool("center_on_com", d.center_on_com);
  return s;
}

void ReadGeometry(const Context& c, const MapReader& top, SpecimenDescription* out) {
  if (!top.Has("geometry")) top.Missing("geometry", " (give geometry: {parametric: {...}} or geometry: {stl: {...}})");
  MapReader g(c, top.Value("geometry"), top.KeyMark("geometry"), "geometry", {"parametric", "stl"});
  if (top.Value("geometry").IsNull() || (!g.Has("parametric") && !g.Has("stl"))) {
    Fail(c, top.KeyMark("geometry"), "geometry", "missing required key: one of 'parametric' or 'stl'");
  }
  if (g.Has("parametric") && g.Has("stl")) {
    Fail(c, g.KeyMark("stl"), "geometry.stl", "out of range: give exactly one of 'parametric' or 'stl', not both");
  }
  if (g.Has("parametric")) out->parametric = ReadParametric(g);
  if (g.Has("stl")) out->stl = ReadStl(c, g);
}

SegmentationOptions ReadSegmentation(const MapReader& top) {
  const SegmentationOptions d;
  MapReader r = top.Sub("segmentation", {"cell_angle_deg", "center_offset_mm", "start_angle_deg", "density_kg_per_m3"});
  SegmentationOptions s;
  s.cell_angle = u::DegToRad(r.Number("cell_angle_deg", u::RadToDeg(d.cell_angle), Between(0, true, 90, false), "deg"));
  if (auto off = r.OptionalNumbers("center_offset_mm", 2, AnyFinite(), "mm")) {
    s.center_offset = Eigen::Vector2d(u::MmToM((*off)[0]), u::MmToM((*off)[1]));
  }
  if (auto a = r.OptionalNumber("start_angle_deg", Between(-360, false, 360, false), "deg")) s.start_angle = u::DegToRad(*a);
  // [1, 1e5] kg/m^3: tissues are about 1000-1200; far lighter segments
  // (1e-6 kg/m^3) leave the step matrix singular in rounding, far heavier
  // ones (1e200) abort ODE.
  s.density = r.Number("density_kg_per_m3", d.density, Between(1, false, 1e5, false), "kg/m^3");  // already SI
  return s;
}


VBlockDescription ReadVBlock(const MapReader& top) {
  const VBlockDescription d;
  MapReader r = top.Sub("vblock", {"width", "support_width_mm", "thickness_mm", "v_half_angle_deg", "v_mouth_height_mm",
                                   "nadir_slot_width_mm", "clearance_mm", "moving_mass_g", "edge_end_above_horns_mm"});
  VBlockDescription v;
  v.width = d.width;
  if (r.Has("width")) v.width = r.Enum("width", {"narrow", "wide"}) == 0 ? VBlockWidth::kNarrow : VBlockWidth::kWide;
  // "6 or 12 mm wide" (3.1.2): the default reading is the block's axial
  // thickness (docs/vblock.md); the supporting chord is 12 mm for both.
  const double default_thickness_mm = v.width == VBlockWidth::kNarrow ? 6.0 : 12.0;
  v.support_width = u::MmToM(r.Number("support_width_mm", u::MToMm(d.support_width), Positive(), "mm"));
  v.thickness = u::MmToM(r.Number("thickness_mm", default_thickness_mm, Positive(), "mm"));
  // The V's half-angle below 85 deg: VBlock's own check is half_angle < 1.5
  // rad (85.9 deg), where the flanks' depth D = h / (2 tan(alpha)) has
  // shrunk to 3.5 % of the mouth height.
  v.v_half_angle = u::DegToRad(r.Number("v_half_angle_deg", u::RadToDeg(d.v_half_angle), Between(0, true, 85, false), "deg"));
  v.v_mouth_height = u::MmToM(r.Number("v_mouth_height_mm", u::MToMm(d.v_mouth_height), Positive(), "mm"));
  v.nadir_slot_width = u::MmToM(r.Number("nadir_slot_width_mm", u::MToMm(d.nadir_slot_width), NonNegative(), "mm"));
  // The V is cut into the block's face: it must fit in the thickness, and the
  // removed nadir slice must leave some flank.
  const double mouth_mm = u::MToMm(v.v_mouth_height);
  if (!(v.thickness >= v.v_mouth_height)) {
    const std::string what = "thickness_mm (" + Num(u::MToMm(v.thickness)) + ") must be >= v_mouth_height_mm (" +
                             Num(mouth_mm) + ")";
    r.OutOfRange(r.Has("thickness_mm") ? "thickness_mm" : "v_mouth_height_mm", what);
  }
  if (!(v.nadir_slot_width < v.v_mouth_height)) {
    const std::string what = "nadir_slot_width_mm (" + Num(u::MToMm(v.nadir_slot_width)) +
                             ") must be < v_mouth_height_mm (" + Num(mouth_mm) + ")";
    r.OutOfRange(r.Has("nadir_slot_width_mm") ? "nadir_slot_width_mm" : "v_mouth_height_mm", what);
  }
  v.clearance = u::MmToM(r.Number("clearance_mm", u::MToMm(d.clearance), Between(0, false, 1, false), "mm"));
  v.moving_mass = u::kKilogramPerGram * r.Number("moving_mass_g", d.moving_mass / u::kKilogramPerGram, Positive(), "g");
  v.edge_end_above_horns = u::MmToM(r.Number("edge_end_above_horns_mm", u::MToMm(d.edge_end_above_horns), NonNegative(), "mm"));
  return v;
}

ViseDescription ReadVise(const MapReader& top) {
  const ViseDescription d;
  MapReader r = top.Sub("vise", {"mu_static", "mu_dynamic", "friction_arm_mm", "transition_velocity_rad_per_s"});
  ViseDescription v;
  v.mu_static = r.Number("mu_static", d.mu_static, NonNegative(), "");
  v.mu_dynamic = r.Number("mu_dynamic", d.mu_dynamic, NonNegative(), "");
  if (v.mu_dynamic > v.mu_static) {
    const std::string what = "mu_dynamic (" + Num(v.mu_dynamic) + ") must be <= mu_static (" + Num(v.mu_static) + ")";
    r.OutOfRange(r.Has("mu_dynamic") ? "mu_dynamic" : "mu_static", what);
  }
  v.friction_arm = u::MmToM(r.Number("friction_arm_mm", u::MToMm(d.friction_arm), NonNegative(), "mm"));
  v.transition_velocity = r.Number("transition_velocity_rad_per_s", d.transition_velocity, Positive(), "rad/s");
  return v;
}

AlignmentDescription ReadAlignment(const MapReader& top) {
  const AlignmentDescription d;
  MapReader r = top.Sub("alignment", {"spring_stiffness_N_per_mm", "spring_damping_N_s_per_m", "lowering_increment_mm",
                                      "max_increments", "settle_time_s", "peak_force_N", "residual_force_N"});
  AlignmentDescription a;
  a.spring_stiffness = u::kNewtonPerMetrePerNewtonPerMillimetre *
                       r.Number("spring_stiffness_N_per_mm", d.spring_stiffness / u::kNewtonPerMetrePerNewtonPerMillimetre, NonNegative(), "N/mm");
  a.spring_damping = r.Number("spring_damping_N_s_per_m", d.spring_damping, NonNegative(), "N*s/m");
  a.lowering_increment = u::MmToM(r.Number("lowering_increment_mm", u::MToMm(d.lowering_increment), Positive(), "mm"));
  a.max_increments = r.Integer("max_increments", d.max_increments, 1, 100000);
  // At least the increment's 0.1 s lowering and the criterion's 0.1 s window.
  a.settle_time = r.Number("settle_time_s", d.settle_time, Between(0.2, false, 3600.0, false), "s");
  a.peak_force = r.Number("peak_force_N", d.peak_force, Positive(), "N");
  a.residual_force = r.Number("residual_force_N", d.residual_force, NonNegative(), "N");
  if (!(a.residual_force < a.peak_force)) {
    const std::string what = "residual_force_N (" + Num(a.residual_force) + ") must be < peak_force_N (" + Num(a.peak_force) + ")";
    r.OutOfRange(r.Has("residual_force_N") ? "residual_force_N" : "peak_force_N", what);
  }
  return a;
}

ParameterSet ThesisInitialSet() {
  const std::array<double, FieldElementParameters::kCount> file = {
      ThesisInitial::k_theta, ThesisInitial::k_theta_r, ThesisInitial::k_theta_z, ThesisInitial::k_r,
      ThesisInitial::k_rz,    ThesisInitial::k_z,       ThesisInitial::t_theta,   ThesisInitial::t_r,
      ThesisInitial::t_z,     ThesisInitial::toe,       ThesisInitial::damping};
  std::array<double, FieldElementParameters::kCount> si{};
  for (int i = 0; i < FieldElementParameters::kCount; ++i) si[i] = file[i] * ParameterKeys()[i].si_per_file_unit;
  ParameterSet s;
  s.tissue = FieldElementParameters::FromArray(si);
  s.initial_displacement = u::MmToM(ThesisInitial::idisp);
  return s;
}

ParameterSet ReadParameterSet(const Context& c, const MapReader& sets, const std::string& name, const ParameterSet& base) {
  std::vector<std::string> allowed;
  for (const auto& k : ParameterKeys()) allowed.push_back(k.key);
  allowed.push_back("initial_displacement_mm");
  MapReader r = sets.Sub(name, allowed);
  ParameterSet s;
  s.tissue = ReadTissueKeys(r, base.tissue);
  s.initial_displacement = base.initial_displacement;
  if (r.Has("initial_displacement_mm")) s.initial_displacement = u::MmToM(r.Number("initial_displacement_mm", AnyFinite(), "mm"));
  std::string error;
  if (!s.tissue.IsValid(&error)) Fail(c, sets.KeyMark(name), sets.PathOf(name), "out of range: " + error);
  return s;
}

void ReadParameterSets(const Context& c, const MapReader& top, SpecimenDescription* out) {
  ParameterSet initial = ThesisInitialSet();
  if (!top.Has("parameter_sets")) {
    out->parameter_sets["initial"] = initial;
    return;
  }
  const YAML::Node node = top.Value("parameter_sets");
  if (!node.IsNull() && !node.IsMap()) {
    Fail(c, top.ValueMark("parameter_sets"), "parameter_sets", "wrong type: expected a mapping of named parameter sets, got " + DescribeNode(node));
  }
  std::vector<std::string> names;
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const YAML::Node key = it->first;
      const YAML::Mark m = MapReader::Mark(key, top.KeyMark("parameter_sets"));
      if (!key.IsScalar()) Fail(c, m, "parameter_sets", "wrong type: set names must be plain names, got " + DescribeNode(key));
      const std::string& name = key.Scalar();
      if (name.empty() || !std::all_of(name.begin(), name.end(), [](char ch) { return IsKeyChar(ch, false); })) {
        Fail(c, m, "parameter_sets." + key.Scalar(), "out of range: set names may hold only letters, digits, '_' and '-'");
      }
      names.push_back(key.Scalar());
    }
  }
  const MapReader sets(c, node, top.KeyMark("parameter_sets"), "parameter_sets", names);  // also rejects duplicates
  // "initial" first: the others inherit from it key by key.
  if (sets.Has("initial")) initial = ReadParameterSet(c, sets, "initial", ThesisInitialSet());
  out->parameter_sets["initial"] = initial;
  for (const auto& n : names) {
    if (n != "initial") out->parameter_sets[n] = ReadParameterSet(c, sets, n, initial);
  }
}

// `data: file.csv` (default columns) or a mapping with file, columns and
// preprocessing (specimens/SCHEMA.md).
// Where the file set a data key (TrialDataDescription::locations): its
// relative path `rel` below `data`, at mark m, dotted path `path`.
void RecordLocation(const Context& c, const std::string& rel, const YAML::Mark& m,
                    const std::string& path, TrialDataDescription* d) {
  const bool null = m.is_null() || m.line < 0;
  d->locations[rel] = {c.source, null ? 1 : m.line + 1, null ? 1 : m.column + 1, path};
}

// Every key of `r` that is present, as `prefix` + "." + key.
void RecordKeys(const Context& c, const MapReader& r, const std::string& prefix,
                const std::vector<std::string>& keys, TrialDataDescription* d) {
  for (const std::string& k : keys)
    if (r.Has(k)) RecordLocation(c, prefix.empty() ? k : prefix + "." + k, r.KeyMark(k), r.PathOf(k), d);
}

TrialDataDescription ReadTrialData(const Context& c, const MapReader& trial) {
  TrialDataDescription d;
  const YAML::Node node = trial.Value("data");
  RecordLocation(c, "", trial.KeyMark("data"), trial.PathOf("data"), &d);
  if (node.IsScalar()) {
    d.file = ResolveExistingFile(c, trial, "data");
    return d;
  }
  const MapReader r(c, node, trial.KeyMark("data"), trial.PathOf("data"),
                    {"file", "format", "columns", "preprocessing", "drive"});
  RecordKeys(c, r, "", {"file", "format", "columns", "preprocessing", "drive"}, &d);
  if (!r.Has("file")) r.Missing("file");
  d.file = ResolveExistingFile(c, r, "file");
  if (r.Has("format")) {
    const MapReader f(c, r.Value("format"), r.KeyMark("format"), r.PathOf("format"),
                      {"delimiter", "decimal", "preamble_lines"});
    if (f.Has("delimiter")) d.delimiter = ",;\t"[f.Enum("delimiter", {",", ";", "tab"})];
    if (f.Has("decimal")) d.decimal = ".,"[f.Enum("decimal", {".", ","})];
    if (d.decimal == d.delimiter)
      f.OutOfRange(f.Has("decimal") ? "decimal" : "delimiter",
                   "a decimal comma needs a delimiter other than ',' (';' or tab)");
    d.preamble_lines = f.Integer("preamble_lines", 0, 0, 10000);
  }
  if (r.Has("columns")) {
    const std::vector<std::string> column_keys = {
        "time", "time_unit", "displacement", "displacement_unit", "displacement_sign",
        "load", "load_unit", "load_sign", "command", "command_unit"};
    const MapReader col(c, r.Value("columns"), r.KeyMark("columns"), r.PathOf("columns"), column_keys);
    RecordKeys(c, col, "columns", column_keys, &d);
    auto str = [&](const char* k, std::string* v) {
      if (col.Has(k)) *v = col.String(k);
    };
    auto unit = [&](const char* k, const std::vector<std::string>& choices, std::string* v) {
      if (col.Has(k)) *v = choices[col.Enum(k, choices)];
    };
    str("time", &d.time_column);
    unit("time_unit", {"s", "ms"}, &d.time_unit);
    str("displacement", &d.displacement_column);
    unit("displacement_unit", {"mm", "m", "um"}, &d.displacement_unit);
    str("load", &d.load_column);
    unit("load_unit", {"N", "kN", "lbf"}, &d.load_unit);
    auto sign = [&](const char* k, double* v) {
      if (!col.Has(k)) return;
      const int x = col.Integer(k, 1, -1, 1);
      if (x == 0) col.OutOfRange(k, "must be 1 or -1, got 0");
      *v = x;
    };
    sign("displacement_sign", &d.displacement_sign);
    sign("load_sign", &d.load_sign);
    str("command", &d.command_column);
    unit("command_unit", {"N", "kN", "lbf", "mm", "m", "um"}, &d.command_unit);
    if (!d.command_column.empty() && d.command_unit.empty())
      col.Missing("command_unit", " (the command column needs its unit)");
  }
  if (r.Has("preprocessing")) {
    const std::vector<std::string> preprocessing_keys = {
        "filter", "cutoff_Hz", "trim", "trigger_velocity_mm_per_s", "window_s",
        "ramp_stop_fraction", "skip_after_trigger_s"};
    const MapReader pp(c, r.Value("preprocessing"), r.KeyMark("preprocessing"), r.PathOf("preprocessing"),
                       preprocessing_keys);
    RecordKeys(c, pp, "preprocessing", preprocessing_keys, &d);
    d.filter = pp.Bool("filter", d.filter);
    d.cutoff = pp.Number("cutoff_Hz", d.cutoff, Positive(), "Hz");
    d.trim = pp.Bool("trim", d.trim);
    d.trigger_velocity = u::MmToM(pp.Number("trigger_velocity_mm_per_s", u::MToMm(d.trigger_velocity), Positive(), "mm/s"));
    d.window = pp.Number("window_s", d.window, Positive(), "s");
    d.ramp_stop_fraction = pp.OptionalNumber("ramp_stop_fraction", Between(0.0, true, 1.0, false), "");
    d.skip_after_trigger = pp.Number("skip_after_trigger_s", d.skip_after_trigger, NonNegative(), "s");
  }
  if (r.Has("drive")) {
    d.drive = static_cast<TrialDataDescription::Drive>(
        r.Enum("drive", DriveNames()));
    // The recorded command drives a force-controlled model: a force column.
    if (d.drive == TrialDataDescription::Drive::kRecordedCommand &&
        (d.command_column.empty() || !IsForceUnit(d.command_unit)))
      r.OutOfRange("drive", "recorded_command needs the data's command column in a force unit "
                            "(columns.command and columns.command_unit: N, kN or lbf)");
  }
  return d;
}

void ReadTrials(const Context& c, const MapReader& top, SpecimenDescription* out) {
  if (!top.Has("trials")) return;
  const YAML::Node node = top.Value("trials");
  if (node.IsNull()) return;
  if (!node.IsSequence()) Fail(c, top.ValueMark("trials"), "trials", "wrong type: expected a sequence of trials, got " + DescribeNode(node));
  std::map<std::string, int> seen;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string path = "trials[" + std::to_string(i) + "]";
    const YAML::Node item = node[i];
    const YAML::Mark m = MapReader::Mark(item, top.ValueMark("trials"));
    if (!item.IsMap()) Fail(c, m, path, "wrong type: expected a mapping, got " + DescribeNode(item));
    const MapReader r(c, item, m, path, {"name", "role", "load", "initial_displacement_mm", "data"});
    TrialDescription t;
    t.name = r.FileName("name");
    if (seen.count(t.name) != 0) {
      r.OutOfRange("name", "trial name '" + t.name + "' is already used by trials[" + std::to_string(seen[t.name]) + "]");
    }
    seen[t.name] = static_cast<int>(i);
    if (!r.Has("role")) r.Missing("role", " (fit or validate)");
    t.role = r.Enum("role", {"fit", "validate"}) == 0 ? "fit" : "validate";
    t.load = ReadLoad(c, r);
    if (auto idisp = r.OptionalNumber("initial_displacement_mm", AnyFinite(), "mm")) t.initial_displacement = u::MmToM(*idisp);
    if (r.Has("data")) t.data = ReadTrialData(c, r);
    out->trials.push_back(std::move(t));
  }
}

}  // namespace

SpecimenDescription ParseSpecimenYaml(const std::string& text, const std::string& source_name,
                                      const std::string& base_dir) {
  Context c;
  c.source = source_name;
  std::error_code ec;
  c.base_dir = fs::absolute(base_dir.empty() ? fs::path(".") : fs::path(base_dir), ec).lexically_normal();

  const YAML::Node root = LoadRoot(c, text);
  const MapReader top(c, root, MapReader::Mark(root, YAML::Mark()), "",
                      {"schema_version", "specimen", "knee", "side", "synthetic", "manifest", "geometry", "segmentation",
                       "contact", "vblock", "vise", "alignment", "parameter_sets", "trials"});
  RequireSchemaVersion(top);

  SpecimenDescription out;
  out.source_file = source_name;
  out.name = top.FileName("specimen");
  out.knee = top.String("knee");
  if (!top.Has("side")) top.Missing("side", " (medial or lateral)");
  out.side = top.Enum("side", {"medial", "lateral"}) == 0 ? MeniscusSide::kMedial : MeniscusSide::kLateral;
  out.synthetic = top.Bool("synthetic", false);
  if (out.synthetic) {
    if (!top.Has("manifest")) top.Missing("manifest", " (synthetic: true needs the manifest the files came from)");
  } else if (top.Has("manifest")) {
    top.OutOfRange("manifest", "manifest is only allowed with synthetic: true");
  }
  if (top.Has("manifest")) {
    fs::path p(top.String("manifest"));
    if (p.is_relative()) p = c.base_dir / p;
    out.manifest = p.lexically_normal().string();
  }
  ReadGeometry(c, top, &out);
  out.segmentation = ReadSegmentation(top);
  out.contact = ReadContactSection(top, ContactParameters());
  out.vblock = ReadVBlock(top);
  out.vise = ReadVise(top);
  out.alignment = ReadAlignment(top);
  ReadParameterSets(c, top, &out);
  ReadTrials(c, top, &out);
  return out;
}


ParameterSetFile ParseParameterSetYaml(const std::string& text, const std::string& source_name,
                                       const SpecimenDescription& specimen) {
  Context c;
  c.source = source_name;
  const YAML::Node root = LoadRoot(c, text);
  const MapReader top(c, root, MapReader::Mark(root, YAML::Mark()), "",
                      {"schema_version", "specimen", "parameters", "trials"});
  RequireSchemaVersion(top);
  ParameterSetFile out;
  out.source_file = source_name;
  if (auto name = top.OptionalString("specimen")) out.specimen = *name;
  if (!top.Has("parameters")) top.Missing("parameters", " (a parameter set in the parameter_sets keys)");
  const auto base = specimen.parameter_sets.find("initial");
  out.set = ReadParameterSet(c, top, "parameters",
                             base == specimen.parameter_sets.end() ? ThesisInitialSet() : base->second);
  if (top.Has("trials")) {
    std::vector<std::string> names;
    for (const TrialDescription& t : specimen.trials) names.push_back(t.name);
    // Every trial listed must be one of the specimen's (a misspelt name
    // would otherwise silently fall back to the set's iDisp).
    const MapReader trials = top.Sub("trials", names);
    for (const std::string& n : names) {
      if (!trials.Has(n)) continue;
      const MapReader t = trials.Sub(n, {"initial_displacement_mm"});
      out.trial_initial_displacement[n] = u::MmToM(t.Number("initial_displacement_mm", AnyFinite(), "mm"));
    }
  }
  return out;
}

ParameterSetFile LoadParameterSetYaml(const std::string& path, const SpecimenDescription& specimen) {
  return ParseParameterSetYaml(ReadWholeFile(path), path, specimen);
}

std::string ParameterSetToYaml(const std::string& specimen, const ParameterSet& set,
                               const std::vector<std::string>& trials,
                               const std::vector<double>& trial_initial_displacement,
                               const std::string& comment) {
  std::ostringstream s;
  char buf[160];
  for (size_t start = 0; start < comment.size();) {
    const size_t end = comment.find('\n', start);
    s << "# " << comment.substr(start, end == std::string::npos ? std::string::npos : end - start) << "\n";
    if (end == std::string::npos) break;
    start = end + 1;
  }
  s << "schema_version: " << kSchemaVersion << "\n";
  if (!specimen.empty()) s << "specimen: " << specimen << "\n";
  s << "parameters:\n";
  const auto a = set.tissue.ToArray();
  // %.17g in the file's units: reading back multiplies by the same factor
  // (SI values round-trip to within an ulp).
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    std::snprintf(buf, sizeof(buf), "  %s: %.17g\n", ParameterKeys()[i].key.c_str(),
                  a[i] / ParameterKeys()[i].si_per_file_unit);
    s << buf;
  }
  std::snprintf(buf, sizeof(buf), "  initial_displacement_mm: %.17g\n", u::MToMm(set.initial_displacement));
  s << buf;
  if (!trials.empty()) {
    s << "trials:\n";
    for (size_t t = 0; t < trials.size() && t < trial_initial_displacement.size(); ++t) {
      std::snprintf(buf, sizeof(buf), "    initial_displacement_mm: %.17g\n",
                    u::MToMm(trial_initial_displacement[t]));
      s << "  " << trials[t] << ":\n" << buf;
    }
  }
  return s.str();
}

SpecimenDescription LoadSpecimenYaml(const std::string& path) {
  const std::string text = ReadWholeFile(path);
  const fs::path parent = fs::path(path).parent_path();
  return ParseSpecimenYaml(text, path, parent.string());
}

}  // namespace tessera
