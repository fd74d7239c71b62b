#pragma once
// The fuzz targets' shared contract (docs/fuzzing.md): a reader returns, or
// throws its documented exception (whose message and accessors are read, so
// a malformed one is a sanitizer's find), std::bad_alloc (tolerated), or
// another std::exception (tolerated, or a failure in strict mode,
// TESSERA_FUZZ_STRICT=1). Anything else propagates and libFuzzer reports it.
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>

#include "io/specimen_yaml.h"

namespace tessera::fuzz {

inline bool Strict() {
  static const bool on = [] {
    const char* e = std::getenv("TESSERA_FUZZ_STRICT");
    return e != nullptr && e[0] == '1';
  }();
  return on;
}

// Strict mode: a check on what a successful parse returned failed.
[[noreturn]] inline void Violation(const char* target, const char* what) {
  std::fprintf(stderr, "%s: strict check failed: %s\n", target, what);
  std::abort();
}

// The YAML readers' documented failure.
inline void Touch(const SpecimenYamlError& e) {
  volatile std::size_t sink = e.file().size() + e.key().size() + e.reason().size() +
                              static_cast<std::size_t>(e.line() + e.column()) +
                              std::string(e.what()).size();
  (void)sink;
}

// Runs parse() within the contract, Documented the reader's exception
// (touched by touch).
template <class Documented, class Parse, class TouchDocumented>
void WithinContract(const char* target, Parse&& parse, TouchDocumented&& touch) {
  try {
    parse();
  } catch (const Documented& e) {
    touch(e);
  } catch (const std::bad_alloc&) {
    // Out of memory (-rss_limit_mb / -malloc_limit_mb): tolerated.
  } catch (const std::exception& e) {
    // Within the contract ("or another std::exception"), but undocumented.
    if (Strict()) {
      std::fprintf(stderr, "%s: undocumented exception: %s\n", target, e.what());
      std::abort();
    }
  }
}

}  // namespace tessera::fuzz
