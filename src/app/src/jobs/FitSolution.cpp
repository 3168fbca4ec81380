#include "skelfit/app/jobs/FitSolution.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "skelfit/core/Error.h"
#include "skelfit/solver/FitResults.h"

namespace skelfit::app {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Share of the progress bar the local stage takes when both stages run.
constexpr double kLocalShare = 0.4;

}  // namespace

FitRequest fitRequestOf(const Document& document, FitStages stages) {
  const SolverSettings& settings = document.solverSettings();
  FitRequest request;
  request.stages = stages;
  request.local =
      effectiveLocalSettings(settings.local, document.partition(), document.associations());
  request.local.adjustment.threads =
      static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
  request.global = settings.global;
  return request;
}

const SkeletonTemplate& FitSolution::skeleton() const {
  return global ? global->skeleton : local.adjustment.skeleton;
}

const std::vector<Pose>& FitSolution::poses() const {
  return global ? global->poses : local.adjustment.poses;
}

const std::vector<std::uint8_t>& FitSolution::posed() const {
  return global ? global->posed : local.adjustment.posed;
}

std::vector<std::string> FitSolution::warnings() const {
  std::vector<std::string> all = faultWarnings;
  all.insert(all.end(), local.warnings.begin(), local.warnings.end());
  if (global) all.insert(all.end(), global->warnings.begin(), global->warnings.end());
  return all;
}

std::optional<FitSolution> solveFit(const MarkerTrial& recorded, const SkeletonTemplate& skeleton,
                                    const MarkerSet& markerSet, const FitRequest& request,
                                    const LocalResult* previousLocal, const FitProgress& progress) {
  // Capture faults are found and their samples left out of both stages (a swapped label's given
  // to the label they belong to), as `skelfit fit` does.
  const FaultReport faults = detectFaults(
      recorded, faultGroupsForFit(recorded, skeleton, markerSet, request.local));
  const MarkerTrial trial = withoutFaults(recorded, faults);
  const auto start = std::chrono::steady_clock::now();
  bool cancelled = false;
  auto report = [&](const std::string& stage, double fraction) {
    if (progress && !progress(stage, fraction)) cancelled = true;
    return !cancelled;
  };
  const bool runLocal = request.stages != FitStages::kGlobal;
  const bool runGlobal = request.stages != FitStages::kLocal;
  const double localShare = runGlobal ? kLocalShare : 1.0;

  FitSolution solution;
  solution.stages = request.stages;
  solution.request = request;
  solution.faults = faults;
  for (const MarkerFault& fault : faults.faults) {
    solution.faultWarnings.push_back(faultWarning(fault, recorded));
  }
  if (runLocal) {
    solution.local = runLocalStage(trial, skeleton, markerSet, request.local,
                                   [&](const std::string& stage, double fraction) {
                                     return report(stage, localShare * fraction);
                                   });
    if (cancelled) return std::nullopt;
  } else {
    if (!previousLocal) {
      throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                       "the global stage needs a local result to start from");
    }
    solution.local = *previousLocal;
  }
  if (runGlobal) {
    if (!solution.local.adjustment.done) {
      throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                       "the local stage fitted no skeleton: the global stage cannot start");
    }
    const double base = runLocal ? kLocalShare : 0.0;
    solution.markers = globalMarkers(trial, solution.local, markerSet);
    GlobalResult global = runGlobalStage(
        trial, solution.local.adjustment.skeleton, solution.local.adjustment.poses,
        solution.markers, request.global, [&](const std::string& stage, double fraction, double) {
          return report(stage, base + (1.0 - base) * fraction);
        });
    if (cancelled || global.cancelled) return std::nullopt;
    addRigidSetPointWarnings(trial, solution.local, solution.markers, &global);
    solution.global = std::move(global);
  }
  solution.results =
      makeProjectResults(trial, solution.local, solution.global ? &*solution.global : nullptr,
                         solution.global ? &solution.markers : nullptr);
  if (solution.local.adjustment.done || solution.global) {
    solution.motion = std::make_shared<SkeletonMotion>(skeletonMotionOf(solution));
  }
  solution.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return solution;
}

