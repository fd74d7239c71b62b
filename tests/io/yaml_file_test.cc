// Reading a YAML or JSON file whole (io/yaml_file.h).
#include "io/yaml_file.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <unistd.h>

#include "io/specimen_yaml.h"

namespace tessera {
namespace {
namespace fs = std::filesystem;

TEST(YamlFileTest, ReadsTheDocumentAndNamesTheFileAndLineOfAFailure) {
  const fs::path dir = fs::temp_directory_path() / ("tessera_yaml_file_test." + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "good.json") << "{\"a\": [1, 2]}\n";
  std::ofstream(dir / "bad.yaml") << "a: 1\nb: [2,\n";  // the sequence is never closed
  EXPECT_EQ(LoadYamlFile((dir / "good.json").string())["a"][1].as<int>(), 2);
  try {
    LoadYamlFile((dir / "bad.yaml").string());
    ADD_FAILURE() << "no error for an unclosed sequence";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.file(), (dir / "bad.yaml").string());
    EXPECT_EQ(e.key(), "(root)");
    EXPECT_GE(e.line(), 2);  // at or after the sequence's opening line
  }
  try {
    LoadYamlFile((dir / "none.yaml").string());
    ADD_FAILURE() << "no error for a missing file";
  } catch (const SpecimenYamlError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read the file"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// What YAML and JSON leave to the reader: a key given twice (yaml-cpp would
// hand out the first and drop the second) and a second document (ignored)
// are errors at their line and key; a folder is not a file.
// Integers in base 10 whatever their leading zeros (YAML 1.2's core schema;
// yaml-cpp's own conversion read 0100 as octal 64 and 0x10 as 16), a
// leading '+' allowed; strings, floats, hex and doubled signs are not
// integers.
TEST(YamlFileTest, IntegersAreDecimal) {
  long long v = 0;
  EXPECT_TRUE(DecodeDecimalInteger(YAML::Load("0100"), &v));
  EXPECT_EQ(v, 100);
  EXPECT_TRUE(DecodeDecimalInteger(YAML::Load("+7"), &v));
  EXPECT_EQ(v, 7);
  EXPECT_TRUE(DecodeDecimalInteger(YAML::Load("-12"), &v));
  EXPECT_EQ(v, -12);
  for (const char* bad : {"0x10", "1e3", "2.0", "\"5\"", "!!str 5", "+-1", "abc", "[1]", "99999999999999999999"})
    EXPECT_FALSE(DecodeDecimalInteger(YAML::Load(bad), &v)) << bad;
  unsigned long long u = 0;
  EXPECT_TRUE(DecodeDecimalInteger(YAML::Load("18446744073709551615"), &u));
  EXPECT_EQ(u, 18446744073709551615ull);
  EXPECT_FALSE(DecodeDecimalInteger(YAML::Load("-1"), &u));
}

TEST(YamlFileTest, DuplicateKeysSecondDocumentsAndFoldersAreErrors) {
  const fs::path dir = fs::temp_directory_path() / ("tessera_yaml_file_test2." + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto error_of = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    try {
      LoadYamlFile((dir / name).string());
    } catch (const SpecimenYamlError& e) {
      return e;
    }
    ADD_FAILURE() << "no error for " << text;
    return SpecimenYamlError("", 0, 0, "", "");
  };
  SpecimenYamlError e = error_of("dup.json", "{\"options\": {\"rig\": {\"time_step_s\": 0.01,\n  \"time_step_s\": 0.02}}}");
  EXPECT_EQ(e.key(), "options.rig.time_step_s");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("duplicate key (first given at line 1)"), std::string::npos) << e.what();
  e = error_of("dup_in_list.yaml", "effects:\n  - a: {x: 1, x: 2}\n");
  EXPECT_EQ(e.key(), "effects[0].a.x");
  // A stray ',' had made the loader loop without end (yaml-cpp 0.7).
  e = error_of("comma.json", ",");
  EXPECT_EQ(e.key(), "(root)");
  EXPECT_NE(std::string(e.what()).find("not a YAML document"), std::string::npos) << e.what();
  e = error_of("two.yaml", "a: 1\n---\nb: 2\n");
  EXPECT_EQ(e.key(), "(root)");
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("second YAML document"), std::string::npos) << e.what();
  try {
    LoadYamlFile(dir.string());
    ADD_FAILURE() << "no error for a folder";
  } catch (const SpecimenYamlError& f) {
    EXPECT_NE(std::string(f.what()).find("is a directory"), std::string::npos) << f.what();
  }
  // A trailing "---" with nothing after it is an empty document, not a second one.
  std::ofstream(dir / "trailing.yaml") << "a: 1\n---\n";
  EXPECT_EQ(LoadYamlFile((dir / "trailing.yaml").string())["a"].as<int>(), 1);
  // The same keys in different mappings are fine.
  std::ofstream(dir / "fine.yaml") << "a: {x: 1}\nb: {x: 2}\n";
  EXPECT_EQ(LoadYamlFile((dir / "fine.yaml").string())["b"]["x"].as<int>(), 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tessera
