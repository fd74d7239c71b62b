#include "io/yaml_file.h"

#include "io/specimen_yaml.h"

namespace tessera {

YAML::Node LoadYamlFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw SpecimenYamlError(path, 1, 1, "(root)", "cannot read the file");
  } catch (const YAML::ParserException& e) {
    throw SpecimenYamlError(path, e.mark.line + 1, e.mark.column + 1, "(root)", e.msg);
  }
}

}  // namespace tessera
