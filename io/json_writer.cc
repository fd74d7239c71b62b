#include "io/json_writer.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace tessera {
namespace {

void Escape(const std::string& s, std::string* out) {
  out->push_back('"');
  for (char c : s) {
    switch (c) {
      case '"': *out += "\\\""; break;
      case '\\': *out += "\\\\"; break;
      case '\n': *out += "\\n"; break;
      case '\t': *out += "\\t"; break;
      case '\r': *out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          *out += buf;
        } else {
          out->push_back(c);
        }
    }
  }
  out->push_back('"');
}

}  // namespace

JsonValue JsonValue::Numbers(const std::vector<double>& xs) {
  JsonValue a = Array();
  for (double x : xs) a.Append(x);
  return a;
}

JsonValue& JsonValue::Set(const std::string& key, JsonValue value) {
  for (auto& m : members_) {
    if (m.first == key) {
      m.second = std::move(value);
      return *this;
    }
  }
  members_.emplace_back(key, std::move(value));
  return *this;
}

JsonValue& JsonValue::Append(JsonValue value) {
  items_.push_back(std::move(value));
  return *this;
}

std::string JsonValue::Dump(int indent) const {
  std::string out;
  DumpTo(&out, indent, 0);
  out.push_back('\n');
  return out;
}

void JsonValue::DumpTo(std::string* out, int indent, int level) const {
  const std::string pad(static_cast<size_t>(indent * (level + 1)), ' ');
  const std::string pad_end(static_cast<size_t>(indent * level), ' ');
  switch (kind_) {
    case Kind::kNull: *out += "null"; break;
    case Kind::kBool: *out += bool_ ? "true" : "false"; break;
    case Kind::kNumber: {
      if (!string_.empty()) {
        *out += string_;  // Unsigned
      } else if (!std::isfinite(number_)) {
        *out += "null";
      } else {
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%.10g", number_);
        for (int digits = 11; exact_ && digits <= 17 && std::strtod(buf, nullptr) != number_; ++digits)
          std::snprintf(buf, sizeof(buf), "%.*g", digits, number_);
        *out += buf;
      }
      break;
    }
    case Kind::kString: Escape(string_, out); break;
    case Kind::kObject: {
      if (members_.empty()) { *out += "{}"; break; }
      *out += "{\n";
      for (size_t i = 0; i < members_.size(); ++i) {
        *out += pad;
        Escape(members_[i].first, out);
        *out += ": ";
        members_[i].second.DumpTo(out, indent, level + 1);
        if (i + 1 < members_.size()) out->push_back(',');
        out->push_back('\n');
      }
      *out += pad_end + "}";
      break;
    }
    case Kind::kArray: {
      if (items_.empty()) { *out += "[]"; break; }
      bool scalars = true;
      for (const JsonValue& v : items_)
        scalars = scalars && v.kind_ != Kind::kObject && v.kind_ != Kind::kArray;
      if (scalars) {
        out->push_back('[');
        for (size_t i = 0; i < items_.size(); ++i) {
          if (i) *out += ", ";
          items_[i].DumpTo(out, indent, level + 1);
        }
        out->push_back(']');
        break;
      }
      *out += "[\n";
      for (size_t i = 0; i < items_.size(); ++i) {
        *out += pad;
        items_[i].DumpTo(out, indent, level + 1);
        if (i + 1 < items_.size()) out->push_back(',');
        out->push_back('\n');
      }
      *out += pad_end + "]";
      break;
    }
  }
}

}  // namespace tessera
