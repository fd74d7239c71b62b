#include "io/yaml_map_reader.h"

#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "engine/units.h"

namespace tessera {
namespace yaml_reader {

namespace fs = std::filesystem;
namespace u = units;

[[noreturn]] void Fail(const Context& c, const YAML::Mark& m, const std::string& key,
                       const std::string& what) {
  const bool null = m.is_null() || m.line < 0;
  throw SpecimenYamlError(c.source, null ? 1 : m.line + 1, null ? 1 : m.column + 1,
                          key.empty() ? "(root)" : key, what);
}

std::string Join(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string DescribeNode(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar:
      return (IsStringScalar(n) ? "the string '" : "'") + n.Scalar() + "'";
    default:
      return "an undefined node";
  }
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

Range AnyFinite() { return Range{}; }
Range Positive() { return Range{0.0, true, kInf, false}; }
Range NonNegative() { return Range{0.0, false, kInf, false}; }
Range Above(double lo) { return Range{lo, true, kInf, false}; }
Range Between(double lo, bool lo_open, double hi, bool hi_open) { return Range{lo, lo_open, hi, hi_open}; }
Range DurationRange() { return Between(0, true, 3600, false); }

double ScalarToDouble(const Context& c, const YAML::Node& n, const YAML::Mark& fallback,
                      const std::string& path) {
  const YAML::Mark m = (n.IsNull() || n.Mark().is_null()) ? fallback : n.Mark();
  if (!n.IsScalar() || IsStringScalar(n)) {
    Fail(c, m, path, "wrong type: expected a number, got " + DescribeNode(n));
  }
  double v = 0.0;
  if (!YAML::convert<double>::decode(n, v)) {
    Fail(c, m, path, "wrong type: expected a number, got " + DescribeNode(n));
  }
  if (!std::isfinite(v)) Fail(c, m, path, "out of range: must be finite, got " + n.Scalar());
  return v;
}

std::string ResolveExistingFile(const Context& c, const MapReader& r, const std::string& k) {
  fs::path p(r.String(k));
  if (p.is_relative()) p = c.base_dir / p;
  p = p.lexically_normal();
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    r.OutOfRange(k, "file '" + p.string() + "' does not exist or is not a regular file");
  }
  std::ifstream probe(p, std::ios::binary);
  if (!probe) r.OutOfRange(k, "file '" + p.string() + "' cannot be read");
  return p.string();
}

bool IsKeyChar(char ch, bool allow_dot) {
  return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' ||
         (allow_dot && ch == '.');
}

// For a syntax error, yaml-cpp knows only the position. Guess the key path
// from the indentation of the block-style lines up to the error line: a line
// `<indent>[- ]<key>:` followed by white space or its end. Hand-written (no
// std::regex: libstdc++'s regex recurses per character and overflows the
// stack on lines of a few ten thousand characters).
std::string GuessKeyPath(const std::string& text, int error_line) {
  std::vector<std::pair<size_t, std::string>> stack;  // (indent, key)
  std::istringstream in(text);
  std::string line;
  for (int i = 0; i <= error_line && std::getline(in, line); ++i) {
    size_t p = 0;
    while (p < line.size() && std::isspace(static_cast<unsigned char>(line[p]))) ++p;
    if (p < line.size() && line[p] == '-' && p + 1 < line.size() &&
        std::isspace(static_cast<unsigned char>(line[p + 1]))) {
      ++p;
      while (p < line.size() && std::isspace(static_cast<unsigned char>(line[p]))) ++p;
    }
    const size_t indent = p, key_begin = p;
    while (p < line.size() && IsKeyChar(line[p], true)) ++p;
    if (p == key_begin) continue;
    const size_t key_end = p;
    while (p < line.size() && std::isspace(static_cast<unsigned char>(line[p]))) ++p;
    if (p >= line.size() || line[p] != ':') continue;
    if (p + 1 < line.size() && !std::isspace(static_cast<unsigned char>(line[p + 1]))) continue;
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    stack.emplace_back(indent, line.substr(key_begin, key_end - key_begin));
  }
  std::string path;
  for (const auto& e : stack) path = Join(path, e.second);
  return path.empty() ? "(root)" : path;
}

std::string ReadWholeFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw SpecimenYamlError(path, 1, 1, "(root)", "cannot read file: is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw SpecimenYamlError(path, 1, 1, "(root)", std::string("cannot read file: ") + std::strerror(errno));
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw SpecimenYamlError(path, 1, 1, "(root)", "cannot read file: read error");
  return buf.str();
}

YAML::Node LoadRoot(const Context& c, const std::string& text) {
  YAML::Node root;
  try {
    const std::vector<YAML::Node> documents = LoadAllDocuments(text);
    for (size_t k = 1; k < documents.size(); ++k)
      if (!documents[k].IsNull())
        Fail(c, documents[k].Mark(), "(root)", "a second YAML document: one document per file");
    if (!documents.empty()) root = documents[0];
  } catch (const SpecimenYamlError&) {
    throw;
  } catch (const YAML::Exception& e) {
    const int line0 = e.mark.is_null() ? 0 : e.mark.line;
    Fail(c, e.mark, GuessKeyPath(text, line0), "syntax error: " + e.msg);
  }
  if (!root.IsMap()) {
    Fail(c, MapReader::Mark(root, YAML::Mark()), "", "wrong type: the document must be a mapping, got " + DescribeNode(root));
  }
  return root;
}

void RequireSchemaVersion(const MapReader& top) {
  if (!top.Has("schema_version")) top.Missing("schema_version", " (this tessera reads schema_version: 1)");
  const int version =
      top.Integer("schema_version", 0, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  if (version != kSchemaVersion) {
    top.OutOfRange("schema_version", "unsupported schema_version " + std::to_string(version) + " (this tessera reads " +
                                         std::to_string(kSchemaVersion) + ")");
  }
}

LoadProfile ReadLoad(const Context& c, const MapReader& trial) {
  const LoadProfile d;
  if (!trial.Has("load")) trial.Missing("load");
  // The shape decides the allowed keys, so read it first.
  const YAML::Node node = trial.Value("load");
  if (!node.IsMap()) Fail(c, trial.ValueMark("load"), trial.PathOf("load"), "wrong type: expected a mapping, got " + DescribeNode(node));
  const std::vector<std::string> all = {"shape", "frequency_Hz", "force_min_N", "force_max_N", "rate_N_per_s",
                                        "preload_N", "duration_s", "times_s", "forces_N"};
  const MapReader probe(c, node, trial.KeyMark("load"), trial.PathOf("load"), all);
  if (!probe.Has("shape")) probe.Missing("shape", " (sine, ramp or recorded)");
  const size_t shape = probe.Enum("shape", {"sine", "ramp", "recorded"});
  std::vector<std::string> allowed;
  if (shape == 0) allowed = {"shape", "frequency_Hz", "force_min_N", "force_max_N", "duration_s"};
  if (shape == 1) allowed = {"shape", "rate_N_per_s", "preload_N", "force_max_N", "duration_s"};
  if (shape == 2) allowed = {"shape", "times_s", "forces_N", "duration_s"};
  const MapReader r(c, node, trial.KeyMark("load"), trial.PathOf("load"), allowed);

  LoadProfile p;
  if (shape == 0) {
    p.shape = LoadShape::kSine;
    p.frequency = r.Number("frequency_Hz", d.frequency, Between(0, true, 100, false), "Hz");
    p.force_min = r.Number("force_min_N", d.force_min, NonNegative(), "N");
    p.force_max = r.Number("force_max_N", d.force_max, Positive(), "N");
    if (!(p.force_max > p.force_min)) {
      const std::string what = "force_max_N (" + Num(p.force_max) + ") must be > force_min_N (" + Num(p.force_min) + ")";
      r.OutOfRange(r.Has("force_max_N") ? "force_max_N" : "force_min_N", what);
    }
    p.duration = r.Number("duration_s", d.duration, DurationRange(), "s");
  } else if (shape == 1) {
    p.shape = LoadShape::kRamp;
    p.rate = r.Number("rate_N_per_s", d.rate, Positive(), "N/s");
    p.preload = r.Number("preload_N", d.preload, NonNegative(), "N");
    p.force_max = r.Number("force_max_N", d.force_max, NonNegative(), "N");
    if (p.force_max > 0 && !(p.force_max > p.preload)) {
      r.OutOfRange(r.Has("force_max_N") ? "force_max_N" : "preload_N",
                   "force_max_N (" + Num(p.force_max) + ") must be 0 (no stop) or > preload_N (" + Num(p.preload) + ")");
    }
    p.duration = r.Number("duration_s", d.duration, DurationRange(), "s");
  } else {
    p.shape = LoadShape::kRecorded;
    if (!r.Has("times_s")) r.Missing("times_s");
    if (!r.Has("forces_N")) r.Missing("forces_N");
    p.times = *r.OptionalNumbers("times_s", 0, Between(0, false, 3600, false), "s");
    p.forces = *r.OptionalNumbers("forces_N", 0, AnyFinite(), "N");
    if (p.times.size() != p.forces.size() || p.times.size() < 2) {
      r.OutOfRange("forces_N", "times_s and forces_N must have the same length >= 2 (got " + std::to_string(p.times.size()) +
                                   " and " + std::to_string(p.forces.size()) + ")");
    }
    for (size_t i = 1; i < p.times.size(); ++i) {
      if (!(p.times[i] > p.times[i - 1])) {
        r.OutOfRange("times_s", "times must increase strictly (sample " + std::to_string(i) + ": " + Num(p.times[i]) +
                                    " s after " + Num(p.times[i - 1]) + " s)");
      }
    }
    p.duration = r.Number("duration_s", p.times.back(), DurationRange(), "s");
  }
  return p;
}


ContactParameters ReadContactSection(const MapReader& top, const ContactParameters& d) {
  MapReader r = top.Sub("contact", {"stiffness_N_per_mm_pow", "exponent", "damping_N_s_per_m", "dmax_mm", "mu_static",
                                    "mu_dynamic", "stiction_velocity_mm_per_s", "friction_velocity_mm_per_s"});
  ContactParameters p;
  // (1, 10]: Hertz's 1.5 and Table 1's 2.25 well inside; far above, the
  // SI stiffness k 1000^e overflows.
  p.exponent = r.Number("exponent", d.exponent, Between(1.0, true, 10.0, false), "");
  // k [N/mm^e] = k / (1e-3 m)^e = k * 1000^e [N/m^e]. The default, 5000
  // N/mm^e (Table 1), is kept in N/mm^e when only the exponent changes.
  const double k_file = r.Number("stiffness_N_per_mm_pow", u::ContactStiffnessToNPerMmPow(d.stiffness, d.exponent),
                                 Positive(), "N/mm^exponent");
  p.stiffness = u::ContactStiffnessFromNPerMmPow(k_file, p.exponent);
  if (!std::isfinite(p.stiffness))
    r.OutOfRange(r.Has("stiffness_N_per_mm_pow") ? "stiffness_N_per_mm_pow" : "exponent",
                 "the stiffness in SI (N/m^exponent) is not a finite number");
  p.damping = r.Number("damping_N_s_per_m", d.damping, NonNegative(), "N*s/m");  // already SI (Table 1 gives N*s/m)
  p.dmax = u::MmToM(r.Number("dmax_mm", u::MToMm(d.dmax), Positive(), "mm"));
  p.mu_static = r.Number("mu_static", d.mu_static, NonNegative(), "");
  p.mu_dynamic = r.Number("mu_dynamic", d.mu_dynamic, NonNegative(), "");
  if (p.mu_dynamic > p.mu_static) {
    const std::string what = "mu_dynamic (" + Num(p.mu_dynamic) + ") must be <= mu_static (" + Num(p.mu_static) + ")";
    r.OutOfRange(r.Has("mu_dynamic") ? "mu_dynamic" : "mu_static", what);
  }
  const double vs_mm = r.Number("stiction_velocity_mm_per_s", u::MToMm(d.stiction_velocity), Positive(), "mm/s");
  const double vf_mm = r.Number("friction_velocity_mm_per_s", u::MToMm(d.friction_velocity), Positive(), "mm/s");
  if (!(vf_mm > vs_mm)) {
    const std::string what = "friction_velocity_mm_per_s (" + Num(vf_mm) + ") must be > stiction_velocity_mm_per_s (" + Num(vs_mm) + ")";
    r.OutOfRange(r.Has("friction_velocity_mm_per_s") ? "friction_velocity_mm_per_s" : "stiction_velocity_mm_per_s", what);
  }
  p.stiction_velocity = u::MmToM(vs_mm);
  p.friction_velocity = u::MmToM(vf_mm);
  return p;
}

const std::array<ParameterKey, FieldElementParameters::kCount>& ParameterKeys() {
  static const std::array<ParameterKey, FieldElementParameters::kCount> keys = [] {
    std::array<ParameterKey, FieldElementParameters::kCount> k;
    const auto& names = FieldElementParameters::Names();
    for (int i = 0; i < FieldElementParameters::kCount; ++i) {
      if (i < 6) {
        k[i] = {std::string(names[i]) + "_N_per_mm", "N/mm", u::kNewtonPerMetrePerNewtonPerMillimetre};
      } else if (i < 9) {
        k[i] = {std::string(names[i]) + "_Nmm_per_deg", "N*mm/deg", u::kNewtonMetrePerRadianPerNewtonMillimetrePerDegree};
      } else if (i == 9) {
        k[i] = {std::string(names[i]) + "_mm", "mm", u::kMetrePerMillimetre};  // toe_half_length
      } else {
        k[i] = {std::string(names[i]) + "_s", "s", 1.0};  // damping_ratio
      }
    }
    return k;
  }();
  return keys;
}

FieldElementParameters ReadTissueKeys(const MapReader& r, const FieldElementParameters& base) {
  std::array<double, FieldElementParameters::kCount> si = base.ToArray();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    const ParameterKey& k = ParameterKeys()[i];
    if (r.Has(k.key)) si[i] = k.si_per_file_unit * r.Number(k.key, NonNegative(), k.unit);
  }
  return FieldElementParameters::FromArray(si);
}

}  // namespace yaml_reader
}  // namespace tessera
