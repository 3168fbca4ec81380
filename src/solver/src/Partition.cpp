#include "skelfit/solver/Partition.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>

namespace skelfit {

bool SpreadSettings::isValid(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (!(lowerPercentile >= 0.0 && lowerPercentile < upperPercentile && upperPercentile <= 1.0)) {
    return fail("percentiles must satisfy 0 <= lower < upper <= 1");
  }
  if (minCommonFrames < 2) return fail("minCommonFrames must be at least 2");
  if (frameStride < 1) return fail("frameStride must be at least 1");
  return true;
}

SpreadMatrix::SpreadMatrix(int markerCount)
    : markerCount_(markerCount),
      spread_(static_cast<size_t>(markerCount) * markerCount,
              std::numeric_limits<double>::infinity()),
      robust_(spread_),
      mean_(spread_.size(), std::numeric_limits<double>::quiet_NaN()),
      common_(spread_.size(), 0) {
  for (int i = 0; i < markerCount; ++i) set(i, i, 0.0, 0.0, 0.0, 0);
}

void SpreadMatrix::set(int a, int b, double spread, double robust, double mean, int common) {
  for (size_t k : {index(a, b), index(b, a)}) {
    spread_[k] = spread;
    robust_[k] = robust;
    mean_[k] = mean;
    common_[k] = common;
  }
}

namespace {

// Value at a fraction (0..1) of the sorted order of values (nearest rank), reordering values.
double percentile(std::vector<double>& values, size_t count, double fraction) {
  const size_t rank = std::min(count - 1, static_cast<size_t>(std::lround(fraction * (count - 1))));
  std::nth_element(values.begin(), values.begin() + rank, values.begin() + count);
  return values[rank];
}

}  // namespace

SpreadMatrix computeSpreadMatrix(const MarkerTrial& trial, const SpreadSettings& settings) {
  const int markers = trial.markerCount();
  SpreadMatrix result(markers);
  const int stride = std::max(1, settings.frameStride);
  const int frames = (trial.frameCount() + stride - 1) / stride;
  // Marker-major copies of the coordinates, for contiguous pair loops.
  std::vector<float> coordinates(static_cast<size_t>(markers) * frames * 3);
  std::vector<std::uint8_t> seen(static_cast<size_t>(markers) * frames);
  // A model output (a program's angle, force or virtual point) is related to no marker.
  for (int f = 0, k = 0; f < trial.frameCount(); f += stride, ++k) {
    for (int m = 0; m < markers; ++m) {
      const size_t at = static_cast<size_t>(m) * frames + k;
      seen[at] = !trial.isMissing(f, m) && !trial.isModelOutput(m);
      const Eigen::Vector3d& p = trial.position(f, m);
      for (int c = 0; c < 3; ++c) coordinates[at * 3 + c] = seen[at] ? static_cast<float>(p[c]) : 0;
    }
  }
  std::vector<double> distances(frames);
  for (int a = 0; a < markers; ++a) {
    const float* pa = coordinates.data() + static_cast<size_t>(a) * frames * 3;
    const std::uint8_t* sa = seen.data() + static_cast<size_t>(a) * frames;
    for (int b = a + 1; b < markers; ++b) {
      const float* pb = coordinates.data() + static_cast<size_t>(b) * frames * 3;
      const std::uint8_t* sb = seen.data() + static_cast<size_t>(b) * frames;
      size_t count = 0;
      double low = std::numeric_limits<double>::infinity(), high = -low, sum = 0.0;
      for (int k = 0; k < frames; ++k) {
        if (!(sa[k] & sb[k])) continue;
        const float dx = pa[3 * k] - pb[3 * k], dy = pa[3 * k + 1] - pb[3 * k + 1],
                    dz = pa[3 * k + 2] - pb[3 * k + 2];
        const double d = std::sqrt(static_cast<double>(dx * dx + dy * dy + dz * dz));
        distances[count++] = d;
        low = std::min(low, d);
        high = std::max(high, d);
        sum += d;
      }
      if (count == 0) continue;
      const double mean = sum / count;
      if (static_cast<int>(count) < settings.minCommonFrames) {
        result.set(a, b, std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::infinity(), mean, static_cast<int>(count));
        continue;
      }
      const double upper = percentile(distances, count, settings.upperPercentile);
      const double lower = percentile(distances, count, settings.lowerPercentile);
      result.set(a, b, high - low, upper - lower, mean, static_cast<int>(count));
    }
  }
  return result;
}

bool VertexSet::empty() const {
  for (auto w : words_) {
    if (w) return false;
  }
  return true;
}

int VertexSet::count() const {
  int n = 0;
  for (auto w : words_) n += std::popcount(w);
  return n;
}

VertexSet VertexSet::operator&(const VertexSet& other) const {
  VertexSet out(size_);
  for (size_t i = 0; i < words_.size(); ++i) out.words_[i] = words_[i] & other.words_[i];
  return out;
}

int VertexSet::intersectionCount(const VertexSet& other) const {
  int n = 0;
  for (size_t i = 0; i < words_.size(); ++i) n += std::popcount(words_[i] & other.words_[i]);
  return n;
}

std::vector<int> VertexSet::members() const {
  std::vector<int> out;
  for (size_t w = 0; w < words_.size(); ++w) {
    std::uint64_t bits = words_[w];
    while (bits) {
      out.push_back(static_cast<int>(w * 64 + std::countr_zero(bits)));
      bits &= bits - 1;
    }
  }
  return out;
}

AdjacencyGraph relationGraph(const SpreadMatrix& spreads, double threshold, bool robust) {
  const int n = spreads.markerCount();
  AdjacencyGraph graph(n, VertexSet(n));
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const double s = robust ? spreads.robustSpread(a, b) : spreads.spread(a, b);
      if (s < threshold) {
        graph[a].set(b);
        graph[b].set(a);
      }
    }
  }
  return graph;
}

