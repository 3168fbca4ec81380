#include "skelfit/app/document/PartitionEditing.h"

#include <algorithm>
#include <map>
#include <set>

namespace skelfit::app {

PartitionRecord partitionRecord(const MarkerTrial& trial, const PartitionResult& result,
                                bool robustSpread, int expectedSetCount, const MarkerSet* markerSet,
                                const SkeletonTemplate* skeleton) {
  PartitionRecord record;
  record.threshold = result.threshold;
  record.robustSpread = robustSpread;
  record.expectedSetCount = expectedSetCount;
  std::vector<SetAssociation> associations;
  if (markerSet && skeleton) assignMarkers(trial, *markerSet, *skeleton, result, {}, &associations);
  record.sets.resize(result.sets.size());
  for (size_t s = 0; s < result.sets.size(); ++s) {
    for (int m : result.sets[s]) record.sets[s].labels.push_back(trial.labels()[m]);
    if (s < associations.size() && associations[s].segment >= 0) {
      record.sets[s].segment = skeleton->articulation(associations[s].segment).name;
    }
  }
  return record;
}

PartitionRecord recomputePartition(const MarkerTrial& trial, const SpreadMatrix& spreads,
                                   double threshold, bool robustSpread, const MarkerSet* markerSet,
                                   const SkeletonTemplate* skeleton) {
  return partitionRecord(trial, partitionMarkers(spreads, threshold, robustSpread), robustSpread, 0,
                         markerSet, skeleton);
}

PartitionRecord withMarkerMoved(const PartitionRecord& partition, const std::string& label,
                                int from, int to) {
  const int count = static_cast<int>(partition.sets.size());
  if (from < 0 || from >= count || to < 0 || to >= count || from == to) return partition;
  PartitionRecord result = partition;
  std::vector<std::string>& source = result.sets[static_cast<size_t>(from)].labels;
  source.erase(std::remove(source.begin(), source.end(), label), source.end());
  std::vector<std::string>& target = result.sets[static_cast<size_t>(to)].labels;
  if (std::find(target.begin(), target.end(), label) == target.end()) target.push_back(label);
  result.sets.erase(std::remove_if(result.sets.begin(), result.sets.end(),
                                   [](const RigidSetRecord& s) { return s.labels.empty(); }),
                    result.sets.end());
  return result;
}

PartitionRecord withSetSegment(const PartitionRecord& partition, int set,
                               const std::string& segment) {
  PartitionRecord result = partition;
  if (set >= 0 && set < static_cast<int>(result.sets.size())) {
    result.sets[static_cast<size_t>(set)].segment = segment;
  }
  return result;
}

std::vector<std::vector<std::string>> partitionConflicts(const PartitionRecord& partition,
                                                         const MarkerSet* markerSet) {
  const size_t count = partition.sets.size();
  std::vector<std::vector<std::string>> conflicts(count);
  std::map<std::string, std::vector<size_t>> setsOfSegment;
  for (size_t s = 0; s < count; ++s) {
    if (!partition.sets[s].segment.empty()) setsOfSegment[partition.sets[s].segment].push_back(s);
  }
  for (size_t s = 0; s < count; ++s) {
    const RigidSetRecord& set = partition.sets[s];
    if (!set.segment.empty()) {
      for (size_t other : setsOfSegment[set.segment]) {
        if (other == s) continue;
        conflicts[s].push_back("set " + std::to_string(other + 1) + " is also associated with " +
                               set.segment);
      }
    }
    if (!markerSet) continue;
    std::map<std::string, std::vector<std::string>> membersOfSegment;
    for (const std::string& label : set.labels) {
      const int entry = markerSet->find(MarkerSet::stripSubject(label));
      if (entry >= 0) membersOfSegment[markerSet->entries()[entry].segment].push_back(label);
    }
    if (membersOfSegment.size() > 1) {
      std::string sentence = "the marker set puts its markers on different segments:";
      bool first = true;
      for (const auto& [segment, labels] : membersOfSegment) {
        sentence += first ? " " : "; ";
        first = false;
        for (size_t k = 0; k < labels.size(); ++k) sentence += (k ? ", " : "") + labels[k];
        sentence += " on " + segment;
      }
      conflicts[s].push_back(sentence);
    }
    if (!set.segment.empty() && !membersOfSegment.empty() &&
        membersOfSegment.count(set.segment) == 0) {
      conflicts[s].push_back("the marker set puts none of its markers on " + set.segment);
    }
  }
  return conflicts;
}

}  // namespace skelfit::app
