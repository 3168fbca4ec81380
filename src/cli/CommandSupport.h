#pragma once
// Pieces shared by the commands: option values, error messages, the BVH options and JSON numbers
// (joints.csv and the other output files of a solved trial: skelfit/solver/TrialOutputs.h).

#include <exception>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "Commands.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/TrialOutputs.h"

namespace skelfit::cli {

/// The value of the option at arguments[*i], advancing *i to it; false and `why` ("--out needs a
/// value") when the option is the last argument.
bool optionValue(const Arguments& arguments, size_t* i, std::string* value, std::string* why);

/// The one line for an error caught at the command-line boundary: an InputError's own text
/// ("FILE: problem"), or "context: what" when it names no file.
std::string errorMessage(const std::exception& error, const std::string& context);

/// A name usable as a directory: letters, digits, '-' and '_' kept, other characters '-'; "trial"
/// when nothing is left.
std::string safeName(const std::string& text);

/// A path's extension in lower case (".glb").
std::string lowerExtension(const std::string& path);

/// A JSON number, or null when not finite.
nlohmann::ordered_json finite(double value);

/// Parses a --bvh-units value (mm, cm, m); false when it is none of them.
bool parseBvhUnits(const std::string& text, BvhUnits* units);

/// A finite number >= 0 from `option`'s value `text`; false and a message ("--huber needs a
/// finite number >= 0, not 'x'") otherwise.
bool parseNonNegative(const std::string& option, const std::string& text, double* value,
                      std::string* why);

/// A --threads value: a whole number from 1 to 256; false and a message otherwise.
bool parseThreads(const std::string& text, int* threads, std::string* why);

}  // namespace skelfit::cli