namespace {

// Bron-Kerbosch with pivoting: r the growing clique, p the candidates, x the excluded vertices.
void bronKerbosch(const AdjacencyGraph& graph, std::vector<int>& r, VertexSet p, VertexSet x,
                  std::vector<std::vector<int>>* out) {
  if (p.empty() && x.empty()) {
    std::vector<int> clique = r;
    std::sort(clique.begin(), clique.end());
    out->push_back(std::move(clique));
    return;
  }
  // Pivot: the vertex of p or x with the most neighbours in p.
  int pivot = -1, best = -1;
  for (const VertexSet* set : {&p, &x}) {
    for (int u : set->members()) {
      const int c = graph[u].intersectionCount(p);
      if (c > best) {
        best = c;
        pivot = u;
      }
    }
  }
  for (int v : p.members()) {
    if (graph[pivot].test(v)) continue;
    r.push_back(v);
    bronKerbosch(graph, r, p & graph[v], x & graph[v], out);
    r.pop_back();
    p.reset(v);
    x.set(v);
  }
}

}  // namespace

std::vector<std::vector<int>> maximalCliques(const AdjacencyGraph& graph) {
  const int n = static_cast<int>(graph.size());
  std::vector<std::vector<int>> cliques;
  if (n == 0) return cliques;
  VertexSet all(n);
  for (int i = 0; i < n; ++i) all.set(i);
  std::vector<int> r;
  bronKerbosch(graph, r, all, VertexSet(n), &cliques);
  std::sort(cliques.begin(), cliques.end());
  return cliques;
}

PartitionResult partitionMarkers(const SpreadMatrix& spreads, double threshold, bool robust,
                                 int minSetSize) {
  PartitionResult result;
  result.threshold = threshold;
  const int n = spreads.markerCount();
  std::vector<int> membership(n, 0);
  for (auto& clique : maximalCliques(relationGraph(spreads, threshold, robust))) {
    if (static_cast<int>(clique.size()) < minSetSize) continue;
    for (int m : clique) ++membership[m];
    result.sets.push_back(std::move(clique));
  }
  for (int m = 0; m < n; ++m) {
    if (membership[m] > 1) result.sharedMarkers.push_back(m);
    if (membership[m] == 0) result.unassigned.push_back(m);
  }
  return result;
}

PartitionResult searchThreshold(const SpreadMatrix& spreads, int expectedCount, bool robust,
                                int minSetSize, double minThreshold, double maxThreshold) {
  const int n = spreads.markerCount();
  std::vector<double> values;
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const double s = robust ? spreads.robustSpread(a, b) : spreads.spread(a, b);
      if (std::isfinite(s) && s > minThreshold && s < maxThreshold) values.push_back(s);
    }
  }
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  // Interval k spans (bounds[k], bounds[k+1]]; thresholds in it give the same graph.
  std::vector<double> bounds;
  bounds.push_back(minThreshold);
  bounds.insert(bounds.end(), values.begin(), values.end());
  bounds.push_back(maxThreshold);
  double bestThreshold = minThreshold, bestWidth = -1.0;
  int bestMiss = std::numeric_limits<int>::max();
  for (size_t k = 0; k + 1 < bounds.size(); ++k) {
    const double low = std::max(bounds[k], 1e-9), high = bounds[k + 1];
    if (!(high > low)) continue;
    const double threshold = std::sqrt(low * high);
    const int count =
        static_cast<int>(partitionMarkers(spreads, threshold, robust, minSetSize).sets.size());
    const int miss = std::abs(count - expectedCount);
    const double width = std::log(high / low);
    if (miss < bestMiss || (miss == bestMiss && width > bestWidth)) {
      bestMiss = miss;
      bestWidth = width;
      bestThreshold = threshold;
    }
  }
  return partitionMarkers(spreads, bestThreshold, robust, minSetSize);
}

