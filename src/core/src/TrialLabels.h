#pragma once
// Internal helpers of the trial readers (C3D, TRC): text encodings of labels and labels made
// unique, each repair reported as a warning of the trial.

#include <string>
#include <string_view>
#include <vector>

namespace skelfit::detail {

/// Length of the UTF-8 sequence starting at text[i] (1 to 4), or 0 when the bytes there are
/// not a well-formed one (overlong forms, surrogates and code points above U+10FFFF refused).
std::size_t utf8SequenceLength(std::string_view text, std::size_t i);

/// Whether the text is well-formed UTF-8.
bool isUtf8(std::string_view text);

/// Text in UTF-8: the text itself when it is well-formed UTF-8, else its bytes read as Latin-1
/// (ISO 8859-1) and encoded as UTF-8.
std::string utf8FromUtf8OrLatin1(std::string_view text);

/// Makes labels readable and unique, appending one warning per repair:
/// - a label that is not UTF-8 is read as Latin-1 ("label 3 is not UTF-8: read as Latin-1
///   'Épaule'");
/// - a non-empty label that repeats an earlier one gets the first free suffix _2, _3...
///   ("label 'MTTETE' repeats: marker 12 renamed 'MTTETE_2'"; markers numbered from 1).
/// Empty labels (unlabelled points) stay empty.
void repairLabels(std::vector<std::string>* labels, std::vector<std::string>* warnings);

}  // namespace skelfit::detail
