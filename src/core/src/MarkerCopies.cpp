#include "skelfit/core/MarkerCopies.h"

#include <string>

namespace skelfit {

std::vector<int> duplicateMarkers(const MarkerTrial& trial, const MarkerSet& markerSet) {
  constexpr double kSameMm = 1e-3;
  constexpr int kMinCommonFrames = 10;
  const int n = trial.markerCount(), frames = trial.frameCount();
  const MarkerMatch match = markerSet.match(trial.labels());
  // Which of two copies to keep: the one the marker set names, else a labelled one over an
  // unlabelled trajectory (Vicon names those `*N`), else the first.
  auto rank = [&](int m) {
    if (m < static_cast<int>(match.entryOfMarker.size()) && match.entryOfMarker[m] >= 0) return 2;
    const std::string& label = trial.labels()[m];
    return !label.empty() && label[0] != '*' ? 1 : 0;
  };
  std::vector<int> seen(n, 0);
  for (int m = 0; m < n; ++m) seen[m] = trial.seenCount(m);
  std::vector<int> copyOf(n, -1);
  for (int a = 0; a < n; ++a) {
    if (copyOf[a] >= 0 || seen[a] < kMinCommonFrames) continue;
    for (int b = a + 1; b < n; ++b) {
      if (copyOf[b] >= 0 || seen[b] < kMinCommonFrames) continue;
      int common = 0;
      bool same = true;
      for (int f = 0; f < frames && same; ++f) {
        if (trial.isMissing(f, a) || trial.isMissing(f, b)) continue;
        same = (trial.position(f, a) - trial.position(f, b)).norm() <= kSameMm;
        ++common;
      }
      if (!same || common < kMinCommonFrames) continue;
      // The copy: the one ranked lower (else the later one); it must be seen with the other in
      // nine tenths of its own frames.
      const int copy = rank(b) > rank(a) ? a : b;
      if (10 * common < 9 * seen[copy]) continue;
      copyOf[copy] = copy == a ? b : a;
      if (copy == a) break;
    }
  }
  return copyOf;
}

}  // namespace skelfit
