#pragma once
// The YAML loaders' common reader (io/specimen_yaml.cc, io/indentation_yaml.cc):
// a mapping checked against its allowed keys, typed and range-checked
// getters, and every error as SpecimenYamlError with file, line, column and
// the dotted key path (io/specimen_yaml.h). Values come back in the file's
// units; the loaders convert them to SI. Internal to io/.
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "fixtures/specimen.h"
#include "io/atomic_file.h"
#include "io/specimen_yaml.h"
#include "io/yaml_file.h"

namespace tessera {
namespace yaml_reader {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Where a loader's text came from: errors name `source`; relative paths in
// it resolve against base_dir.
struct Context {
  std::string source;
  std::filesystem::path base_dir;  // absolute
};

// Throws SpecimenYamlError at mark m (line 1, column 1 when it has none),
// key "(root)" when empty.
[[noreturn]] void Fail(const Context& c, const YAML::Mark& m, const std::string& key,
                       const std::string& what);
std::string Join(const std::string& parent, const std::string& key);
std::string Num(double v);  // 10 significant digits
std::string DescribeNode(const YAML::Node& n);
// Levenshtein distance, for "did you mean" hints on unknown keys.
size_t EditDistance(const std::string& a, const std::string& b);

// An allowed numeric range [lo, hi], either end open or infinite.
struct Range {
  double lo = -kInf;
  bool lo_open = false;
  double hi = kInf;
  bool hi_open = false;

  bool Contains(double v) const {
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
  std::string Describe(const std::string& unit) const {
    const std::string us = unit.empty() ? "" : " " + unit;
    if (std::isinf(lo) && std::isinf(hi)) return "finite";
    if (std::isinf(hi)) return std::string(lo_open ? "> " : ">= ") + Num(lo) + us;
    if (std::isinf(lo)) return std::string(hi_open ? "< " : "<= ") + Num(hi) + us;
    return std::string("in ") + (lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) + (hi_open ? ")" : "]") + us;
  }
};

Range AnyFinite();
Range Positive();
Range NonNegative();
Range Above(double lo);
Range Between(double lo, bool lo_open, double hi, bool hi_open);
// A trial's profile lasts at most an hour (the thesis's are 5-20 s).
Range DurationRange();

double ScalarToDouble(const Context& c, const YAML::Node& n, const YAML::Mark& fallback,
                      const std::string& path);

// A mapping whose keys are checked against a fixed list on construction
// (unknown and duplicate keys are errors), with typed, range-checked getters.
// Values are returned in the file's units; callers convert explicitly.
class MapReader {
 public:
  // `owner_mark` locates errors about missing keys (the mapping's own key, or
  // the mapping itself for the document root and list items).
  MapReader(const Context& c, const YAML::Node& node, const YAML::Mark& owner_mark, std::string path,
            const std::vector<std::string>& allowed)
      : c_(c), owner_mark_(owner_mark), path_(std::move(path)) {
    if (node.IsNull()) return;  // `section:` with nothing after it: all defaults
    if (!node.IsMap()) Fail(c_, Mark(node, owner_mark_), path_, "wrong type: expected a mapping, got " + DescribeNode(node));
    for (auto it = node.begin(); it != node.end(); ++it) {
      const YAML::Node key = it->first;
      if (!key.IsScalar()) Fail(c_, Mark(key, owner_mark_), path_, "wrong type: mapping keys must be plain names, got " + DescribeNode(key));
      const std::string name = key.Scalar();
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
        Fail(c_, Mark(key, owner_mark_), Join(path_, name), "unknown key" + Suggestion(name, allowed));
      }
      if (entries_.count(name) != 0) {
        Fail(c_, Mark(key, owner_mark_), Join(path_, name),
             "duplicate key (first given at line " + std::to_string(entries_.at(name).first.Mark().line + 1) + ")");
      }
      entries_.emplace(name, std::make_pair(key, it->second));
    }
  }

  bool Has(const std::string& k) const { return entries_.count(k) != 0; }
  std::string PathOf(const std::string& k) const { return Join(path_, k); }
  const std::string& path() const { return path_; }
  const YAML::Mark& owner_mark() const { return owner_mark_; }

