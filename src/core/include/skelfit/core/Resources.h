#pragma once
// Loading templates and marker sets from JSON files or by bundled name.

#include <filesystem>
#include <string>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Directory of the bundled resources: $SKELFIT_RESOURCES, then <exe>/../share/skelfit, then the
/// source tree's resources/ recorded at build time.
std::filesystem::path resourceDirectory();

/// Parses a template document ("format": "skelfit-template"); `source` names it in errors.
SkeletonTemplate parseTemplate(const std::string& json, const std::string& source);
/// Loads a template by bundled name ("humanoid") or from a file path.
SkeletonTemplate loadTemplate(const std::string& nameOrPath);
/// Serialises a template to JSON text (round-trips through parseTemplate).
std::string templateToJson(const SkeletonTemplate& skeleton);

/// Parses a marker-set document ("format": "skelfit-markerset").
MarkerSet parseMarkerSet(const std::string& json, const std::string& source);
/// Loads a marker set by bundled name ("cmu41", "plugin-gait") or from a file path.
MarkerSet loadMarkerSet(const std::string& nameOrPath);
std::string markerSetToJson(const MarkerSet& markerSet);

/// Reads a whole text file; InputError (kIo) naming the file when it cannot. Refuses files larger
/// than maxBytes (kInvalid).
std::string readTextFile(const std::filesystem::path& file, size_t maxBytes = 64u << 20);

}  // namespace skelfit
