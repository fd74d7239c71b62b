#pragma once
// A YAML (or JSON) file read whole, its failures as the loaders' errors.
#include <string>

#include <yaml-cpp/yaml.h>

namespace tessera {

// The document of `path`. @throws SpecimenYamlError (io/specimen_yaml.h)
// with key "(root)": "cannot read the file", or the parser's message at
// its line and column.
YAML::Node LoadYamlFile(const std::string& path);

}  // namespace tessera
