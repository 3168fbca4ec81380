#pragma once
// Partitioning markers into rigid segment sets (paper section 3.1, eq. 1-4).
//
// For markers m1, m2 let d_f(m1, m2) be their distance in frame f, over the frames where both are
// seen. The spread of the pair is
//
//   s(m1, m2) = max_f d_f - min_f d_f                                   (eq. 4)
//
// and its robust spread replaces max/min by the upper/lower percentiles of d_f (1st-99th by
// default), so that a single bad frame does not break a rigid pair. Under a threshold theta the
// relation is R = {(m1, m2) : s(m1, m2) < theta} (eq. 2, 4); the rigid sets are the maximal
// cliques of the graph of R (eq. 1, 3), found by Bron-Kerbosch with pivoting. A marker may belong
// to several maximal sets.
//
// The spread matrix is computed once per trial (the expensive part); recomputing the sets for a
// new theta only rebuilds the graph and enumerates cliques.

#include <cstdint>
#include <string>
#include <vector>

#include "skelfit/core/MarkerCopies.h"
#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Settings of the spread computation.
struct SpreadSettings {
  /// Percentiles (0..1) of the pair distance taken as its robust minimum and maximum.
  double lowerPercentile = 0.01;
  double upperPercentile = 0.99;
  /// Pairs seen together in fewer frames than this are never related (infinite spread).
  int minCommonFrames = 10;
  /// Use every n-th frame (1 = all).
  int frameStride = 1;

  bool isValid(std::string* why) const;
};

/// Symmetric matrix of pair spreads, in mm; infinity where a pair is not seen together enough.
class SpreadMatrix {
 public:
  SpreadMatrix() = default;
  explicit SpreadMatrix(int markerCount);

  int markerCount() const { return markerCount_; }
  /// max - min of the pair distance (eq. 4).
  double spread(int a, int b) const { return spread_[index(a, b)]; }
  /// Percentile range of the pair distance.
  double robustSpread(int a, int b) const { return robust_[index(a, b)]; }
  /// Mean distance of the pair over the frames where both are seen (NaN if never).
  double meanDistance(int a, int b) const { return mean_[index(a, b)]; }
  /// Number of frames where both are seen.
  int commonFrames(int a, int b) const { return common_[index(a, b)]; }

  void set(int a, int b, double spread, double robust, double mean, int common);

 private:
  size_t index(int a, int b) const {
    return static_cast<size_t>(a) * static_cast<size_t>(markerCount_) + static_cast<size_t>(b);
  }
  int markerCount_ = 0;
  std::vector<double> spread_, robust_, mean_;
  std::vector<int> common_;
};

/// Computes the spread matrix of a trial.
SpreadMatrix computeSpreadMatrix(const MarkerTrial& trial, const SpreadSettings& settings = {});

/// A set of vertices as a bitset (any number of vertices).
class VertexSet {
 public:
  VertexSet() = default;
  explicit VertexSet(int size) : size_(size), words_((size + 63) / 64, 0) {}
  int size() const { return size_; }
  bool test(int i) const { return (words_[i >> 6] >> (i & 63)) & 1u; }
  void set(int i) { words_[i >> 6] |= std::uint64_t{1} << (i & 63); }
  void reset(int i) { words_[i >> 6] &= ~(std::uint64_t{1} << (i & 63)); }
  bool empty() const;
  int count() const;
  VertexSet operator&(const VertexSet& other) const;
  /// Number of members shared with other.
  int intersectionCount(const VertexSet& other) const;
  std::vector<int> members() const;
  const std::vector<std::uint64_t>& words() const { return words_; }

 private:
  int size_ = 0;
  std::vector<std::uint64_t> words_;
};

/// Undirected graph as adjacency bitsets (no self loops).
using AdjacencyGraph = std::vector<VertexSet>;

/// Graph of the relation R for a threshold (robust spreads when robust is true).
AdjacencyGraph relationGraph(const SpreadMatrix& spreads, double threshold, bool robust = true);

