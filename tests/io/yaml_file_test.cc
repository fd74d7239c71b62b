// Reading a YAML or JSON file whole (io/yaml_file.h).
#include "io/yaml_file.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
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

}  // namespace
}  // namespace tessera