  YAML::Node Value(const std::string& k) const { return entries_.at(k).second; }
  YAML::Mark KeyMark(const std::string& k) const { return Mark(entries_.at(k).first, owner_mark_); }
  // A null value (`key:` with nothing after it) has the mark of the next
  // token, often on a later line: report the key's position instead.
  YAML::Mark ValueMark(const std::string& k) const {
    return Value(k).IsNull() ? KeyMark(k) : Mark(Value(k), KeyMark(k));
  }

  [[noreturn]] void Missing(const std::string& k, const std::string& extra = "") const {
    Fail(c_, owner_mark_, PathOf(k), "missing required key" + extra);
  }
  [[noreturn]] void OutOfRange(const std::string& k, const std::string& what) const {
    Fail(c_, ValueMark(k), PathOf(k), "out of range: " + what);
  }

  double Number(const std::string& k, const Range& r, const std::string& unit) const {
    if (!Has(k)) Missing(k);
    return Check(k, ScalarToDouble(c_, Value(k), KeyMark(k), PathOf(k)), r, unit);
  }
  double Number(const std::string& k, double def, const Range& r, const std::string& unit) const {
    return Has(k) ? Number(k, r, unit) : def;
  }
  std::optional<double> OptionalNumber(const std::string& k, const Range& r, const std::string& unit) const {
    if (!Has(k)) return std::nullopt;
    return Number(k, r, unit);
  }

  int Integer(const std::string& k, int def, int lo, int hi) const {
    if (!Has(k)) return def;
    const YAML::Node n = Value(k);
    long long v = 0;
    if (!DecodeDecimalInteger(n, &v)) {
      Fail(c_, ValueMark(k), PathOf(k), "wrong type: expected an integer, got " + DescribeNode(n));
    }
    if (v < lo || v > hi) {
      OutOfRange(k, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
    }
    return static_cast<int>(v);
  }

  bool Bool(const std::string& k, bool def) const {
    if (!Has(k)) return def;
    const YAML::Node n = Value(k);
    bool v = false;
    if (!n.IsScalar() || IsStringScalar(n) || !YAML::convert<bool>::decode(n, v)) {
      Fail(c_, ValueMark(k), PathOf(k), "wrong type: expected true or false, got " + DescribeNode(n));
    }
    return v;
  }

  std::string String(const std::string& k) const {
    if (!Has(k)) Missing(k);
    const YAML::Node n = Value(k);
    if (!n.IsScalar()) Fail(c_, ValueMark(k), PathOf(k), "wrong type: expected a string, got " + DescribeNode(n));
    if (n.Scalar().empty()) OutOfRange(k, "must not be empty");
    return n.Scalar();
  }
  // A name that becomes a file or folder name in the outputs (a specimen's,
  // a trial's): IsPortableFileName (io/atomic_file.h).
  std::string FileName(const std::string& k) const {
    const std::string v = String(k);
    if (!IsPortableFileName(v)) OutOfRange(k, "'" + v + "': " + kPortableFileNameRule);
    return v;
  }
  std::optional<std::string> OptionalString(const std::string& k) const {
    if (!Has(k)) return std::nullopt;
    return String(k);
  }

  // One of `choices`; returns its index.
  size_t Enum(const std::string& k, const std::vector<std::string>& choices) const {
    const std::string v = String(k);
    for (size_t i = 0; i < choices.size(); ++i) {
      if (v == choices[i]) return i;
    }
    std::string list;
    for (size_t i = 0; i < choices.size(); ++i) list += (i ? "|" : "") + choices[i];
    OutOfRange(k, "must be one of " + list + ", got '" + v + "'");
  }

  // A sequence of numbers; `count` 0 means any length >= 1.
  std::optional<std::vector<double>> OptionalNumbers(const std::string& k, size_t count, const Range& r,
                                                     const std::string& unit) const {
    if (!Has(k)) return std::nullopt;
    const YAML::Node n = Value(k);
    if (!n.IsSequence()) {
      Fail(c_, ValueMark(k), PathOf(k), "wrong type: expected a sequence of numbers, got " + DescribeNode(n));
    }
    if ((count != 0 && n.size() != count) || (count == 0 && n.size() == 0)) {
      Fail(c_, ValueMark(k), PathOf(k),
           "wrong type: expected " + (count ? std::to_string(count) : std::string("at least 1")) +
               " numbers, got " + std::to_string(n.size()));
    }
    std::vector<double> out;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string ip = PathOf(k) + "[" + std::to_string(i) + "]";
      const double v = ScalarToDouble(c_, n[i], ValueMark(k), ip);
      if (!r.Contains(v)) Fail(c_, Mark(n[i], ValueMark(k)), ip, "out of range: must be " + r.Describe(unit) + ", got " + Num(v) + WithUnit(unit));
      out.push_back(v);
    }
    return out;
  }

