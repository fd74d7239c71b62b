#include "io/yaml_file.h"

#include <charconv>

#include <filesystem>
#include <fstream>
#include <ios>
#include <map>
#include <sstream>
#include <vector>

#include <yaml-cpp/eventhandler.h>

#include "io/specimen_yaml.h"

namespace tessera {

namespace {

// Counts a stream's documents through the parser's events, without
// building them.
class DocumentCounter : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark& mark) override { last_start = mark; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
  YAML::Mark last_start = YAML::Mark::null_mark();
};

// More documents than any file of ours can hold (one, and maybe an empty
// trailing one): the parser is not advancing.
constexpr int kMaxDocuments = 1000;

// Throws at the second of two equal keys in any mapping below `node`.
void CheckNoDuplicateKeys(const std::string& path, const YAML::Node& node, const std::string& where) {
  if (node.IsMap()) {
    std::map<std::string, int> lines;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string key = it->first.IsScalar() ? it->first.Scalar() : "?";
      const std::string at = where.empty() ? key : where + "." + key;
      const YAML::Mark m = it->first.Mark();
      const int line = m.is_null() ? 1 : m.line + 1;
      const auto [first, fresh] = lines.emplace(key, line);
      if (!fresh)
        throw SpecimenYamlError(path, line, m.is_null() ? 1 : m.column + 1, at,
                                "duplicate key (first given at line " + std::to_string(first->second) + ")");
      CheckNoDuplicateKeys(path, it->second, at);
    }
  } else if (node.IsSequence()) {
    for (size_t i = 0; i < node.size(); ++i)
      CheckNoDuplicateKeys(path, node[i], where + "[" + std::to_string(i) + "]");
  }
}

}  // namespace

std::vector<YAML::Node> LoadAllDocuments(const std::string& text) {
  {
    std::istringstream in(text);
    YAML::Parser parser(in);
    DocumentCounter counter;
    int documents = 0;
    while (parser.HandleNextDocument(counter)) {
      if (++documents > kMaxDocuments)
        throw YAML::ParserException(counter.last_start,
                                    "not a YAML document (the parser does not advance; a stray ',' or flow "
                                    "indicator?)");
    }
  }
  return YAML::LoadAll(text);
}

YAML::Node LoadYamlFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw SpecimenYamlError(path, 1, 1, "(root)", "cannot read the file: is a directory");
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw YAML::BadFile(path);
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw YAML::BadFile(path);
    const std::vector<YAML::Node> documents = LoadAllDocuments(text.str());
    for (size_t k = 1; k < documents.size(); ++k) {
      if (documents[k].IsNull()) continue;  // a trailing "---" with nothing after it
      const YAML::Mark m = documents[k].Mark();
      throw SpecimenYamlError(path, m.is_null() ? 1 : m.line + 1, 1, "(root)",
                              "a second YAML document: one document per file");
    }
    const YAML::Node root = documents.empty() ? YAML::Node() : documents[0];
    CheckNoDuplicateKeys(path, root, "");
    return root;
  } catch (const YAML::BadFile&) {
    throw SpecimenYamlError(path, 1, 1, "(root)", "cannot read the file");
  } catch (const YAML::ParserException& e) {
    throw SpecimenYamlError(path, e.mark.line + 1, e.mark.column + 1, "(root)", e.msg);
  } catch (const std::ios_base::failure& e) {
    throw SpecimenYamlError(path, 1, 1, "(root)", std::string("cannot read the file: ") + e.what());
  }
}

bool IsStringScalar(const YAML::Node& n) {
  return n.IsScalar() && (n.Tag() == "!" || n.Tag() == "tag:yaml.org,2002:str");
}

namespace {

template <typename Int>
bool DecodeDecimal(const YAML::Node& n, Int* v) {
  if (!n.IsScalar() || IsStringScalar(n)) return false;
  const std::string& text = n.Scalar();
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') {
    ++first;
    if (first != last && (*first == '+' || *first == '-')) return false;
  }
  if (first == last) return false;
  Int x = 0;
  const auto res = std::from_chars(first, last, x, 10);
  if (res.ec != std::errc() || res.ptr != last) return false;
  *v = x;
  return true;
}

}  // namespace

bool DecodeDecimalInteger(const YAML::Node& n, long long* v) { return DecodeDecimal(n, v); }
bool DecodeDecimalInteger(const YAML::Node& n, unsigned long long* v) { return DecodeDecimal(n, v); }

}  // namespace tessera