std::optional<FitSolution> restoredFitSolution(const MarkerTrial& trial,
                                               const ProjectResults& results,
                                               const TrialSolveSettings& settings,
                                               const std::function<bool(double)>& progress) {
  if (!results.skeleton) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                     "the project's results have no fitted skeleton");
  }
  const auto start = std::chrono::steady_clock::now();
  TrialSolution solved =
      solveTrial(trial, *results.skeleton, settings, [&](const std::string&, double fraction,
                                                         double) {
        return !progress || progress(fraction);
      });
  if (solved.cancelled) return std::nullopt;
  FitSolution solution;
  solution.restored = true;
  solution.results = results;
  // The capture faults the solve found (detectFaults over the fitted skeleton's markers): the
  // timeline shows them as after a fit.
  solution.faults = solved.faults;
  solution.request.global = settings.motion;
  if (results.stage == "global") {
    solution.stages = FitStages::kLocalAndGlobal;
    solution.markers = std::move(solved.markers);
    solution.global = std::move(solved.motion);
  } else {
    solution.stages = FitStages::kLocal;
    solution.local.adjustment.done = true;
    solution.local.adjustment.skeleton = std::move(solved.motion.skeleton);
    solution.local.adjustment.poses = std::move(solved.motion.poses);
    solution.local.adjustment.posed = std::move(solved.motion.posed);
  }
  solution.request.stages = solution.stages;
  solution.motion = std::make_shared<SkeletonMotion>(skeletonMotionOf(solution));
  solution.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return solution;
}

SkeletonMotion skeletonMotionOf(const FitSolution& solution) {
  return posedSkeletonMotion(solution.skeleton(), solution.poses(), solution.posed());
}

SkeletonMotion posedSkeletonMotion(const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
                                   const std::vector<std::uint8_t>& posed) {
  SkeletonMotion motion;
  for (const Articulation& articulation : skeleton.articulations()) {
    motion.parents.push_back(articulation.parent);
  }
  const std::vector<Eigen::Vector3d> unposed(static_cast<size_t>(skeleton.articulationCount()),
                                             Eigen::Vector3d::Constant(kNaN));
  motion.joints.assign(poses.size(), unposed);
  for (size_t f = 0; f < poses.size(); ++f) {
    if (f >= posed.size() || !posed[f]) continue;
    motion.joints[f] = jointPositions(skeleton, poses[f]);
    ++motion.posedFrames;
  }
  return motion;
}

std::vector<double> frameResiduals(const FitSolution& solution) {
  if (solution.global) return solution.global->frameRms;
  const std::vector<Pose>& poses = solution.poses();
  const std::vector<std::uint8_t>& posed = solution.posed();
  std::vector<double> residuals(poses.size(), kNaN);
  for (size_t f = 0; f < poses.size(); ++f) {
    if (f >= posed.size() || !posed[f]) continue;
    const std::vector<Eigen::Vector3d> joints = jointPositions(solution.skeleton(), poses[f]);
    double sum = 0.0;
    int count = 0;
    for (const JointEstimate& estimate : solution.local.joints) {
      if (estimate.articulation < 0 || estimate.articulation >= static_cast<int>(joints.size()) ||
          f >= estimate.positions.size() || !estimate.positions[f].allFinite()) {
        continue;
      }
      sum += (joints[estimate.articulation] - estimate.positions[f]).squaredNorm();
      ++count;
    }
    if (count > 0) residuals[f] = std::sqrt(sum / count);
  }
  return residuals;
}

std::vector<std::vector<double>> dofSeries(const FitSolution& solution, int articulation) {
  const SkeletonTemplate& skeleton = solution.skeleton();
  if (articulation < 0 || articulation >= skeleton.articulationCount()) return {};
  const int offset = skeleton.dofOffset(articulation);
  const int count = static_cast<int>(skeleton.articulation(articulation).dofs.size());
  const std::vector<Pose>& poses = solution.poses();
  const std::vector<std::uint8_t>& posed = solution.posed();
  std::vector<std::vector<double>> series(static_cast<size_t>(count),
                                          std::vector<double>(poses.size(), kNaN));
  for (size_t f = 0; f < poses.size(); ++f) {
    if (f >= posed.size() || !posed[f]) continue;
    for (int d = 0; d < count; ++d) {
      const size_t index = static_cast<size_t>(offset + d);
      if (index < poses[f].dofValues.size()) series[d][f] = poses[f].dofValues[index];
    }
  }
  return series;
}

std::vector<double> markerDistances(const MarkerTrial& trial, int first, int second) {
  std::vector<double> distances(static_cast<size_t>(trial.frameCount()), kNaN);
  if (first < 0 || second < 0 || first >= trial.markerCount() || second >= trial.markerCount()) {
    return distances;
  }
  for (int f = 0; f < trial.frameCount(); ++f) {
    if (trial.isMissing(f, first) || trial.isMissing(f, second)) continue;
    distances[f] = (trial.position(f, first) - trial.position(f, second)).norm();
  }
  return distances;
}

}  // namespace skelfit::app