  // A sub-mapping (null allowed: all defaults).
  MapReader Sub(const std::string& k, const std::vector<std::string>& allowed) const {
    if (!Has(k)) return MapReader(c_, YAML::Node(), owner_mark_, PathOf(k), allowed);
    return MapReader(c_, Value(k), KeyMark(k), PathOf(k), allowed);
  }

  static YAML::Mark Mark(const YAML::Node& n, const YAML::Mark& fallback) {
    const YAML::Mark m = n.Mark();
    return (m.is_null() || m.line < 0) ? fallback : m;
  }

 private:
  static std::string WithUnit(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

  double Check(const std::string& k, double v, const Range& r, const std::string& unit) const {
    if (!r.Contains(v)) OutOfRange(k, "must be " + r.Describe(unit) + ", got " + Num(v) + WithUnit(unit));
    return v;
  }

  static std::string Suggestion(const std::string& name, const std::vector<std::string>& allowed) {
    std::string best;
    size_t best_d = std::numeric_limits<size_t>::max();
    for (const auto& a : allowed) {
      size_t d = EditDistance(name, a);
      // A key given without its unit suffix (k_theta for k_theta_N_per_mm).
      if (a.size() > name.size() && a.compare(0, name.size() + 1, name + "_") == 0) d = 1;
      if (d < best_d) {
        best_d = d;
        best = a;
      }
    }
    std::string hint;
    if (!best.empty() && best_d <= std::max<size_t>(2, name.size() / 3)) hint = " (did you mean '" + best + "'?)";
    std::string list;
    for (size_t i = 0; i < allowed.size(); ++i) list += (i ? ", " : "") + allowed[i];
    return hint + "; allowed here: " + list;
  }

  const Context& c_;
  YAML::Mark owner_mark_;
  std::string path_;
  std::map<std::string, std::pair<YAML::Node, YAML::Node>> entries_;
};

// Resolves a file name against the YAML's folder and requires a readable
// regular file there.
std::string ResolveExistingFile(const Context& c, const MapReader& r, const std::string& k);

// True for a plain key character of the names Tessera uses.
bool IsKeyChar(char ch, bool allow_dot);
// For a syntax error, yaml-cpp knows only the position. Guess the key path
// from the indentation of the block-style lines up to the error line: a line
// `<indent>[- ]<key>:` followed by white space or its end. Hand-written (no
// std::regex: libstdc++'s regex recurses per character and overflows the
// stack on lines of a few ten thousand characters).
std::string GuessKeyPath(const std::string& text, int error_line);
// The file's bytes. @throws SpecimenYamlError (key "(root)") if it cannot be read.
std::string ReadWholeFile(const std::string& path);
// The text's one document, a mapping. @throws SpecimenYamlError for a syntax
// error (at the key path its indentation suggests), a second document or a
// root that is not a mapping.
YAML::Node LoadRoot(const Context& c, const std::string& text);
// The mapping's schema_version must be kSchemaVersion.
inline constexpr int kSchemaVersion = 1;
void RequireSchemaVersion(const MapReader& top);
// The `contact:` section (Eq. 4's law and Macro_contacts's friction; the
// keys of specimens/SCHEMA.md), each missing key at its value in `defaults`.
ContactParameters ReadContactSection(const MapReader& top, const ContactParameters& defaults);

// Parameter-set keys: FieldElementParameters::Names() plus a unit suffix, in
// PAR order, then initial_displacement_mm.
struct ParameterKey {
  std::string key;
  std::string unit;
  double si_per_file_unit;
};

const std::array<ParameterKey, FieldElementParameters::kCount>& ParameterKeys();
// The field-element parameters among r's keys (ParameterKeys, file units;
// each >= 0), each missing one at its value in `base`; SI. The caller
// checks the set (FieldElementParameters::IsValid).
FieldElementParameters ReadTissueKeys(const MapReader& r, const FieldElementParameters& base);

// A trial's `load:` mapping (shape sine, ramp or recorded; specimens/SCHEMA.md).
LoadProfile ReadLoad(const Context& c, const MapReader& trial);

}  // namespace yaml_reader
}  // namespace tessera
