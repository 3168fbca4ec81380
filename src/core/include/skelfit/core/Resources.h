#pragma once
// Loading templates and marker sets from JSON files or by bundled name.

#include <filesystem>
#include <optional>
#include <string>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Directory of the bundled resources (holding templates/ and markersets/): $SKELFIT_RESOURCES
/// when set and not empty, then <exe dir>/../share/skelfit (installed), then <exe
/// dir>/../../resources (build/bin in a source tree), then the source tree's resources/ recorded
/// at build time.
std::filesystem::path resourceDirectory();

/// Parses a template document ("format": "skelfit-template", docs/file-formats.md); `source`
/// names it in errors. Articulations may come in any order and are stored parents first.
/// Throws InputError: kCorrupt (not JSON, duplicate keys), kVersion (newer format version),
/// kUnsupported (units other than mm), kInvalid (anything else, naming the articulation).
SkeletonTemplate parseTemplate(const std::string& json, const std::string& source);
/// Loads a template by bundled name ("humanoid": <resources>/templates/humanoid.json) or from a
/// file path (anything containing a '/' or ending in ".json"). An unknown bundled name is an
/// InputError (kIo) listing the bundled names.
SkeletonTemplate loadTemplate(const std::string& nameOrPath);
/// Serialises a template to JSON text, angles in degrees (round-trips through parseTemplate).
std::string templateToJson(const SkeletonTemplate& skeleton);

/// Parses a marker-set document ("format": "skelfit-markerset"); errors as parseTemplate's.
MarkerSet parseMarkerSet(const std::string& json, const std::string& source);
/// Loads a marker set by bundled name ("cmu41", "plugin-gait") or from a file path.
MarkerSet loadMarkerSet(const std::string& nameOrPath);
/// Serialises a marker set to JSON text (round-trips through parseMarkerSet).
std::string markerSetToJson(const MarkerSet& markerSet);

/// Names of the bundled marker sets ("cmu41", "opensim-gait2354", "plugin-gait"), sorted.
std::vector<std::string> bundledMarkerSetNames();

/// A bundled marker set and how many of its entries a trial's labels match (MarkerMatch).
struct MarkerSetFit {
  std::string name;
  int matched = 0;      ///< entries matched by a trial label
  int entries = 0;      ///< entries of the set
  std::string subject;  ///< the subject prefixing the matched labels (MarkerMatch::subject)
  int labelled = 0;     ///< the trial's labelled markers (not unlabelled points)

  /// Whether the set names enough of the trial to be offered for it: at least three markers and
  /// a third of the labelled ones (a set naming one "Sternum" of a wheelchair trial's 41 is not).
  bool namesTheTrial() const { return matched >= 3 && 3 * matched >= labelled; }
};
/// The bundled marker set whose entries the labels match most (among equals the one with fewest
/// entries, then the first by name), or nullopt when there is none or no label matches any.
/// Bundled files that cannot be read are skipped. `skelfit fit`'s advice and the studio's choice
/// of a marker set for an opened trial both rest on it.
std::optional<MarkerSetFit> bestBundledMarkerSet(const std::vector<std::string>& labels);

/// Reads a whole text file; InputError (kIo) naming the file when it cannot. Refuses files larger
/// than maxBytes (kInvalid).
std::string readTextFile(const std::filesystem::path& file, size_t maxBytes = 64u << 20);

}  // namespace skelfit
