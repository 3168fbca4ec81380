#include "TrialLabels.h"

#include <unordered_set>

namespace skelfit::detail {

std::size_t utf8SequenceLength(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  if (lead < 0x80) return 1;
  std::size_t length = 0;
  unsigned minimum = 0;
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
    minimum = 0x80;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    minimum = 0x800;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    minimum = 0x10000;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  unsigned code = lead & (0x7Fu >> length);
  for (std::size_t k = 1; k < length; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    code = (code << 6) | (byte(i + k) & 0x3Fu);
  }
  if (code < minimum || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return 0;
  return length;
}

bool isUtf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t length = utf8SequenceLength(text, i);
    if (length == 0) return false;
    i += length;
  }
  return true;
}

std::string utf8FromUtf8OrLatin1(std::string_view text) {
  if (isUtf8(text)) return std::string(text);
  std::string out;
  out.reserve(text.size() * 2);
  for (char c : text) {
    const unsigned char byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      out += c;
    } else {
      out += static_cast<char>(0xC0 | (byte >> 6));
      out += static_cast<char>(0x80 | (byte & 0x3F));
    }
  }
  return out;
}

void repairLabels(std::vector<std::string>* labels, std::vector<std::string>* warnings) {
  for (std::size_t m = 0; m < labels->size(); ++m) {
    std::string& label = (*labels)[m];
    if (isUtf8(label)) continue;
    label = utf8FromUtf8OrLatin1(label);
    warnings->push_back("label " + std::to_string(m + 1) + " is not UTF-8: read as Latin-1 '" +
                        label + "'");
  }
  std::unordered_set<std::string> used(labels->begin(), labels->end());
  std::unordered_set<std::string> seen;
  for (std::size_t m = 0; m < labels->size(); ++m) {
    std::string& label = (*labels)[m];
    if (label.empty() || seen.insert(label).second) continue;
    std::string renamed;
    for (int suffix = 2;; ++suffix) {
      renamed = label + "_" + std::to_string(suffix);
      if (used.count(renamed) == 0) break;
    }
    warnings->push_back("label '" + label + "' repeats: marker " + std::to_string(m + 1) +
                        " renamed '" + renamed + "'");
    label = renamed;
    used.insert(label);
    seen.insert(label);
  }
}

}  // namespace skelfit::detail
