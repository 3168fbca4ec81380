// The shared JSON parse of every document (templates, marker sets, projects, solver settings):
// nesting limit, duplicate keys with their JSON pointer, syntax errors with their line, and
// error messages of bounded length whatever the input holds.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/JsonDocument.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;

namespace {

InputError errorOf(const std::function<void()>& read) {
  try {
    read();
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "no InputError";
  return InputError(ErrorKind::kIo, "", "");
}

// `{"format": [[[...]]]}` with the value nested `levels` deep.
std::string deepFormat(int levels) {
  return "{\"format\": " + std::string(levels, '[') + std::string(levels, ']') + "}";
}

}  // namespace

TEST(JsonDocument, DeepNestingIsRefusedByEveryReaderWithItsPlace) {
  // The 64th '[' opens level 65: byte 11 + 63 = 74, column 75.
  const std::string expected = "line 1, column 75: JSON nested deeper than 64 levels";
  const std::string deep = deepFormat(100000);
  InputError error = errorOf([&] { parseTemplate(deep, "deep-template.json"); });
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_EQ(error.file(), "deep-template.json");
  EXPECT_EQ(error.problem(), expected);
  error = errorOf([&] { parseMarkerSet(deep, "deep-markerset.json"); });
  EXPECT_EQ(error.file(), "deep-markerset.json");
  EXPECT_EQ(error.problem(), expected);
  error = errorOf([&] { parseProject(deep, "/somewhere/deep.skelfit"); });
  EXPECT_EQ(error.file(), "/somewhere/deep.skelfit");
  EXPECT_EQ(error.problem(), expected);
  error = errorOf([&] { globalSettingsFromJson(deep, "actor.skelfit"); });
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_EQ(error.what(), "actor.skelfit: global settings: " + expected);
  error = errorOf([&] { localSettingsFromJson(deep, "actor.skelfit"); });
  EXPECT_EQ(error.what(), "actor.skelfit: local settings: " + expected);

  // On the second line, and exactly at the limit: 63 levels inside the object read.
  error = errorOf([&] { parseJsonDocument("{\n  \"a\": " + std::string(70, '{'), "f.json"); });
  EXPECT_EQ(error.problem(), "line 2, column 71: JSON nested deeper than 64 levels");
  EXPECT_NO_THROW(parseJsonDocument(deepFormat(63), "f.json"));
  EXPECT_THROW(parseJsonDocument(deepFormat(64), "f.json"), InputError);
  // Brackets inside strings do not count.
  EXPECT_NO_THROW(parseJsonDocument("{\"a\": \"" + std::string(1000, '[') + "\\\"[\"}", "f.json"));
}

TEST(JsonDocument, DuplicateKeysNameTheirJsonPointer) {
  InputError error = errorOf([] {
    parseJsonDocument(R"({"a": [1, {"b": 2}, {"c/d": 3, "c/d": 4}]})", "dup.json");
  });
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_EQ(error.problem(), "duplicate key \"c/d\" in a JSON object at /a/2/c~1d");
  error = errorOf([] { parseJsonDocument(R"({"x": 1, "x": 2})", "dup.json"); });
  EXPECT_EQ(error.problem(), "duplicate key \"x\" in a JSON object at /x");
  // Keys may repeat in different objects.
  EXPECT_NO_THROW(parseJsonDocument(R"([{"x": 1}, {"x": 2}, [[{"x": 3}]]])", "ok.json"));
}

TEST(JsonDocument, SyntaxErrorsNameTheLineAndColumn) {
  InputError error = errorOf([] { parseJsonDocument("{\"a\": 1,\n \"b\": tru}", "bad.json"); });
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_EQ(error.problem(),
            "not valid JSON: line 2, column 10: syntax error while parsing value - invalid "
            "literal; last read: '\"b\": tru}'");
  error = errorOf([] { parseJsonDocument("{\"a\": [1, 2", "cut.json"); });
  EXPECT_EQ(error.kind(), ErrorKind::kTruncated);
  EXPECT_EQ(error.problem(),
            "the document ends early (truncated?): line 1, column 12: syntax error while parsing "
            "array - unexpected end of input; expected ']'");
  // Cut inside a token: a key, a string value, a number, a literal.
  for (const char* cut : {"{\"a\": 1, \"descript", "{\"a\": \"left acro", "{\"a\": [1, 2.",
                          "{\"a\": tr", "{\"a\": -"}) {
    error = errorOf([&] { parseJsonDocument(cut, "cut.json"); });
    EXPECT_EQ(error.kind(), ErrorKind::kTruncated) << cut << ": " << error.what();
    EXPECT_EQ(error.problem().rfind("the document ends early (truncated?): ", 0), 0u) << cut;
  }
  // Text after a whole document is no cut.
  error = errorOf([] { parseJsonDocument("{\"a\": 1}x", "tail.json"); });
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt) << error.what();
}

