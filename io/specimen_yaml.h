#pragma once
// Loader for specimen YAML files (specimens/*.yaml; the schema is
// specimens/SCHEMA.md). The files carry the thesis's units in their key names
// (k_theta_N_per_mm, t_z_Nmm_per_deg, toe_half_length_mm, ...); this loader is
// the only place they are converted to SI (engine/units.h).
//
// Every problem -- unreadable file, YAML syntax error, unknown key, missing
// required key, wrong type, out-of-range value -- throws SpecimenYamlError
// with the message
//   <file>:<line>:<column>: key '<dotted.key.path>': <what>
// line and column 1-based; list items appear as trials[0].load.shape. Errors
// that belong to no key (unreadable file, a document that is not a mapping)
// use the key '(root)'; a syntax error uses the key path the text's
// indentation suggests at the error line.
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "fixtures/specimen.h"

namespace tessera {

class SpecimenYamlError : public std::invalid_argument {
 public:
  SpecimenYamlError(std::string file, int line, int column, std::string key, std::string what);

  const std::string& file() const { return file_; }
  int line() const { return line_; }      // 1-based
  int column() const { return column_; }  // 1-based
  const std::string& key() const { return key_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
  std::string reason_;
};

// Reads and parses `path`; relative paths inside it (STL file, trial data)
// resolve against the folder that holds `path`. source_file = path as given.
SpecimenDescription LoadSpecimenYaml(const std::string& path);

// Parses YAML `text`. `source_name` is used in error messages and as
// source_file; relative paths resolve against `base_dir` (the current
// directory when empty).
SpecimenDescription ParseSpecimenYaml(const std::string& text, const std::string& source_name,
                                      const std::string& base_dir);

// A parameter-set file: one parameter set in the keys of a specimen's
// parameter_sets entries, the file `tessera calibrate` writes as
// <specimen>/optimized_set.yaml and `tessera simulate --params FILE` reads
// (specimens/SCHEMA.md, "Parameter-set files"):
//   schema_version: 1
//   specimen: 14L-lateral-narrow        # optional: the specimen it came from
//   parameters:                         # as a parameter_sets entry; missing
//     k_theta_N_per_mm: 307             # keys inherit from the specimen's
//     ...                               # "initial" set
//     initial_displacement_mm: 0.287
//   trials:                             # optional: iDisp per trial
//     14Llateralnsine02:
//       initial_displacement_mm: 0.287
// Errors throw SpecimenYamlError (file, line, key) as the specimen loader's;
// a trial not in `specimen` is an unknown key.
struct ParameterSetFile {
  std::string source_file;
  std::string specimen;  // as given in the file (empty: not given)
  ParameterSet set;      // SI
  std::map<std::string, double> trial_initial_displacement;  // m, by trial name

  // The iDisp of `trial`: the file's per-trial value, else the trial's own
  // initial_displacement_mm in the specimen, else the set's.
  double InitialDisplacement(const TrialDescription& trial) const {
    const auto it = trial_initial_displacement.find(trial.name);
    if (it != trial_initial_displacement.end()) return it->second;
    return trial.initial_displacement.value_or(set.initial_displacement);
  }
};

// Reads a parameter-set file for `specimen` (its initial set is the base of
// missing keys, its trials the allowed trial names).
ParameterSetFile LoadParameterSetYaml(const std::string& path, const SpecimenDescription& specimen);
ParameterSetFile ParseParameterSetYaml(const std::string& text, const std::string& source_name,
                                       const SpecimenDescription& specimen);

// The text of a parameter-set file: `set` (SI) in the file's units at 17
// significant digits (reading it back gives `set` to within an ulp), with
// the iDisp of each of `trials`; `comment` (may hold newlines) as leading
// '#' lines; `specimen` may be empty.
std::string ParameterSetToYaml(const std::string& specimen, const ParameterSet& set,
                               const std::vector<std::string>& trials,
                               const std::vector<double>& trial_initial_displacement,
                               const std::string& comment);

}  // namespace tessera
