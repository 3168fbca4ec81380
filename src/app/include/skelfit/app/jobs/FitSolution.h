#pragma once
// A fit of the open trial run from the studio: which stages to run with which settings, what
// they produced, and the series the studio draws from it. No widgets here.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/app/document/Document.h"
#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/Faults.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/TrialSolve.h"

namespace skelfit::app {

/// Which stages a fit runs.
enum class FitStages {
  kLocal,           ///< the local technique only
  kGlobal,          ///< the global stage, started from a previous local result
  kLocalAndGlobal,  ///< both, the global stage started from the local one
};

/// What to run.
struct FitRequest {
  FitStages stages = FitStages::kLocalAndGlobal;
  LocalSettings local;
  GlobalSettings global;
};

/// The fit of a document's trial with the document's settings (Document::solverSettings): the
/// local ones with the document's partition settings and manual associations
/// (effectiveLocalSettings), the skeleton adjustment on every hardware thread; the global ones as
/// they are.
FitRequest fitRequestOf(const Document& document, FitStages stages);

/// Everything a fit produced, as the CLI's `skelfit fit` would (same calls, same order).
struct FitSolution {
  FitStages stages = FitStages::kLocalAndGlobal;
  /// What was run (the settings a project records beside the results).
  FitRequest request;
  LocalResult local;
  /// Set when the global stage ran.
  std::optional<GlobalResult> global;
  /// The global stage's model markers (empty without it).
  std::vector<GlobalMarker> markers;
  /// What the project stores (makeProjectResults).
  ProjectResults results;
  /// The trial's capture faults (detectFaults over the marker set's segments, as `skelfit fit`
  /// finds them): their samples were left out of both stages, a swapped label's given to the
  /// label they belong to (withoutFaults). One warning per fault.
  FaultReport faults;
  std::vector<std::string> faultWarnings;
  /// The fitted skeleton posed in every frame, for the 3D view.
  std::shared_ptr<const SkeletonMotion> motion;
  /// Wall-clock seconds of the whole fit.
  double seconds = 0.0;
  /// Rebuilt from a project's saved results (restoredFitSolution): `local` holds no stage
  /// result then (no joint estimates, assignments or local bones), only, for a local-stage
  /// result, the fitted skeleton and its poses in local.adjustment.
  bool restored = false;

  /// The fitted skeleton: the global stage's, else the local adjustment's.
  const SkeletonTemplate& skeleton() const;
  /// Its pose in every frame, and which frames were solved.
  const std::vector<Pose>& poses() const;
  const std::vector<std::uint8_t>& posed() const;
  /// Warnings of the fault detection, then of the stages run (the local stage's, then the
  /// global stage's).
  std::vector<std::string> warnings() const;
};

/// Called from the solving thread with a stage name ("partition", "joints", "adjustment",
/// "calibration", "motion", "polish") and the fraction of the whole fit done, 0..1. Return false
/// to cancel.
using FitProgress = std::function<bool(const std::string& stage, double fraction)>;

/// Runs a fit. For FitStages::kGlobal, `previousLocal` is the local result to start from (an
/// InputError (kInvalid) without one, or when it has no adjusted skeleton). Returns nothing when
/// cancelled. Throws InputError for settings the stages refuse or a trial they cannot use.
/// Safe to call from any thread.
std::optional<FitSolution> solveFit(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                                    const MarkerSet& markerSet, const FitRequest& request,
                                    const LocalResult* previousLocal = nullptr,
                                    const FitProgress& progress = {});

/// A project's saved fit made usable again after the project is reopened, so that exports, plots
/// and the envelope work as after a fit: the saved fitted skeleton (results.skeleton) posed in
/// every frame of its gym trial as `skelfit solve` poses a trial (solveTrial with `settings`, the
/// project's global-stage settings). For a global-stage result, `global` holds those poses, the
/// placements and the residuals, and `markers` the model markers (so the fitted C3D can be
/// written); for a local-stage result, local.adjustment holds the skeleton and poses. `results`
/// are the saved ones, unchanged. Throws InputError (kInvalid) without a fitted skeleton, or when
/// the trial has none of its placed markers. Progress as solveTrial's (fraction 0..1; false
/// cancels: nothing is returned).
std::optional<FitSolution> restoredFitSolution(const MarkerTrial& trial,
                                               const ProjectResults& results,
                                               const TrialSolveSettings& settings,
                                               const std::function<bool(double)>& progress = {});

/// Joint positions of the fitted skeleton in every frame (NaN where a frame was not solved).
SkeletonMotion skeletonMotionOf(const FitSolution& solution);

/// Joint positions of `skeleton` posed by `poses` (NaN in the frames `posed` does not mark).
SkeletonMotion posedSkeletonMotion(const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
                                   const std::vector<std::uint8_t>& posed);

/// Residual per frame, mm, NaN where unknown: after the global stage, the RMS distance of the
/// fitted markers to the observed ones (GlobalResult::frameRms); after the local stage only, the
/// RMS distance of the adjusted skeleton's joints to the local joint estimates.
std::vector<double> frameResiduals(const FitSolution& solution);

/// The values of an articulation's DOFs in every frame, [dof][frame], radians (NaN where a frame
/// was not solved). Empty for an index out of range.
std::vector<std::vector<double>> dofSeries(const FitSolution& solution, int articulation);

/// Distance between two trial markers in every frame, mm (NaN where either is missing).
std::vector<double> markerDistances(const MarkerTrial& trial, int first, int second);

}  // namespace skelfit::app
