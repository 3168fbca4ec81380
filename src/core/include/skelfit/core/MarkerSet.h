#pragma once
// A named marker set: which segment of a template each marker label rides on.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace skelfit {

class SkeletonTemplate;

/// One marker of a marker set.
struct MarkerSetEntry {
  std::string label;
  std::string segment;  ///< articulation name in the template
  double weight = 1.0;  ///< default attachment weight (lower over joints)
  bool noisy = false;   ///< default noisy-class flag
  std::optional<Eigen::Vector3d> localPosition;  ///< nominal position in the segment frame, mm
  std::string description;
};

/// How the labels of a trial relate to a marker set.
struct MarkerMatch {
  /// Per trial marker: index into MarkerSet::entries(), or -1.
  std::vector<int> entryOfMarker;
  /// Trial markers that are unlabelled points ("*0", "*12", empty labels).
  std::vector<int> unlabelled;
  /// Trial markers with a label the set does not know (extras like "RBAC-1").
  std::vector<int> unknown;
  /// Entries of the set that no trial marker matched.
  std::vector<int> absent;
};

class MarkerSet {
 public:
  const std::string& name() const { return name_; }
  void setName(std::string name) { name_ = std::move(name); }
  const std::vector<MarkerSetEntry>& entries() const { return entries_; }
  /// Appends an entry; throws InputError (kInvalid) on a duplicate label.
  void addEntry(MarkerSetEntry entry);
  /// Index of the entry with this label (exact, then case-insensitive), or -1.
  int find(const std::string& label) const;

  /// The label without a subject prefix: "Daniel:LFHD" -> "LFHD".
  static std::string stripSubject(const std::string& label);
  /// True for unlabelled points: empty, "*12", "*0".
  static bool isUnlabelled(const std::string& label);

  /// Matches trial labels to entries, through subject prefixes.
  MarkerMatch match(const std::vector<std::string>& trialLabels) const;

  /// Checks that every entry's segment exists in the template; false and why otherwise.
  bool isCompatible(const SkeletonTemplate& skeleton, std::string* why) const;

 private:
  std::string name_;
  std::vector<MarkerSetEntry> entries_;
};

/// Copies the marker set's attachments onto the template's segments (replacing any there).
void attachMarkerSet(const MarkerSet& markerSet, SkeletonTemplate* skeleton);

}  // namespace skelfit
