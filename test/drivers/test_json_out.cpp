// The compact JSON writer of the recording (vcm/drivers/json_out.hpp), read back by nlohmann_json.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>

#include "vcm/drivers/json_out.hpp"

namespace {

using nlohmann::json;
using vcm::drivers::JsonOut;

std::string one(double v) {
  std::string s;
  JsonOut(&s).value(v);
  return s;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(JsonOut, DoublesReadBackToTheSameBits) {
  std::mt19937_64 rng(20261224);
  std::uniform_int_distribution<uint64_t> bits;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int checked = 0;
  for (int i = 0; i < 200000; ++i) {
    double v;
    if (i % 2 == 0) {
      const uint64_t b = bits(rng);
      std::memcpy(&v, &b, sizeof v);  // any bit pattern: every exponent
    } else {
      v = unit(rng) * std::pow(10.0, (i % 40) - 20);  // the magnitudes a vehicle has
    }
    if (!std::isfinite(v)) continue;
    const std::string s = one(v);
    const json j = json::parse(s);
    ASSERT_TRUE(j.is_number_float()) << s;  // read back as a double, never as an integer
    ASSERT_TRUE(same_bits(j.get<double>(), v)) << s;
    ++checked;
  }
  EXPECT_GT(checked, 190000);
}

TEST(JsonOut, WholeNumbersZeroAndTheEdgesOfTheFastPath) {
  EXPECT_EQ(one(0.0), "0.0");
  EXPECT_EQ(one(-0.0), "-0.0");
  EXPECT_EQ(one(1.0), "1.0");
  EXPECT_EQ(one(-42.0), "-42.0");
  EXPECT_EQ(one(0.5), "0.5");
  EXPECT_EQ(one(0.1), "0.1");
  for (double v :
       {999999999999999.0, 1e15, -1e15, 1e16, 1e20, 9007199254740993.0, std::ldexp(1.0, 60), 1e300,
        std::numeric_limits<double>::max(), std::numeric_limits<double>::denorm_min()}) {
    const std::string s = one(v);
    const json j = json::parse(s);
    EXPECT_TRUE(j.is_number_float()) << s;
    EXPECT_TRUE(same_bits(j.get<double>(), v)) << s;
  }
  EXPECT_TRUE(std::signbit(json::parse(one(-0.0)).get<double>()));
  EXPECT_EQ(one(std::numeric_limits<double>::quiet_NaN()), "null");
  EXPECT_EQ(one(std::numeric_limits<double>::infinity()), "null");
  EXPECT_EQ(one(-std::numeric_limits<double>::infinity()), "null");
}

TEST(JsonOut, IntegersBoolsAndNull) {
  std::string s;
  JsonOut(&s)
      .begin_array()
      .value(0)
      .value(-1)
      .value(std::numeric_limits<int64_t>::min())
      .value(std::numeric_limits<uint64_t>::max())
      .value(uint16_t{65535})
      .value(true)
      .value(false)
      .null()
      .end_array();
  EXPECT_EQ(s, "[0,-1,-9223372036854775808,18446744073709551615,65535,true,false,null]");
  const json j = json::parse(s);
  EXPECT_EQ(j[2].get<int64_t>(), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(j[3].get<uint64_t>(), std::numeric_limits<uint64_t>::max());
}

TEST(JsonOut, StringsAreEscapedAndAlwaysValidUtf8) {
  std::string raw = "quote \" backslash \\ slash / newline \n tab \t cr \r bs \b ff \f";
  raw += std::string("nul ") + '\0' + " bell \x07 unit \x1f del \x7f";
  raw += " deg \xc2\xb0 euro \xe2\x82\xac clef \xf0\x9d\x84\x9e";  // 2, 3 and 4 byte sequences
  std::string s;
  JsonOut(&s).value(std::string_view(raw));
  EXPECT_EQ(json::parse(s).get<std::string>(), raw);
  EXPECT_NE(s.find("\\u0000"), std::string::npos);
  EXPECT_NE(s.find("\\u001f"), std::string::npos);

  // Bytes that are not UTF-8: each becomes U+FFFD, the rest is kept.
  const std::pair<std::string, std::string> bad[] = {
      {"a\xff"
       "b",
       "a\xef\xbf\xbd"
       "b"},                                                     // never in UTF-8
      {"\x80", "\xef\xbf\xbd"},                                  // a lone continuation byte
      {"\xc3", "\xef\xbf\xbd"},                                  // cut short at the end
      {"\xc0\xaf", "\xef\xbf\xbd\xef\xbf\xbd"},                  // overlong '/'
      {"\xed\xa0\x80", "\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd"},  // a surrogate
      {"\xf4\x90\x80\x80", "\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd"},  // > U+10FFFF
      {"\xe2\x82"
       "x",
       "\xef\xbf\xbd\xef\xbf\xbd"
       "x"},  // a sequence cut by ASCII
  };
  for (const auto& [in, want] : bad) {
    std::string out;
    JsonOut(&out).value(std::string_view(in));
    EXPECT_EQ(json::parse(out).get<std::string>(), want) << out;
  }
}

TEST(JsonOut, Base64IsRfc4648) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                         {"f", "Zg=="},
                                                         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},
                                                         {"foob", "Zm9vYg=="},
                                                         {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, want] : vectors) {
    std::string s;
    JsonOut(&s).base64(reinterpret_cast<const uint8_t*>(in), std::strlen(in));
    EXPECT_EQ(s, std::string("\"") + want + "\"") << in;
  }
}

TEST(JsonOut, NestedObjectsKeepTheirKeysInOrder) {
  std::string s = "prefix:";  // appended to, not cleared
  JsonOut j(&s);
  j.begin_object().field("z", 1.5).key("a").begin_array();
  j.begin_object().field("name", "x").field("k", 1).end_object();
  j.begin_array().end_array().begin_object().end_object();
  j.end_array().field("b", "two").end_object();
  EXPECT_TRUE(j.complete());
  EXPECT_EQ(s, R"(prefix:{"z":1.5,"a":[{"name":"x","k":1},[],{}],"b":"two"})");
  const json p = json::parse(s.substr(7));
  EXPECT_EQ(p["a"][0]["name"], "x");
}

TEST(JsonOut, MisuseThrowsLogicError) {
  std::string s;
  EXPECT_THROW(JsonOut(&s).begin_object().value(1.0), std::logic_error);  // no key
  EXPECT_THROW(JsonOut(&s).key("k"), std::logic_error);                   // not in an object
  EXPECT_THROW(JsonOut(&s).begin_array().key("k"), std::logic_error);
  EXPECT_THROW(JsonOut(&s).begin_object().key("a").key("b"), std::logic_error);
  EXPECT_THROW(JsonOut(&s).begin_object().key("a").end_object(), std::logic_error);
  EXPECT_THROW(JsonOut(&s).begin_object().end_array(), std::logic_error);
  EXPECT_THROW(JsonOut(&s).end_object(), std::logic_error);
  EXPECT_THROW(JsonOut(&s).value(1.0).value(2.0), std::logic_error);  // two at the top
  JsonOut deep(&s);
  for (int i = 0; i < JsonOut::kMaxDepth; ++i) deep.begin_array();
  EXPECT_THROW(deep.begin_array(), std::logic_error);
  JsonOut open(&s);
  open.begin_object();
  EXPECT_FALSE(open.complete());
}

}  // namespace
