#include "skelfit/core/MarkerSet.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "skelfit/core/Error.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

namespace {

std::string trimmed(const std::string& text) {
  size_t begin = 0, end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
  return text.substr(begin, end - begin);
}

bool equalIgnoringCase(const std::string& a, const std::string& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](unsigned char x, unsigned char y) {
           return std::tolower(x) == std::tolower(y);
         });
}

/// The subject prefix of a label: the text before the last ':', trimmed; empty when none.
std::string subjectOf(const std::string& label) {
  const size_t colon = label.rfind(':');
  return colon == std::string::npos ? std::string() : trimmed(label.substr(0, colon));
}

/// Why a label cannot name a marker or a derived point of a set, or empty.
std::string badLabel(const std::string& label) {
  if (label.empty()) return "empty label";
  if (trimmed(label) != label) return "label has leading or trailing spaces";
  if (label.find(':') != std::string::npos) {
    return "label must not contain ':' (it separates a subject prefix from the label)";
  }
  if (MarkerSet::isUnlabelled(label)) return "label looks like an unlabelled point";
  return {};
}

}  // namespace

int MarkerMatch::matchedCount() const {
  return static_cast<int>(std::count_if(entryOfMarker.begin(), entryOfMarker.end(),
                                        [](int entry) { return entry >= 0; }));
}

void MarkerSet::addDerivedPoint(std::string label) {
  auto fail = [&](const std::string& why) {
    throw InputError(ErrorKind::kInvalid, "", "derived point \"" + label + "\": " + why);
  };
  if (const std::string why = badLabel(label); !why.empty()) fail(why);
  if (find(label) >= 0) fail("is also a marker of the set");
  if (isDerivedPoint(label)) fail("duplicate label");
  derivedPoints_.push_back(std::move(label));
}

bool MarkerSet::isDerivedPoint(const std::string& label) const {
  const std::string bare = stripSubject(label);
  return std::any_of(derivedPoints_.begin(), derivedPoints_.end(),
                     [&](const std::string& point) { return equalIgnoringCase(point, bare); });
}

void MarkerSet::addEntry(MarkerSetEntry entry) {
  auto fail = [&](const std::string& why) {
    throw InputError(ErrorKind::kInvalid, "", "marker \"" + entry.label + "\": " + why);
  };
  if (const std::string why = badLabel(entry.label); !why.empty()) fail(why);
  if (find(entry.label) >= 0) fail("duplicate label");
  if (isDerivedPoint(entry.label)) fail("is also a derived point of the set");
  if (entry.segment.empty()) fail("empty segment name");
  if (!std::isfinite(entry.weight) || entry.weight < 0.0) {
    fail("weight must be finite and not negative");
  }
  if (entry.localPosition && !entry.localPosition->allFinite()) fail("position is not finite");
  entries_.push_back(std::move(entry));
}

int MarkerSet::find(const std::string& label) const {
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].label == label) return static_cast<int>(i);
  }
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (equalIgnoringCase(entries_[i].label, label)) return static_cast<int>(i);
  }
  return -1;
}

std::string MarkerSet::stripSubject(const std::string& label) {
  const size_t colon = label.rfind(':');
  return trimmed(colon == std::string::npos ? label : label.substr(colon + 1));
}

bool MarkerSet::isUnlabelled(const std::string& label) {
  const std::string text = trimmed(label);
  if (text.empty()) return true;
  if (text[0] != '*' || text.size() < 2) return false;
  return std::all_of(text.begin() + 1, text.end(),
                     [](unsigned char c) { return std::isdigit(c) != 0; });
}

MarkerMatch MarkerSet::match(const std::vector<std::string>& trialLabels) const {
  MarkerMatch result;
  result.entryOfMarker.assign(trialLabels.size(), -1);
  std::vector<int> candidate(trialLabels.size(), -1);
  bool haveSubject = false;
  for (size_t i = 0; i < trialLabels.size(); ++i) {
    const std::string bare = stripSubject(trialLabels[i]);
    if (isUnlabelled(bare)) continue;
    candidate[i] = find(bare);
    if (candidate[i] >= 0 && !haveSubject) {
      result.subject = subjectOf(trialLabels[i]);
      haveSubject = true;
    }
  }
  std::vector<bool> taken(entries_.size(), false);
  for (size_t i = 0; i < trialLabels.size(); ++i) {
    const int marker = static_cast<int>(i);
    if (isUnlabelled(stripSubject(trialLabels[i]))) {
      result.unlabelled.push_back(marker);
      continue;
    }
    const int entry = candidate[i];
    const bool ofSubject = subjectOf(trialLabels[i]) == result.subject;
    if (entry < 0 && ofSubject && isDerivedPoint(trialLabels[i])) {
      result.derived.push_back(marker);
      continue;
    }
    if (entry < 0 || taken[entry] || !ofSubject) {
      result.unknown.push_back(marker);
      continue;
    }
    taken[entry] = true;
    result.entryOfMarker[i] = entry;
  }
  for (size_t e = 0; e < entries_.size(); ++e) {
    if (!taken[e]) result.absent.push_back(static_cast<int>(e));
  }
  return result;
}

bool MarkerSet::isCompatible(const SkeletonTemplate& skeleton, std::string* why) const {
  for (const MarkerSetEntry& entry : entries_) {
    if (skeleton.find(entry.segment) < 0) {
      if (why) {
        *why = "marker set \"" + name_ + "\": marker \"" + entry.label + "\" rides on segment \"" +
               entry.segment + "\", which template \"" + skeleton.name() + "\" does not have";
      }
      return false;
    }
  }
  return true;
}

void attachMarkerSet(const MarkerSet& markerSet, SkeletonTemplate* skeleton) {
  std::string why;
  if (!markerSet.isCompatible(*skeleton, &why)) throw InputError(ErrorKind::kInvalid, "", why);
  for (int i = 0; i < skeleton->articulationCount(); ++i) skeleton->articulation(i).markers.clear();
  for (const MarkerSetEntry& entry : markerSet.entries()) {
    MarkerAttachment attachment;
    attachment.label = entry.label;
    attachment.localPosition = entry.localPosition;
    attachment.weight = entry.weight;
    attachment.noisy = entry.noisy;
    skeleton->articulation(skeleton->find(entry.segment)).markers.push_back(attachment);
  }
}

}  // namespace skelfit
