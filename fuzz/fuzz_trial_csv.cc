// libFuzzer target for the trial CSV reader (io/trial_csv.h).
//
// Contract under test: for ANY byte string, tessera::ParseTrialCsv either
// returns a TrialCsv or throws TrialFileError (documented) -- or, at worst,
// another std::exception subclass. It must never crash, hang, leak, or trip
// AddressSanitizer / UndefinedBehaviorSanitizer.
//
// Each input is parsed with three column layouts: the defaults (the files
// WriteTrialCsv writes: time_s,displacement_m,load_N, ',') and an "export"
// layout (';'-separated, ms / mm / kN, plus a command column in N), so unit
// conversion and the command column are exercised too, and the export
// layout as a European tester writes it (decimal commas, two preamble
// lines).
//
// Strict mode (TESSERA_FUZZ_STRICT=1 in the environment) additionally aborts
//   - on any exception other than TrialFileError or std::bad_alloc, and
//   - when a successful parse breaks the header's promises: equal column
//     lengths, >= 1 row, strictly increasing time, every value finite.
// Off by default (run.sh): those are contract refinements, not memory-safety
// issues.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <sstream>
#include <string>

#include "fuzz/fuzz_contract.h"
#include "io/trial_csv.h"

namespace {

[[noreturn]] void Violation(const char* what) { tessera::fuzz::Violation("fuzz_trial_csv", what); }

void Check(const tessera::TrialCsv& r, bool with_command) {
  const auto& t = r.trial;
  const std::size_t n = t.time_s.size();
  if (n == 0) Violation("no rows but no exception");
  if (t.displacement_m.size() != n || t.load_N.size() != n) Violation("column lengths differ");
  if (with_command ? t.command.size() != n : !t.command.empty()) Violation("command column length");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t.time_s[i]) || !std::isfinite(t.displacement_m[i]) ||
        !std::isfinite(t.load_N[i]) || (with_command && !std::isfinite(t.command[i]))) {
      Violation("non-finite value returned");
    }
    if (i > 0 && !(t.time_s[i] > t.time_s[i - 1])) Violation("time not strictly increasing");
  }
}

void ParseOne(const std::string& text, const tessera::TrialColumns& cols, bool with_command) {
  std::istringstream in(text);
  tessera::fuzz::WithinContract<tessera::TrialFileError>(
      "fuzz_trial_csv",
      [&] {
        const tessera::TrialCsv r = tessera::ParseTrialCsv(in, "fuzz.csv", cols);
        if (tessera::fuzz::Strict()) Check(r, with_command);
      },
      [](const tessera::TrialFileError& e) {
        // Documented failure mode. Touch the accessors and message.
        volatile std::size_t sink = e.row() + e.line() + e.file().size() + e.column().size() +
                                    std::string(e.what()).size();
        (void)sink;
      });
  // Anything not derived from std::exception propagates and libFuzzer
  // reports it as a crash (uncaught exception -> std::terminate -> abort).
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);

  static const tessera::TrialColumns defaults{};
  ParseOne(text, defaults, false);

  static const tessera::TrialColumns exported = [] {
    tessera::TrialColumns c;
    c.time = "Time";
    c.time_unit = "ms";
    c.displacement = "Disp";
    c.displacement_unit = "mm";
    c.load = "Load";
    c.load_unit = "kN";
    c.command = "Cmd";
    c.command_unit = "N";
    c.delimiter = ';';
    return c;
  }();
  ParseOne(text, exported, true);

  static const tessera::TrialColumns european = [] {
    tessera::TrialColumns c = exported;
    c.decimal = ',';
    c.preamble_lines = 2;
    return c;
  }();
  ParseOne(text, european, true);
  return 0;
}
