#include "skelfit/core/JsonDocument.h"

#include <cctype>
#include <set>
#include <string_view>
#include <vector>

#include "TrialLabels.h"
#include "skelfit/core/Error.h"

namespace skelfit {

namespace {

using Json = nlohmann::ordered_json;

constexpr size_t kMaxLibraryMessage = 200;  // characters kept of the JSON library's own text
constexpr size_t kMaxPointer = 120;         // characters of a JSON pointer in a message

/// Text made printable on one line (control characters and stray bytes as \xNN) and cut after
/// maxCharacters characters of output (an escape counts 4) with "...".
std::string printableLine(std::string_view text, size_t maxCharacters) {
  static const char* const kHex = "0123456789abcdef";
  std::string out;
  size_t characters = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t length = detail::utf8SequenceLength(text, i);
    const unsigned char c = static_cast<unsigned char>(text[i]);
    const bool escaped = length == 0 || c < 0x20 || c == 0x7F;
    if (characters + (escaped ? 4 : 1) > maxCharacters) {
      out += "...";
      break;
    }
    if (escaped) {
      out.append("\\x").append(1, kHex[c >> 4]).append(1, kHex[c & 15]);
      i += 1;
      characters += 4;
    } else {
      out.append(text.substr(i, length));
      i += length;
      characters += 1;
    }
  }
  return out;
}

/// Line and column (1-based, columns in bytes) of offset `at`.
std::string place(std::string_view text, size_t at) {
  size_t line = 1;
  size_t lineStart = 0;
  for (size_t i = 0; i < at && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      lineStart = i + 1;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(at - lineStart + 1);
}

/// Refuses nesting deeper than kMaxJsonDepth before the JSON library (which would recurse over
/// it when the value is dumped or destroyed) sees the text.
void checkNesting(std::string_view text, const std::string& source) {
  int depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        inString = false;
      }
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) {
        throw InputError(ErrorKind::kCorrupt, source,
                         place(text, i) + ": JSON nested deeper than " +
                             std::to_string(kMaxJsonDepth) + " levels");
      }
    } else if (c == ']' || c == '}') {
      if (depth > 0) --depth;
    }
  }
}

/// Where the parser is, as a JSON pointer: one entry per open array or object.
struct Level {
  bool object = false;
  std::set<std::string> keys;  // objects: the keys seen
  std::string key;             // objects: the current key
  long long index = -1;        // arrays: the current element
};

std::string pointerToken(const std::string& token) {
  std::string escaped;
  for (char c : token) {
    if (c == '~') {
      escaped += "~0";
    } else if (c == '/') {
      escaped += "~1";
    } else {
      escaped += c;
    }
  }
  return printableLine(escaped, 40);
}

std::string pointer(const std::vector<Level>& levels) {
  std::vector<std::string> tokens;
  for (const Level& level : levels) {
    tokens.push_back(level.object ? pointerToken(level.key) : std::to_string(level.index));
  }
  std::string out;
  for (const std::string& token : tokens) out += "/" + token;
  if (out.size() <= kMaxPointer) return out.empty() ? "/" : out;
  // Keep the first and the last tokens that fit, and mark the cut.
  std::string head = "/" + tokens.front();
  std::string tail;
  for (size_t k = tokens.size(); k-- > 1;) {
    const std::string next = "/" + tokens[k] + tail;
    if (head.size() + next.size() + 4 > kMaxPointer) break;
    tail = next;
  }
  return head + "/..." + tail;
}

/// The JSON library's message without its "[json.exception.parse_error.101] parse error at "
/// prefix, printable and bounded.
std::string libraryMessage(const std::exception& error) {
  std::string message = error.what();
  const size_t bracket = message.find("] ");
  if (bracket != std::string::npos) message = message.substr(bracket + 2);
  const std::string prefix = "parse error at ";
  if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
  return printableLine(message, kMaxLibraryMessage);
}

}  // namespace

std::string shortenedForMessage(std::string_view text, size_t maxCharacters) {
  return printableLine(text, maxCharacters);
}

std::string quotedForMessage(std::string_view text, size_t maxCharacters) {
  std::string inner = printableLine(text, maxCharacters);
  std::string out = "\"";
  for (char c : inner) {
    if (c == '"') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string describeForMessage(const Json& value) {
  if (value.is_string()) return quotedForMessage(value.get_ref<const std::string&>());
  if (value.is_array()) return "an array";
  if (value.is_object()) return "an object";
  return printableLine(value.dump(), 40);  // null, booleans and numbers are short
}

Json parseJsonDocument(std::string_view text, const std::string& source) {
  checkNesting(text, source);
  std::vector<Level> levels;
  const auto enterValue = [&]() {
    if (!levels.empty() && !levels.back().object) ++levels.back().index;
  };
  auto callback = [&](int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        enterValue();
        levels.emplace_back();
        levels.back().object = true;
        break;
      case Json::parse_event_t::array_start:
        enterValue();
        levels.emplace_back();
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!levels.empty()) levels.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!levels.empty()) {
          Level& level = levels.back();
          level.key = parsed.get<std::string>();
          if (!level.keys.insert(level.key).second) {
            throw InputError(ErrorKind::kCorrupt, source,
                             "duplicate key " + quotedForMessage(level.key) +
                                 " in a JSON object at " + pointer(levels));
          }
        }
        break;
      case Json::parse_event_t::value:
        enterValue();
        break;
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), callback);
  } catch (const Json::parse_error& error) {
    const std::string message = libraryMessage(error);
    // A document cut short fails at the end of the input: between tokens ("unexpected end of
    // input") or inside one that the text ends in: a string, a number, or a literal of which
    // the text ends with a proper prefix. Text after a whole document ("unexpected 'x';
    // expected end of input") or a bad token that happens to end it ("tru}") is no cut.
    const auto endsInToken = [&]() {
      if (message.find("missing closing quote") != std::string::npos) return true;
      const char last = text.empty() ? '\0' : text.back();
      if (message.find("invalid number") != std::string::npos) {
        return std::isdigit(static_cast<unsigned char>(last)) || last == '.' || last == '-' ||
               last == '+' || last == 'e' || last == 'E';
      }
      if (message.find("invalid literal") != std::string::npos) {
        size_t start = text.size();
        while (start > 0 && std::isalpha(static_cast<unsigned char>(text[start - 1]))) --start;
        const std::string_view tail = text.substr(start);
        for (const std::string_view word : {"true", "false", "null"}) {
          if (!tail.empty() && tail.size() < word.size() && word.substr(0, tail.size()) == tail) {
            return true;
          }
        }
      }
      return false;
    };
    const bool atEnd = error.byte >= text.size() &&
                       (message.find("unexpected end of input") != std::string::npos ||
                        endsInToken());
    throw InputError(
        atEnd ? ErrorKind::kTruncated : ErrorKind::kCorrupt, source,
        (atEnd ? "the document ends early (truncated?): " : "not valid JSON: ") + message);
  } catch (const Json::exception& error) {
    // Number overflow ("number overflow parsing '1e999'").
    throw InputError(ErrorKind::kCorrupt, source, "not valid JSON: " + libraryMessage(error));
  }
}

}  // namespace skelfit