TEST(JsonDocument, MessagesStayShortWhateverTheInput) {
  const std::string huge(100000, 'x');
  // A huge string where the format is expected: quoted, cut, and the line stays short.
  InputError error = errorOf([&] {
    parseTemplate("{\"format\": \"" + huge + "\"}", "t.json");
  });
  EXPECT_EQ(error.problem(), "\"format\" is \"" + std::string(60, 'x') +
                                 "...\", expected \"skelfit-template\"");
  // A huge invalid token: the library's text is cut.
  error = errorOf([&] { parseJsonDocument("{\"a\": " + huge + "}", "t.json"); });
  EXPECT_LT(error.problem().size(), 260u) << error.problem();
  EXPECT_EQ(error.problem().rfind("not valid JSON: line 1, column 7: syntax error", 0), 0u);
  // A number too large for a double, written with 100000 digits.
  error = errorOf([&] { parseJsonDocument("[1" + std::string(100000, '0') + "]", "t.json"); });
  EXPECT_EQ(error.problem().rfind("not valid JSON: number overflow parsing '1000", 0), 0u);
  EXPECT_LT(error.problem().size(), 260u) << error.problem();
  // A huge duplicate key, and a huge unknown field holding newlines and stray bytes.
  error = errorOf([&] {
    parseJsonDocument("{\"" + huge + "\": 1, \"" + huge + "\": 2}", "t.json");
  });
  EXPECT_LT(error.problem().size(), 260u) << error.problem();
  error = errorOf([&] {
    parseMarkerSet(R"({"format": "skelfit-markerset", "version": 1, "a\nb": 1, ")" + huge +
                       "\": 2}",
                   "m.json");
  });
  EXPECT_LT(error.problem().size(), 300u) << error.problem();
  EXPECT_EQ(error.problem().find('\n'), std::string::npos) << error.problem();
  // Non-string values of the wrong kind are described, not dumped.
  error = errorOf([&] {
    std::string numbers = "1";
    for (int i = 0; i < 20000; ++i) numbers += ", 1";
    parseTemplate("{\"format\": [" + numbers + "]}", "t.json");
  });
  EXPECT_EQ(error.problem(), "\"format\" is an array, expected \"skelfit-template\"");
}

TEST(JsonDocument, TextForMessagesIsPrintableAndBounded) {
  EXPECT_EQ(quotedForMessage("abc"), "\"abc\"");
  EXPECT_EQ(quotedForMessage("a\"b"), "\"a\\\"b\"");
  EXPECT_EQ(quotedForMessage("line\nbreak\t\x01"), "\"line\\x0abreak\\x09\\x01\"");
  EXPECT_EQ(quotedForMessage("\xC3\x89t\xE9"), "\"\xC3\x89t\\xe9\"");  // UTF-8 kept, stray byte
  EXPECT_EQ(quotedForMessage(std::string(100, 'y'), 10), "\"yyyyyyyyyy...\"");
  // An escape counts four characters: the cut comes before it would pass the bound.
  EXPECT_EQ(shortenedForMessage("abc\x01\x02", 8), "abc\\x01...");
  EXPECT_EQ(describeForMessage(nlohmann::ordered_json(12.5)), "12.5");
  EXPECT_EQ(describeForMessage(nlohmann::ordered_json(nullptr)), "null");
  EXPECT_EQ(describeForMessage(nlohmann::ordered_json::object()), "an object");
}
