#pragma once
// What a fit leaves behind, shared by the CLI and the studio: the results a project stores, and
// the lab axis the fitted motion stands along.

#include <cstdint>
#include <vector>

#include "skelfit/core/Bvh.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

namespace skelfit {

/// The project's results of a fit: the fitted skeleton (the global stage's when `global` is set,
/// else the local adjustment's), its bone lengths (with the global stage's standard deviations),
/// the local stage's joint figures, and, after the global stage, the residuals per marker
/// (`markers` are the global stage's model markers) and overall.
ProjectResults makeProjectResults(const MarkerTrial& trial, const LocalResult& local,
                                  const GlobalResult* global,
                                  const std::vector<GlobalMarker>* markers);

/// The lab axis the fitted skeleton's up (template Y) points along on average over the posed
/// frames.
LabUpAxis detectLabUp(const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed);

}  // namespace skelfit
