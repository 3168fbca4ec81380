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
  /// An anatomical landmark (a marker over a bony point) rather than a tracking marker (a wand or
  /// cluster marker on soft tissue, such as LTHI or LUPA). Files that do not say take it as
  /// `!noisy`.
  bool landmark = true;
  /// The studio's STATUS: an optional marker may be left off the performer.
  bool optional = false;
};

/// How the labels of a trial relate to a marker set.
///
/// A trial label is compared with the entries after removing its subject prefix (the text up to
/// the last ':') and surrounding spaces, exactly first, then ignoring case. The subject of the
/// trial is the prefix of the first trial marker (in trial order) that matches an entry; markers
/// carrying another subject prefix (a second actor in the same file) are listed as unknown. When
/// several markers of the subject map to the same entry, the first one in trial order wins and
/// the later ones are unknown.
struct MarkerMatch {
  /// Per trial marker: index into MarkerSet::entries(), or -1.
  std::vector<int> entryOfMarker;
  /// Trial markers that are unlabelled points ("*0", "*12", empty labels).
  std::vector<int> unlabelled;
  /// Trial markers with a label the set does not know (extras like "RBAC-1").
  std::vector<int> unknown;
  /// Trial markers of the subject whose label is one of the set's derived points
  /// (MarkerSet::derivedPoints); they are neither matched nor unknown.
  std::vector<int> derived;
  /// Entries of the set that no trial marker matched.
  std::vector<int> absent;
  /// Subject prefix of the matched markers ("Daniel" for "Daniel:LFHD"), empty when unprefixed.
  std::string subject;

  /// Number of entries matched by a trial marker.
  int matchedCount() const;
};

class MarkerSet {
 public:
  const std::string& name() const { return name_; }
  void setName(std::string name) { name_ = std::move(name); }
  /// Name of the template the set was written for (informational; may be empty).
  const std::string& templateName() const { return templateName_; }
  void setTemplateName(std::string name) { templateName_ = std::move(name); }
  const std::string& description() const { return description_; }
  void setDescription(std::string description) { description_ = std::move(description); }

  const std::vector<MarkerSetEntry>& entries() const { return entries_; }
  int size() const { return static_cast<int>(entries_.size()); }
  /// Appends an entry; throws InputError (kInvalid) on a duplicate label (ignoring case), an empty
  /// label or segment, a label with a ':' (reserved for subject prefixes) or looking like an
  /// unlabelled point, or a negative or non-finite weight or position.
  void addEntry(MarkerSetEntry entry);
  /// Index of the entry with this label (exact, then case-insensitive), or -1.
  int find(const std::string& label) const;

  /// The label without a subject prefix (up to the last ':'): "Daniel:LFHD" -> "LFHD".
  static std::string stripSubject(const std::string& label);
  /// True for unlabelled points: empty, "*12", "*0".
  static bool isUnlabelled(const std::string& label);

  /// Points that the protocol's own software computes and writes beside the markers (Plug-in
  /// Gait's segment axes PELO, LFEA, ...). They are rigid with their segments but are no markers,
  /// so the fit leaves them out unless a manual association puts one on a segment.
  const std::vector<std::string>& derivedPoints() const { return derivedPoints_; }
  /// Appends a derived point; throws InputError (kInvalid) on an empty label, one with leading or
  /// trailing spaces or a ':', one looking like an unlabelled point, or one that is already a
  /// derived point or a marker of the set (ignoring case).
  void addDerivedPoint(std::string label);
  /// True when the label, without its subject prefix, names a derived point (ignoring case).
  bool isDerivedPoint(const std::string& label) const;

  /// Matches trial labels to entries, through subject prefixes.
  MarkerMatch match(const std::vector<std::string>& trialLabels) const;

  /// Checks that every entry's segment exists in the template; false and why otherwise.
  /// `why` may be null.
  bool isCompatible(const SkeletonTemplate& skeleton, std::string* why) const;

 private:
  std::string name_;
  std::string templateName_;
  std::string description_;
  std::vector<MarkerSetEntry> entries_;
  std::vector<std::string> derivedPoints_;
};

/// Copies the marker set's attachments (label, position, weight, noisy) onto the template's
/// segments, replacing every marker the template carried. Throws InputError (kInvalid) naming the
/// first entry whose segment the template lacks; the template is unchanged then.
void attachMarkerSet(const MarkerSet& markerSet, SkeletonTemplate* skeleton);

}  // namespace skelfit
