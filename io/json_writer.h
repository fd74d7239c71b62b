#pragma once
// A small JSON writer for Tessera's result files: insertion-ordered objects,
// numbers in %.10g (so reruns are byte-identical), or, made with Exact, in
// the fewest digits (10 to 17) that read back to the same double (inputs
// such as options, which a rerun must get back exactly), and 64-bit
// unsigned integers (seeds) in all their digits; non-finite numbers written
// as null (JSON has no NaN).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace tessera {

class JsonValue {
 public:
  JsonValue() : kind_(Kind::kNull) {}
  JsonValue(double v) : kind_(Kind::kNumber), number_(v) {}
  JsonValue(int v) : kind_(Kind::kNumber), number_(v) {}
  JsonValue(bool v) : kind_(Kind::kBool), bool_(v) {}
  JsonValue(const char* v) : kind_(Kind::kString), string_(v) {}
  JsonValue(std::string v) : kind_(Kind::kString), string_(std::move(v)) {}
  static JsonValue Object() { JsonValue v; v.kind_ = Kind::kObject; return v; }
  static JsonValue Array() { JsonValue v; v.kind_ = Kind::kArray; return v; }
  static JsonValue Numbers(const std::vector<double>& xs);
  // An integer written in all its digits (a double holds 53 bits).
  static JsonValue Unsigned(std::uint64_t v) {
    JsonValue j(static_cast<double>(v));
    j.string_ = std::to_string(v);
    return j;
  }
  // A number written so that it reads back exactly (see above).
  static JsonValue Exact(double v) {
    JsonValue j(v);
    j.exact_ = true;
    return j;
  }

  // Object: sets key (appends, or replaces an existing key).
  JsonValue& Set(const std::string& key, JsonValue value);
  // Array: appends.
  JsonValue& Append(JsonValue value);

  std::string Dump(int indent = 2) const;

 private:
  enum class Kind { kNull, kNumber, kBool, kString, kObject, kArray };
  void DumpTo(std::string* out, int indent, int level) const;
  Kind kind_;
  double number_ = 0.0;
  bool exact_ = false;
  bool bool_ = false;
  std::string string_;  // a string's text, or an Unsigned number's digits
  std::vector<std::pair<std::string, JsonValue>> members_;
  std::vector<JsonValue> items_;
};

}  // namespace tessera
