#pragma once
// The one JSON parse of every SkelFit document (templates, marker sets, projects, solver
// settings): a nesting limit checked before the JSON library sees the text, duplicate keys
// refused, and error messages of bounded length that name the place (line and column for syntax
// errors, a JSON pointer for duplicate keys).

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace skelfit {

/// Deepest nesting of arrays and objects a document may have.
constexpr int kMaxJsonDepth = 64;

/// Parses a JSON document; `source` names it in errors. Throws InputError naming `source`:
/// kTruncated when the text ends early ("the document ends early (truncated?): line L, column
/// C: ..."), kCorrupt for syntax errors ("not valid JSON: line L, column C: ..."), nesting
/// deeper than kMaxJsonDepth ("line L, column C: JSON nested deeper than 64 levels") and
/// duplicate keys ("duplicate key \"k\" in a JSON object at /a/0"). Every message is one line
/// of at most a few hundred characters, whatever the input.
nlohmann::ordered_json parseJsonDocument(std::string_view text, const std::string& source);

/// Text from a document made printable on one line for an error message: control characters
/// and bytes that are not UTF-8 as \xNN, cut after `maxCharacters` characters with "...".
std::string shortenedForMessage(std::string_view text, size_t maxCharacters = 60);

/// Text from a document, shortened for an error message: in double quotes, control characters
/// and bytes that are not UTF-8 escaped, cut after `maxCharacters` characters with "...".
std::string quotedForMessage(std::string_view text, size_t maxCharacters = 60);

/// A short description of a value for an error message: strings quoted (quotedForMessage),
/// numbers, booleans and null as written, arrays and objects as "an array" / "an object".
std::string describeForMessage(const nlohmann::ordered_json& value);

}  // namespace skelfit
