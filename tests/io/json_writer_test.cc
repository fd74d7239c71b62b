// The JSON writer's number formats (io/json_writer.h).
#include "io/json_writer.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace tessera {
namespace {

// A value's text (Dump ends with a newline).
std::string Text(const JsonValue& v) {
  std::string s = v.Dump();
  if (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

TEST(JsonWriterTest, NumbersInTenDigitsExactOnesInTheFewestThatReadBack) {
  const double x = 0.1 + 0.2;  // 0.30000000000000004: 17 digits tell it from 0.3
  EXPECT_EQ(Text(JsonValue(x)), "0.3");
  EXPECT_EQ(Text(JsonValue::Exact(x)), "0.30000000000000004");
  EXPECT_EQ(std::strtod(JsonValue::Exact(x).Dump().c_str(), nullptr), x);
  EXPECT_EQ(Text(JsonValue::Exact(0.02)), "0.02");  // no more digits than it needs
  EXPECT_EQ(Text(JsonValue::Exact(2.5e-5)), "2.5e-05");
  // Every one of a spread of doubles reads back to itself.
  for (double v = 1e-9; v < 1e9; v *= 1.37) {
    const double y = v / 3.0;
    EXPECT_EQ(std::strtod(JsonValue::Exact(y).Dump().c_str(), nullptr), y) << y;
  }
  EXPECT_EQ(Text(JsonValue::Exact(NAN)), "null");
  EXPECT_EQ(Text(JsonValue(std::numeric_limits<double>::infinity())), "null");
}

TEST(JsonWriterTest, UnsignedIntegersKeepAllTheirDigits) {
  // 2^64 - 1 and 2^53 + 1: neither is a double.
  EXPECT_EQ(Text(JsonValue::Unsigned(std::numeric_limits<std::uint64_t>::max())), "18446744073709551615");
  EXPECT_EQ(Text(JsonValue::Unsigned(9007199254740993ULL)), "9007199254740993");
  EXPECT_EQ(Text(JsonValue(static_cast<double>(9007199254740993ULL))), "9.007199255e+15");
  EXPECT_EQ(Text(JsonValue::Unsigned(0)), "0");
  JsonValue o = JsonValue::Object();
  o.Set("seed", JsonValue::Unsigned(1001));
  EXPECT_EQ(Text(o), "{\n  \"seed\": 1001\n}");
}

}  // namespace
}  // namespace tessera
