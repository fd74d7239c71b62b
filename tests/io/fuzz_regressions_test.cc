// Inputs the fuzz targets (fuzz/, docs/fuzzing.md) or their review found to
// crash or to break a reader's contract; each must now end in the documented
// exception or parse.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "io/specimen_yaml.h"
#include "io/trial_csv.h"
#include "io/yaml_file.h"

namespace tessera {
namespace {

std::string Read(const std::string& rel) {
  std::ifstream in(std::string(TESSERA_SOURCE_DIR) + "/fuzz/regressions/" + rel, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_FALSE(s.str().empty()) << rel;
  return s.str();
}

TEST(FuzzRegressionTest, LongLineBeforeSyntaxErrorThrowsInsteadOfOverflowingTheStack) {
  // 32768 characters on one line, then an unclosed '[': std::regex recursed
  // once per character in GuessKeyPath and overflowed the stack.
  const std::string text = Read("specimen_yaml/stack-overflow-guess-key-path-long-line.yaml");
  EXPECT_THROW(ParseSpecimenYaml(text, "long.yaml", "/tmp"), SpecimenYamlError);
}

TEST(FuzzRegressionTest, LongParameterSetNameIsCheckedWithoutRegex) {
  const std::string text = Read("specimen_yaml/stack-overflow-parameter-set-name-regex.yaml");
  try {
    ParseSpecimenYaml(text, "name.yaml", "/tmp");
  } catch (const SpecimenYamlError&) {
    // Rejected with a message: fine. A crash would end the test binary.
  }
}

TEST(FuzzRegressionTest, AStrayCommaIsASyntaxErrorNotAnEndlessLoop) {
  // The text ",": yaml-cpp 0.7's LoadAll returned empty documents without
  // end (the parser does not advance past it), growing by gigabytes; the
  // specimen, truth and options loaders hung (fuzz_specimen_yaml: timeout).
  const std::string text = Read("specimen_yaml/endless-loop-stray-comma.yaml");
  ASSERT_EQ(text, ",");
  try {
    ParseSpecimenYaml(text, "comma.yaml", "/tmp");
    ADD_FAILURE() << "no error";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 1);
    EXPECT_NE(std::string(e.what()).find("not a YAML document"), std::string::npos) << e.what();
  }
  // More of them, and after a valid start, too.
  EXPECT_THROW(LoadAllDocuments(",,\n,"), YAML::ParserException);
  EXPECT_THROW(ParseSpecimenYaml("schema_version: 1\n,\n", "comma.yaml", "/tmp"), SpecimenYamlError);
  // Ordinary streams: their documents, as LoadAll gives them.
  EXPECT_EQ(LoadAllDocuments("a: 1\n---\nb: 2\n").size(), 2u);
  EXPECT_EQ(LoadAllDocuments("").size(), 0u);
}

TEST(FuzzRegressionTest, ValueThatOverflowsAfterUnitConversionIsAnError) {
  // 1e306 kN is finite in the file and infinite in newtons.
  std::istringstream in(Read("trial_csv/strict-nonfinite-after-unit-scaling.csv"));
  TrialColumns columns;
  columns.time = "Time";
  columns.time_unit = "ms";
  columns.displacement = "Disp";
  columns.displacement_unit = "mm";
  columns.load = "Load";
  columns.load_unit = "kN";
  columns.command = "Cmd";
  columns.command_unit = "mm";
  columns.delimiter = ';';
  EXPECT_THROW(ParseTrialCsv(in, "overflow.csv", columns), TrialFileError);
}

}  // namespace
}  // namespace tessera
