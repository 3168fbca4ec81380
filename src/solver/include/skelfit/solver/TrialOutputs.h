#pragma once
// The output files of a solved trial, written the same way by `skelfit solve` and the studio's
// Trials panel (docs/file-formats.md): skeleton.bvh (the solved poses), joints.csv (their joint
// centres), filled.c3d (the trial's markers with gaps filled from the skeleton and the joint
// centres added) and report.json (residuals, flagged frames, per-marker figures, settings,
// timings). Also the joints.csv writer and the marker model entry `skelfit fit` shares.

#include <Eigen/Core>
#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "skelfit/core/Bvh.h"
#include "skelfit/core/FitQuality.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/TrialSolve.h"

namespace skelfit {

/// joints.csv: header `frame,time,<Joint>.x,...`, one row per frame; `jointsOfFrame(f)` gives the
/// frame's joints in template order, or nothing when they are unknown (empty cells). Single
/// unknown joints are NaN (empty cells too).
std::string jointsCsv(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                      const std::function<std::vector<Eigen::Vector3d>(int)>& jointsOfFrame);

/// How a model marker sits on its segment, as the reports of `skelfit fit` and `skelfit solve`
/// give it: the JSON object text `{"model": "fixed"}`, or `{"model": "circle", "circle":
/// {"centre": [..], "axis": [..], "radius": r}}` (segment frame, mm), to merge into the marker's
/// entry.
std::string markerModelJson(const PointTarget& model);

/// joints.csv of solved poses: forward kinematics of result.poses (what skeleton.bvh holds),
/// empty cells in frames that could not be posed.
std::string posedJointsCsv(const MarkerTrial& trial, const GlobalResult& result);

/// Why a solved trial has nothing to write: "no frame has enough markers seen (at least N of
/// the skeleton's) to be solved" when no frame could be posed; empty otherwise.
std::string unsolvedTrialProblem(const MarkerTrial& trial, const TrialSolution& solution);

/// What report.json says about the solved trial's origin.
struct TrialOutputSource {
  std::string id;              ///< the session trial's id (or the CLI's name for a loose file)
  std::string name;            ///< shown to the user
  std::filesystem::path file;  ///< the trial file solved
  std::string sha256;          ///< its digest
  std::string project;         ///< the project file, as given
};

/// How long the parts before writing took, for report.json's "timings".
struct TrialOutputTimings {
  /// When the job started (reading the trial); "total" runs from here.
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double readSeconds = 0.0;
};

/// Writes joints.csv, skeleton.bvh (in `bvhUnits`, lab up detected from the poses), filled.c3d
/// and report.json into `directory` (which must exist), each atomically, in that order.
/// `trial` is the trial `solution` was solved from with `settings`; report.json's "quality" judges
/// the solve against `quality` (the project's thresholds, skelfit/core/FitQuality.h). InputError
/// (kIo, naming the file) when a file cannot be written.
void writeTrialOutputs(const std::filesystem::path& directory, const TrialOutputSource& source,
                       const MarkerTrial& trial, const TrialSolution& solution,
                       const TrialSolveSettings& settings, const QualityThresholds& quality,
                       BvhUnits bvhUnits, const TrialOutputTimings& timings);

}  // namespace skelfit
