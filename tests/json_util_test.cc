#include "phongfit/core/json_util.h"

#include <gtest/gtest.h>

#include <string>

#include "phongfit/core/error.h"

namespace phongfit {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseJsonText(text, "f.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ParseJsonTextTest, ParsesLikeNlohmann) {
  const std::string text = R"({"a": [1, 2.5, {"b": null, "c": "x"}], "d": true, "e": {}})";
  EXPECT_EQ(ParseJsonText(text, "f.json"), nlohmann::json::parse(text));
}

TEST(ParseJsonTextTest, DuplicateKeysNameTheirPath) {
  EXPECT_EQ(ErrorOf(R"({"a": 1, "a": 2})"),
            "f.json: a: duplicate key (each key may appear once in an object)");
  EXPECT_EQ(ErrorOf(R"({"a": [0, {"b": 1, "b": 1}]})"),
            "f.json: a[1].b: duplicate key (each key may appear once in an object)");
  // The same key in two objects is fine.
  EXPECT_EQ(ErrorOf(R"([{"a": 1}, {"a": 2}])"), "");
}

TEST(ParseJsonTextTest, DepthIsBounded) {
  const std::string ok = std::string(64, '[') + std::string(64, ']');
  EXPECT_EQ(ErrorOf(ok), "");
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE(ErrorOf(deep).find("nested deeper than 64 levels"), std::string::npos);
}

TEST(ParseJsonTextTest, SyntaxErrorsGiveLineAndColumn) {
  EXPECT_EQ(ErrorOf("{\n  \"a\": [1,\n"),
            "f.json:3:1: invalid JSON: syntax error while parsing value - unexpected end of "
            "input; expected '[', '{', or a literal");
  EXPECT_EQ(ErrorOf("{\"a\": 1e999}"),
            "f.json:1:11: invalid JSON: number overflow parsing '1e999'");
}

TEST(AbbreviateTest, HugeValuesCostNoMoreThanTheMessage) {
  nlohmann::json big = nlohmann::json::array();
  for (int i = 0; i < 1000000; ++i) big.push_back(i);
  const std::string text = Abbreviate(big);
  EXPECT_LE(text.size(), 80u);
  EXPECT_EQ(text.rfind("[0,1,2,3,", 0), 0u) << text;
  EXPECT_EQ(text.substr(text.size() - 3), "...");
  EXPECT_EQ(Abbreviate(nlohmann::json::parse(R"({"k":[1,2]})")), R"({"k":[1,2]})");
}

TEST(JsonNodeTest, UnknownKeyIsPrintable) {
  const nlohmann::json value = {{"a\x01", 1}};
  const JsonNode node(value, "f.json", "");
  try {
    node.CheckObject({"b"});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "f.json: a\\x01: unknown field (known fields: b)");
  }
}

}  // namespace
}  // namespace phongfit
