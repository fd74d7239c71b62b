#include "calibrate/fit_options_json.h"

#include <cmath>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "io/simulation_export.h"
#include "io/specimen_yaml.h"
#include "io/yaml_file.h"

namespace tessera {
namespace {

// Calls v(key, member) for every recorded option of `o` (a FitOptions,
// const or not), and v.Object(key, body) around the nested ones: the one
// list of keys both directions use.
template <class Options, class Visitor>
void ForEachOption(Options& o, Visitor& v) {
  v("start_set", o.start_set);
  v("frozen", o.frozen);
  v("fit_validation_trials", o.fit_validation_trials);
  v.Object("bounds", [&] {
    v("stiffness_factor_below", o.bounds.stiffness_factor_below);
    v("stiffness_factor_above", o.bounds.stiffness_factor_above);
    v("damping_ratio_min_s", o.bounds.damping_ratio_min);
    v("damping_ratio_max_s", o.bounds.damping_ratio_max);
    v("toe_half_length_min_mm", o.bounds.toe_min);
    v("toe_half_length_max_mm", o.bounds.toe_max);
    v("idisp_min_mm", o.bounds.idisp_min);
    v("idisp_max_mm", o.bounds.idisp_max);
  });
  v.Object("rig", [&] {
    v("time_step_s", o.rig.time_step);
    v("output_period_s", o.rig.output_period);
    v("idisp_duration_s", o.rig.idisp_duration);
    v("rest_duration_s", o.rig.rest_duration);
    v("rest_time_step_s", o.rig.rest_time_step);
    v("max_speed_m_per_s", o.rig.max_speed);
    v("fold_contact_friction", o.rig.fold_contact_friction);
    v("contact_friction_disk", o.rig.contact_friction_disk);
    v("effects", o.rig.effects);
  });
  v("max_iterations", o.max_iterations);
  v("bounds_line_search_steps", o.bounds_line_search_steps);
  v("line_search_interpolation", o.line_search_interpolation);
  v("line_search_gradient", o.line_search_gradient);
  v("restarts", o.restarts);
  v("restart_min_gain", o.restart_min_gain);
  v("restart_only_above_noise", o.restart_only_above_noise);
  v("nonmonotonic_steps", o.nonmonotonic_steps);
  v("function_tolerance_window", o.function_tolerance_window);
  v("function_tolerance", o.function_tolerance);
  v("function_tolerance_variance", o.function_tolerance_variance);
  v("function_tolerance_autocorrelation", o.function_tolerance_autocorrelation);
  v("gradient_tolerance", o.gradient_tolerance);
  v("parameter_tolerance", o.parameter_tolerance);
  v("finite_difference_step", o.finite_difference_step);
  v("covariance_step", o.covariance_step);
  v("jacobian", o.jacobian);
  v("tangent_handover_ratio", o.tangent_handover_ratio);
  v("secant_columns", o.secant_columns);
  v("secant_min_gain", o.secant_min_gain);
  v("coarse_step_factor", o.coarse_step_factor);
  v("offset_pass_iterations", o.offset_pass_iterations);
  v("project_idisps", o.project_idisps);
  v("freeze_bound_columns", o.freeze_bound_columns);
  v("multistart", o.multistart);
  v("extra_starts", o.extra_starts);
  v("extra_start_noise_ratio", o.extra_start_noise_ratio);
  v("validation_noise_ratio", o.validation_noise_ratio);
  v("confirming_starts", o.confirming_starts);
  v("linearity_factor", o.linearity_factor);
  v("multistart_spread", o.multistart_spread);
  v("multistart_from", o.multistart_from);
  v("seed", o.seed);
  v("near_optimal_factor", o.near_optimal_factor);
  v("compute_covariance", o.compute_covariance);
  v("profile_points", o.profile_points);
}

JsonValue ToJson(double x) { return JsonValue::Exact(x); }
JsonValue ToJson(int x) { return JsonValue(x); }
JsonValue ToJson(bool x) { return JsonValue(x); }
JsonValue ToJson(const std::string& x) { return JsonValue(x); }
JsonValue ToJson(std::uint64_t x) { return JsonValue::Unsigned(x); }
JsonValue ToJson(const EffectSet& x) { return EffectSetToJson(x); }
JsonValue ToJson(const std::vector<std::string>& x) {
  JsonValue a = JsonValue::Array();
  for (const std::string& s : x) a.Append(s);
  return a;
}

struct Writer {
  std::vector<JsonValue> stack{JsonValue::Object()};
  template <class T>
  void operator()(const char* key, const T& value) {
    stack.back().Set(key, ToJson(value));
  }
  template <class Body>
  void Object(const char* key, Body body) {
    stack.push_back(JsonValue::Object());
    body();
    JsonValue j = std::move(stack.back());
    stack.pop_back();
    stack.back().Set(key, std::move(j));
  }
};

struct Reader {
  std::string file;
  // The objects entered: node, dotted key path, keys visited.
  struct Level {
    YAML::Node node;
    std::string path;
    std::set<std::string> visited;
  };
  std::vector<Level> stack;

  [[noreturn]] void Fail(const YAML::Node& n, const std::string& key, const std::string& what) const {
    const YAML::Mark m = n.Mark();
    const bool none = m.is_null() || m.line < 0;
    throw SpecimenYamlError(file, none ? 1 : m.line + 1, none ? 1 : m.column + 1, key, what);
  }
  std::string Path(const char* key) const { return stack.back().path + "." + key; }

