#pragma once
// The CI twin of the calibration tests (tests/data/twin-base.yaml: a coarse
// meniscus of 9 segments, one 10 s sine to fit and one ramp to validate;
// its truth is the "optimized" set), written and synthesized under a test's
// own folder. Header-only: shared by the test folders' executables.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "io/synthesize.h"

namespace tessera::testing {

// The base specimen's YAML text.
inline std::string CiTwinBaseYaml() {
  std::ifstream in(std::string(TESSERA_SOURCE_DIR) + "/tests/data/twin-base.yaml");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Writes root/base.yaml (base_yaml) and root/twin.truth.yaml (the truth
// "twin" with `seed`) and synthesizes them into root/out (the specimen
// root/out/twin.yaml, its data in root/out/data).
inline SynthesisSummary SynthesizeCiTwin(const std::filesystem::path& root, int seed,
                                         const std::string& base_yaml = CiTwinBaseYaml()) {
  std::filesystem::create_directories(root);
  std::ofstream(root / "base.yaml") << base_yaml;
  std::ofstream(root / "twin.truth.yaml")
      << "schema_version: 1\ntruth: twin\nspecimen: base.yaml\nseed: " << seed << "\n";
  return Synthesize(LoadTruthYaml((root / "twin.truth.yaml").string()), (root / "out").string());
}

}  // namespace tessera::testing
