#pragma once
// Exact copies of markers in a trial: trajectories that repeat another marker's sample for sample
// (an export that writes a marker twice, or unlabelled points that are copies of labelled ones).

#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"

namespace skelfit {

/// Per trial marker: the marker it is an exact copy of, or -1. A copy has the same position
/// (within 0.001 mm) as the other in every frame where both are seen, at least 10 such frames,
/// and is seen without it in fewer than a tenth of its own frames (HDM05's files carry unlabelled
/// trajectories `*0`, `*1`, `*2` that repeat LFWT, CLAV and LFHD sample for sample). Of two
/// copies the one the marker set names is kept, else a labelled one over an unlabelled trajectory
/// (a label beginning with `*`), else the first in the trial.
std::vector<int> duplicateMarkers(const MarkerTrial& trial, const MarkerSet& markerSet);

}  // namespace skelfit
