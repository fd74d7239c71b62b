// libFuzzer target for the specimen YAML reader (io/specimen_yaml.h).
//
// Contract under test: for ANY text, tessera::ParseSpecimenYaml either returns
// a SpecimenDescription or throws SpecimenYamlError (documented) -- or, at
// worst, another std::exception subclass. It must never crash, hang, leak, or
// trip AddressSanitizer / UndefinedBehaviorSanitizer.
//
// base_dir is an existing directory (TESSERA_FUZZ_BASE_DIR, default /tmp), so
// `stl: {file: ...}` and `data:` keys resolve there; the named files normally
// do not exist and the reader must report that as an error.
//
// Strict mode (TESSERA_FUZZ_STRICT=1) additionally aborts on any exception
// other than SpecimenYamlError or std::bad_alloc (e.g. a YAML::Exception or
// std::out_of_range leaking out of the loader).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>

#include "fuzz/fuzz_contract.h"
#include "io/specimen_yaml.h"

namespace {

const std::string& BaseDir() {
  static const std::string dir = [] {
    const char* e = std::getenv("TESSERA_FUZZ_BASE_DIR");
    return std::string(e != nullptr && e[0] != '\0' ? e : "/tmp");
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tessera::fuzz::WithinContract<tessera::SpecimenYamlError>(
      "fuzz_specimen_yaml",
      [&] {
        const tessera::SpecimenDescription d = tessera::ParseSpecimenYaml(text, "fuzz.yaml", BaseDir());
        volatile std::size_t sink = d.name.size() + d.parameter_sets.size() + d.trials.size();
        (void)sink;
      },
      [](const tessera::SpecimenYamlError& e) { tessera::fuzz::Touch(e); });
  return 0;
}
