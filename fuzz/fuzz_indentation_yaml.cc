// libFuzzer target for the indentation-site YAML reader (io/indentation_yaml.h).
//
// Contract under test, as fuzz_specimen_yaml's: for ANY text,
// tessera::ParseIndentationSiteYaml returns an IndentationSiteDescription or
// throws SpecimenYamlError (documented) -- or, at worst, another
// std::exception subclass. It must never crash, hang, leak, or trip
// AddressSanitizer / UndefinedBehaviorSanitizer. Strict mode
// (TESSERA_FUZZ_STRICT=1) aborts on any exception other than
// SpecimenYamlError or std::bad_alloc, and checks what a successful parse
// returns: finite, positive lengths; a thesis depth inside the model's range.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_contract.h"
#include "io/indentation_yaml.h"

namespace {

void Check(bool ok, const char* what) {
  if (!ok && tessera::fuzz::Strict()) tessera::fuzz::Violation("fuzz_indentation_yaml", what);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tessera::fuzz::WithinContract<tessera::SpecimenYamlError>(
      "fuzz_indentation_yaml",
      [&] {
        const tessera::IndentationSiteDescription s = tessera::ParseIndentationSiteYaml(text, "fuzz.yaml");
        const tessera::IndentationRig& r = s.rig;
        Check(std::isfinite(r.grid.thickness) && r.grid.thickness > 0.0, "thickness");
        Check(std::isfinite(r.grid.piece_size) && r.grid.piece_size > 0.0, "piece size");
        Check(std::isfinite(r.indenter_radius) && r.indenter_radius > 0.0, "radius");
        Check(std::isfinite(r.contact.stiffness) && r.contact.stiffness > 0.0, "stiffness");
        Check(!s.trials.empty(), "trials");
        for (const tessera::IndentationTrialDescription& t : s.trials)
          if (t.thesis_depth) Check(*t.thesis_depth > 0.0 && *t.thesis_depth < r.DepthLimit(), "thesis depth");
      },
      [](const tessera::SpecimenYamlError& e) { tessera::fuzz::Touch(e); });
  return 0;
}
