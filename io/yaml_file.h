#pragma once
// A YAML (or JSON) file read whole, its failures as the loaders' errors.
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace tessera {

// The document of `path`. @throws SpecimenYamlError (io/specimen_yaml.h)
// with key "(root)": "cannot read the file" (a folder included), or the
// parser's message at its line and column; and at the key, a key given
// twice in one mapping (YAML and JSON leave it to the reader, which would
// take the first and drop the other silently) or a second document.
YAML::Node LoadYamlFile(const std::string& path);

// YAML::LoadAll(text), but never endless: yaml-cpp 0.7's parser does not
// advance past a stray flow indicator at the top (the text ","), returning
// empty documents without end and growing without bound. Such a text
// throws YAML::ParserException at the indicator instead ("not a YAML
// document"); every other text gives LoadAll's documents, or its exception.
std::vector<YAML::Node> LoadAllDocuments(const std::string& text);

// Whether the file marks scalar `n` as a string: quoted ('12', "12"; tag
// "!") or tagged !!str (`!!str 12`). Such a value is never read as a
// number or a truth value, whatever its text.
bool IsStringScalar(const YAML::Node& n);

// An integer scalar read in base 10 (YAML 1.2's core schema: an optional
// sign and digits, so 0100 is one hundred; yaml-cpp's own conversion reads
// it as octal 64, and 0x10 as hex): false for anything else, a string
// scalar (quoted or !!str) or a value outside long long.
bool DecodeDecimalInteger(const YAML::Node& n, long long* v);
// The same for a non-negative one up to 2^64 - 1 (a seed): no sign but '+'.
bool DecodeDecimalInteger(const YAML::Node& n, unsigned long long* v);

}  // namespace tessera