  double Number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar() || IsStringScalar(n)) Fail(n, key, "a number expected");
    try {
      const double x = n.as<double>();
      if (!std::isfinite(x)) Fail(n, key, "a finite number expected");
      return x;
    } catch (const YAML::BadConversion&) {
      Fail(n, key, "a number expected, got '" + n.Scalar() + "'");
    }
  }
  long Integer(const YAML::Node& n, const std::string& key, double lo, double hi) const {
    const double x = Number(n, key);
    if (x != std::floor(x) || x < lo || x > hi) Fail(n, key, "an integer expected, got '" + n.Scalar() + "'");
    return static_cast<long>(x);
  }
  void Read(const YAML::Node& n, const std::string& key, double* x) const { *x = Number(n, key); }
  void Read(const YAML::Node& n, const std::string& key, int* x) const {
    *x = static_cast<int>(Integer(n, key, -2147483648.0, 2147483647.0));
  }
  void Read(const YAML::Node& n, const std::string& key, std::uint64_t* x) const {
    // All 64 bits, as JsonValue::Unsigned writes them (a double holds 53).
    // In base 10 (yaml-cpp's own conversion reads 0100 as octal 64).
    unsigned long long v = 0;
    if (!n.IsScalar() || IsStringScalar(n) || n.Scalar().find_first_not_of("0123456789") != std::string::npos ||
        !DecodeDecimalInteger(n, &v))
      Fail(n, key, "a non-negative integer expected, got '" + (n.IsScalar() ? n.Scalar() : std::string("?")) + "'");
    *x = static_cast<std::uint64_t>(v);
  }
  void Read(const YAML::Node& n, const std::string& key, bool* x) const {
    if (!n.IsScalar() || IsStringScalar(n) || (n.Scalar() != "true" && n.Scalar() != "false"))
      Fail(n, key, "true or false expected");
    *x = n.Scalar() == "true";
  }
  void Read(const YAML::Node& n, const std::string& key, std::string* x) const {
    if (!n.IsScalar() || !IsStringScalar(n)) Fail(n, key, "a quoted string expected");
    *x = n.Scalar();
  }
  void Read(const YAML::Node& n, const std::string& key, std::vector<std::string>* x) const {
    if (!n.IsSequence()) Fail(n, key, "a list of strings expected");
    x->clear();
    for (size_t i = 0; i < n.size(); ++i) {
      std::string s;
      Read(n[i], key + "[" + std::to_string(i) + "]", &s);
      x->push_back(s);
    }
  }
  void Read(const YAML::Node& n, const std::string& key, EffectSet* x) const {
    if (!n.IsSequence()) Fail(n, key, "a list of effects expected");
    std::vector<EffectEntry> entries;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string at = key + "[" + std::to_string(i) + "]";
      const YAML::Node e = n[i];
      if (!e.IsMap() || !e["name"] || !e["parameters"] || !e["parameters"].IsMap() || e.size() != 2)
        Fail(e, at, "an effect {\"name\": ..., \"parameters\": {...}} expected");
      EffectEntry entry;
      Read(e["name"], at + ".name", &entry.name);
      for (const auto& kv : e["parameters"]) {
        const std::string k = kv.first.Scalar();
        const std::string name = EffectSet::ParameterFromKey(entry.name, k);
        if (name.empty()) Fail(kv.first, at + ".parameters." + k, "not a parameter of " + entry.name);
        entry.parameters[name] = Number(kv.second, at + ".parameters." + k);
      }
      entries.push_back(entry);
    }
    try {
      *x = EffectSet::FromEntries(entries);
    } catch (const std::invalid_argument& e) {
      Fail(n, key, e.what());
    }
  }

  template <class T>
  void operator()(const char* key, T& value) {
    stack.back().visited.insert(key);
    const YAML::Node n = stack.back().node[key];
    if (n) Read(n, Path(key), &value);
  }
  template <class Body>
  void Object(const char* key, Body body) {
    stack.back().visited.insert(key);
    const YAML::Node n = stack.back().node[key];
    if (!n) return;
    Enter(n, Path(key));
    body();
    Leave();
  }
  void Enter(const YAML::Node& n, const std::string& path) {
    if (!n.IsMap()) Fail(n, path, "an object expected");
    stack.push_back({n, path, {}});
  }
  // Every key of the object left must have been visited.
  void Leave() {
    const Level& l = stack.back();
    for (const auto& kv : l.node) {
      const std::string k = kv.first.Scalar();
      if (!l.visited.count(k)) Fail(kv.first, l.path + "." + k, "unknown option");
    }
    stack.pop_back();
  }
};

}  // namespace

JsonValue FitOptionsToJson(const FitOptions& o) {
  Writer w;
  ForEachOption(o, w);
  return std::move(w.stack.back());
}

FitOptions ReadFitOptionsJson(const std::string& path, const FitOptions& base) {
  Reader r{path, {}};
  YAML::Node root = LoadYamlFile(path);
  if (!root.IsMap()) r.Fail(root, "(root)", "a JSON object expected");
  const YAML::Node options = root["options"];
  if (!options) r.Fail(root, "options", "no \"options\" object (a fit.json written by tessera calibrate has one)");
  FitOptions o = base;
  r.Enter(options, "options");
  // function_tolerance_autocorrelation is written since session 30; the
  // fits before it counted uncorrected variances. An options object that
  // tessera wrote then (it has the window's other keys) without it reruns
  // that way; a hand-written one that names none of them keeps base's.
  if (options["function_tolerance_window"] && !options["function_tolerance_autocorrelation"])
    o.function_tolerance_autocorrelation = false;
  ForEachOption(o, r);
  r.Leave();
  std::string error;
  if (!o.IsValid(&error)) r.Fail(options, "options", error);
  return o;
}

}  // namespace tessera
