#pragma once
// FitOptions as fit.json's "options" object, and back: a fit's settings are
// on record beside its results, and `tessera calibrate --options-from
// FIT.json` reruns a fit with them.
//
// Every member that decides a fit's result is written: all but `threads`,
// `threads_now` and `progress` (the simulations and their results do not
// depend on the thread count). Keys are the members' names, with units
// where they have one: the rig's times in s (time_step_s), its speed limit
// in m/s, the bounds' damping ratio in s and toe half-length and iDisp in
// mm (as ParameterBounds holds them); the rig's effects as EffectSetToJson
// writes them (name and parameters, keys with units).
//
//   "options": {
//     "start_set": "initial", "frozen": [], ...,
//     "bounds": {"stiffness_factor_below": 100, ...},
//     "rig": {"time_step_s": 0.02, ..., "effects": []},
//     "max_iterations": 100, ..., "seed": 1, ...
//   }
#include <string>

#include "calibrate/fit.h"
#include "io/json_writer.h"

namespace tessera {

JsonValue FitOptionsToJson(const FitOptions& o);

// The "options" object of the JSON file `path` (a fit.json, or any file
// whose top-level object has "options"), over `base`: a key absent from the
// file keeps base's value, so a hand-written file may give only some. One
// exception: an options object with "function_tolerance_window" but no
// "function_tolerance_autocorrelation" (a fit.json from before session 30)
// reads the latter as false, the law those fits ran with.
// Read back, FitOptionsToJson of the result equals the object written.
// @throws SpecimenYamlError (file, line, key: "options.rig.time_step_s")
// for an unreadable or malformed file, no "options", an unknown key, a
// value of the wrong type, or options FitOptions::IsValid rejects.
FitOptions ReadFitOptionsJson(const std::string& path, const FitOptions& base);

}  // namespace tessera