/// All maximal cliques of a graph (Bron-Kerbosch with Tomita pivoting), each sorted, listed in
/// lexicographic order. Isolated vertices are cliques of size one.
std::vector<std::vector<int>> maximalCliques(const AdjacencyGraph& graph);

/// The rigid sets of markers for one threshold.
struct PartitionResult {
  double threshold = 0.0;
  /// Maximal sets (marker indices), lexicographic order; only sets of at least minSetSize.
  std::vector<std::vector<int>> sets;
  /// Markers that belong to more than one of the sets.
  std::vector<int> sharedMarkers;
  /// Markers in no set (only possible when minSetSize > 1).
  std::vector<int> unassigned;
};

/// Rigid sets for a threshold; sets smaller than minSetSize are dropped.
PartitionResult partitionMarkers(const SpreadMatrix& spreads, double threshold, bool robust = true,
                                 int minSetSize = 1);

/// Searches the threshold that yields expectedCount sets (of at least minSetSize). Every distinct
/// spread value bounds an interval of thresholds with a constant graph; among the intervals that
/// give the expected count the widest one (in log scale) wins, and the threshold returned is its
/// geometric middle. When no interval gives the count, the nearest count wins (ties: the wider
/// interval). Only thresholds within [minThreshold, maxThreshold] are considered.
PartitionResult searchThreshold(const SpreadMatrix& spreads, int expectedCount, bool robust = true,
                                int minSetSize = 1, double minThreshold = 0.1,
                                double maxThreshold = 500.0);

/// Association of a rigid set with a template segment, from the marker set's labels: the segment
/// of most of its labelled members, each voting with its marker-set weight.
struct SetAssociation {
  std::vector<int> markers;  ///< trial marker indices
  /// Articulation index; -1 when no member is labelled or when two segments' votes tie.
  int segment = -1;
  /// Members whose label names another segment than the set's (mislabelled or not rigid).
  std::vector<int> disagreeing;
};

/// Per trial marker: its segment, attachment weight and noisy flag.
struct MarkerAssignment {
  int segment = -1;  ///< articulation index, -1 when unassigned
  double weight = 1.0;
  bool noisy = false;
  /// How the segment was decided: "label", "override", "partition", "" (unassigned),
  /// "duplicate" (unassigned: an exact copy of marker duplicateOf), "model output" (unassigned:
  /// a point the file lists as a program's output, MarkerTrial::isModelOutput) or "derived point"
  /// (unassigned: a point the marker set lists as its protocol's, MarkerSet::derivedPoints).
  std::string source;
  /// The trial marker this one is an exact copy of (duplicateMarkers), or -1.
  int duplicateOf = -1;
};

/// A manual association of one marker (by trial label, subject prefix ignored) with a segment.
struct MarkerOverride {
  std::string label;
  std::string segment;   ///< articulation name; empty to detach the marker
  double weight = -1.0;  ///< negative keeps the marker set's weight
  int noisy = -1;        ///< -1 keeps the marker set's flag, 0/1 sets it
};

/// Associates sets with segments by the weighted majority of their labelled members
/// (SetAssociation), and assigns every trial marker a segment: the manual override, else the
/// marker set's entry for its label (through subject prefixes), else the segment of the
/// associated sets it belongs to when they all agree. Weights and noisy flags come from the
/// marker set entry, then from the override. An exact copy of another marker
/// (duplicateMarkers), a model output and a derived point of the marker set are on no segment
/// unless an override puts them on one; with byRigidSets false, neither is a marker the set does
/// not name.
std::vector<MarkerAssignment> assignMarkers(const MarkerTrial& trial, const MarkerSet& markerSet,
                                            const SkeletonTemplate& skeleton,
                                            const PartitionResult& partition,
                                            const std::vector<MarkerOverride>& overrides,
                                            std::vector<SetAssociation>* associations = nullptr,
                                            bool byRigidSets = true);

}  // namespace skelfit
