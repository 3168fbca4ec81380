#pragma once
// The partition as the studio edits it: a PartitionRecord (sets by marker label, each optionally
// associated with a segment) made from the solver's rigid sets, edited set by set, and checked
// for conflicts. No Qt here.

#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/Partition.h"

namespace skelfit::app {

/// The record of the rigid sets of a trial for one threshold: each set's labels, and, when a
/// marker set and a template are given, the segment most of its labelled members ride on
/// (assignMarkers()). `expectedSetCount` is stored as given (0: theta was chosen by hand).
PartitionRecord partitionRecord(const MarkerTrial& trial, const PartitionResult& result,
                                bool robustSpread, int expectedSetCount, const MarkerSet* markerSet,
                                const SkeletonTemplate* skeleton);

/// The rigid sets of a trial for a threshold, as a record: what the studio recomputes while theta
/// is dragged (the spreads are computed once per trial).
PartitionRecord recomputePartition(const MarkerTrial& trial, const SpreadMatrix& spreads,
                                   double threshold, bool robustSpread, const MarkerSet* markerSet,
                                   const SkeletonTemplate* skeleton);

/// Moves a marker (by label) out of set `from` into set `to`. The marker leaves `from` (when it
/// is in it) and joins `to` (when not already there); sets left empty are removed. Out-of-range
/// sets change nothing.
PartitionRecord withMarkerMoved(const PartitionRecord& partition, const std::string& label,
                                int from, int to);

/// Associates set `set` with a segment (empty: none).
PartitionRecord withSetSegment(const PartitionRecord& partition, int set,
                               const std::string& segment);

/// What is wrong with each set, one sentence per problem (empty when nothing): another set is
/// associated with the same segment; the marker set puts its members on different segments; the
/// set is associated with a segment the marker set puts none of its members on.
std::vector<std::vector<std::string>> partitionConflicts(const PartitionRecord& partition,
                                                         const MarkerSet* markerSet);

}  // namespace skelfit::app