std::vector<MarkerAssignment> assignMarkers(const MarkerTrial& trial, const MarkerSet& markerSet,
                                            const SkeletonTemplate& skeleton,
                                            const PartitionResult& partition,
                                            const std::vector<MarkerOverride>& overrides,
                                            std::vector<SetAssociation>* associations,
                                            bool byRigidSets) {
  const int n = trial.markerCount();
  std::vector<MarkerAssignment> out(n);
  const MarkerMatch match = markerSet.match(trial.labels());
  const std::vector<int> copyOf = duplicateMarkers(trial, markerSet);
  std::vector<int> labelSegment(n, -1);
  for (int m = 0; m < n; ++m) {
    out[m].duplicateOf = copyOf[m];
    if (copyOf[m] >= 0) out[m].source = "duplicate";
    if (trial.isModelOutput(m)) {
      out[m].source = "model output";
      continue;
    }
    if (copyOf[m] < 0 && std::binary_search(match.derived.begin(), match.derived.end(), m)) {
      out[m].source = "derived point";
      continue;
    }
    const int entry =
        m < static_cast<int>(match.entryOfMarker.size()) ? match.entryOfMarker[m] : -1;
    if (entry < 0 || copyOf[m] >= 0) continue;
    const MarkerSetEntry& e = markerSet.entries()[entry];
    labelSegment[m] = skeleton.find(e.segment);
    out[m].weight = e.weight;
    out[m].noisy = e.noisy;
    if (labelSegment[m] >= 0) {
      out[m].segment = labelSegment[m];
      out[m].source = "label";
    }
  }
  // Sets: the segment of most of their labelled members, each voting with its marker-set weight,
  // so that a marker over a joint (weight 0.5 in the bundled sets), rigid with both segments in
  // a trial that bends the joint little, does not outvote a marker on the bone. A tie leaves the
  // set on no segment: its unlabelled members are then left for the other sets to decide.
  std::vector<SetAssociation> sets;
  for (const auto& members : partition.sets) {
    SetAssociation association;
    association.markers = members;
    std::map<int, double> votes;
    for (int m : members) {
      if (labelSegment[m] >= 0) votes[labelSegment[m]] += out[m].weight;
    }
    double best = 0.0, second = 0.0;
    for (auto [segment, vote] : votes) {
      if (vote > best) {
        second = best;
        best = vote;
        association.segment = segment;
      } else {
        second = std::max(second, vote);
      }
    }
    if (!(best > second)) association.segment = -1;
    if (association.segment < 0) {
      sets.push_back(std::move(association));
      continue;
    }
    for (int m : members) {
      if (labelSegment[m] >= 0 && labelSegment[m] != association.segment) {
        association.disagreeing.push_back(m);
      }
    }
    sets.push_back(std::move(association));
  }
  // Unlabelled markers: the segment of their associated sets, when those agree.
  for (int m = 0; m < n; ++m) {
    if (!byRigidSets || out[m].segment >= 0 || !out[m].source.empty()) continue;
    int segment = -1;
    bool agree = true;
    for (const auto& set : sets) {
      if (set.segment < 0 || !std::binary_search(set.markers.begin(), set.markers.end(), m) ||
          set.markers.size() < 2) {
        continue;
      }
      if (segment >= 0 && segment != set.segment) agree = false;
      segment = set.segment;
    }
    if (segment >= 0 && agree) {
      out[m].segment = segment;
      out[m].source = "partition";
    }
  }
  for (const MarkerOverride& override : overrides) {
    const std::string wanted = MarkerSet::stripSubject(override.label);
    for (int m = 0; m < n; ++m) {
      if (MarkerSet::stripSubject(trial.labels()[m]) != wanted) continue;
      out[m].segment = override.segment.empty() ? -1 : skeleton.find(override.segment);
      out[m].source = out[m].segment >= 0 ? "override" : "";
      if (override.weight >= 0.0) out[m].weight = override.weight;
      if (override.noisy >= 0) out[m].noisy = override.noisy != 0;
    }
  }
  if (associations) *associations = std::move(sets);
  return out;
}

}  // namespace skelfit
