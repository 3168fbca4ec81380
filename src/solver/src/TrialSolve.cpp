#include "skelfit/solver/TrialSolve.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <thread>

#include "MotionPass.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/MarkerSet.h"

namespace skelfit {

namespace {

// Within a run of posed frames where no target of an articulation's subtree is seen (a hand whose
// only marker is hidden), the data say nothing about its DOFs: they are interpolated linearly
// between the posed frames around the run (held from the one side at the start or end of the
// trial), the limit of the smoothness term over a gap. No seen target moves.
void interpolateUnobservedDofs(const SkeletonTemplate& skeleton, const MarkerTrial& trial,
                               const std::vector<GlobalMarker>& markers,
                               const std::vector<std::uint8_t>& posed, std::vector<Pose>* poses) {
  const int frames = trial.frameCount();
  const int n = skeleton.articulationCount();
  std::vector<std::uint8_t> observed(static_cast<size_t>(frames) * n, 0);
  for (int f = 0; f < frames; ++f) {
    for (const GlobalMarker& m : markers) {
      if (trial.isMissing(f, m.trialMarker)) continue;
      for (int a = m.segment; a >= 0; a = skeleton.articulation(a).parent) {
        observed[static_cast<size_t>(f) * n + a] = 1;
      }
    }
  }
  for (int a = 1; a < n; ++a) {
    const int dofs = static_cast<int>(skeleton.articulation(a).dofs.size());
    if (dofs == 0) continue;
    const int offset = skeleton.dofOffset(a);
    int before = -1;  // last posed frame where the subtree was seen
    for (int f = 0; f < frames; ++f) {
      if (!posed[f]) continue;
      if (!observed[static_cast<size_t>(f) * n + a]) continue;
      // Posed frames between `before` and f had the subtree unseen.
      const bool run = (before >= 0 && f - before > 1) || (before < 0 && f > 0);
      if (run) {
        for (int g = before + 1; g < f; ++g) {
          if (!posed[g]) continue;
          const double t = before >= 0 ? double(g - before) / (f - before) : 1.0;
          for (int d = offset; d < offset + dofs; ++d) {
            const double start =
                before >= 0 ? (*poses)[before].dofValues[d] : (*poses)[f].dofValues[d];
            double end = (*poses)[f].dofValues[d];
            while (end - start > M_PI) end -= 2 * M_PI;
            while (end - start < -M_PI) end += 2 * M_PI;
            (*poses)[g].dofValues[d] = start + t * (end - start);
          }
        }
      }
      before = f;
    }
    if (before < 0) continue;  // never seen: the solve's values stay
    for (int g = before + 1; g < frames; ++g) {
      if (!posed[g]) continue;
      for (int d = offset; d < offset + dofs; ++d) {
        (*poses)[g].dofValues[d] = (*poses)[before].dofValues[d];
      }
    }
  }
  // Frames that could not be posed keep the previous posed frame's (final) pose.
  for (int f = 1; f < frames; ++f) {
    if (!posed[f]) (*poses)[f] = (*poses)[f - 1];
  }
}

}  // namespace

bool TrialSolveSettings::isValid(std::string* why) const {
  if (!motion.isValid(why)) return false;
  if (minimumSeen < 0) {
    if (why) *why = "minimum seen markers must be >= 0";
    return false;
  }
  if (!faults.isValid(why)) return false;
  return true;
}

std::vector<int> TrialSolution::flaggedFrames() const {
  std::vector<int> flagged;
  for (size_t f = 0; f < motion.posed.size(); ++f) {
    if (!motion.posed[f]) flagged.push_back(static_cast<int>(f));
  }
  return flagged;
}

namespace {

// skeletonMarkers, and per model marker the attachment it matched (when `attachments` is set).
std::vector<GlobalMarker> matchMarkers(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                                       std::vector<std::string>* unknownLabels,
                                       std::vector<std::string>* absentMarkers,
                                       std::vector<const MarkerAttachment*>* attachments) {
  std::vector<GlobalMarker> markers;
  std::set<std::string> used;
  for (int k = 0; k < trial.markerCount(); ++k) {
    const std::string& label = trial.labels()[k];
    const MarkerAttachment* found = nullptr;
    int segment = -1;
    for (const std::string& name : {label, MarkerSet::stripSubject(label)}) {
      segment = fitted.segmentOfMarker(name);
      if (segment < 0) continue;
      for (const MarkerAttachment& a : fitted.articulation(segment).markers) {
        if (a.label == name) found = &a;
      }
      if (found) break;
    }
    if (!found || !found->localPosition || !found->localPosition->allFinite() ||
        !(found->weight > 0.0) || used.count(found->label)) {
      if (unknownLabels) unknownLabels->push_back(label);
      continue;
    }
    used.insert(found->label);
    markers.push_back(GlobalMarker{k, segment, found->weight, found->noisy, found->localPosition});
    if (attachments) attachments->push_back(found);
  }
  if (absentMarkers) {
    for (const Articulation& a : fitted.articulations()) {
      for (const MarkerAttachment& m : a.markers) {
        if (m.localPosition && m.weight > 0.0 && !used.count(m.label)) {
          absentMarkers->push_back(m.label);
        }
      }
    }
  }
  return markers;
}

}  // namespace

std::vector<GlobalMarker> skeletonMarkers(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                                          std::vector<std::string>* unknownLabels,
                                          std::vector<std::string>* absentMarkers) {
  return matchMarkers(trial, fitted, unknownLabels, absentMarkers, nullptr);
}

namespace {

// The pose solve of `trial` (whose faulted samples are missing already) for the matched markers.
TrialSolution solveMatched(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                           const TrialSolveSettings& settings, const GlobalProgress& progress,
                           std::chrono::steady_clock::time_point start, TrialSolution solution,
                           const std::vector<const MarkerAttachment*>& attachments) {
  GlobalResult& result = solution.motion;
  result.skeleton = fitted;
  const int frames = trial.frameCount();
  const int markerCount = static_cast<int>(solution.markers.size());
  Pose rest;
  rest.dofValues = fitted.restDofValues();
  result.poses.assign(frames, rest);
  std::vector<PointTarget> targets;
  for (size_t k = 0; k < solution.markers.size(); ++k) {
    const GlobalMarker& m = solution.markers[k];
    targets.push_back(attachmentTarget(m.segment, *attachments[k]));
    result.markerLocal.push_back(*m.nominal);
  }
  motion::MotionPassOptions pass;
  pass.stageName = "trial";
  pass.finalPass = true;
  pass.coldStart = true;
  pass.smoothingSweeps = kTrialSmoothingSweeps;
  pass.smoothFirstSweep = false;
  pass.minimumSeen = settings.minimumSeen;
  solution.minimumSeen = motion::minimumSeenMarkers(markerCount, pass);
  const int threads = settings.motion.threads > 0
                          ? settings.motion.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (!motion::solveMotion(fitted, targets, trial, solution.markers, settings.motion, threads,
                           &result.poses, &result.posed, progress, pass)) {
    solution.cancelled = result.cancelled = true;
    return solution;
  }
  interpolateUnobservedDofs(fitted, trial, solution.markers, result.posed, &result.poses);
  solution.seenMarkers.assign(frames, 0);
  for (int f = 0; f < frames; ++f) {
    for (const GlobalMarker& m : solution.markers)
      solution.seenMarkers[f] += !trial.isMissing(f, m.trialMarker);
  }
  result.markerModels = targets;
  motion::motionResiduals(fitted, trial, solution.markers, targets, result.poses,
                          result.posed, &result.markerRms, &result.frameRms, &result.rms);
  if (progress) progress(pass.stageName, 1.0, 0.0);
  result.timings.emplace_back(
      "trial_solve",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return solution;
}


}  // namespace

TrialSolution solveTrial(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                         const TrialSolveSettings& settings, const GlobalProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!settings.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(), "trial solve settings: " + why);
  }
  TrialSolution solution;
  std::vector<const MarkerAttachment*> attachments;
  solution.markers =
      matchMarkers(trial, fitted, &solution.unknownLabels, &solution.absentMarkers, &attachments);
  if (solution.markers.empty()) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                     "none of the trial's markers is placed on the fitted skeleton");
  }
  // Capture faults among the skeleton's markers: their samples are solved as missing, a swapped
  // label's under the label they belong to (withoutFaults).
  solution.faults = detectFaults(trial, skeletonGroups(trial, fitted), settings.faults);
  if (solution.faults.excludedSamples() == 0 && solution.faults.relabelledSamples() == 0) {
    return solveMatched(trial, fitted, settings, progress, start, std::move(solution), attachments);
  }
  const MarkerTrial withoutFaulted = withoutFaults(trial, solution.faults);
  return solveMatched(withoutFaulted, fitted, settings, progress, start, std::move(solution),
                      attachments);
}

FilledTrial gapFilledTrial(const MarkerTrial& source, const TrialSolution& solution) {
  const SkeletonTemplate& skeleton = solution.motion.skeleton;
  const int markerCount = source.markerCount();
  const int joints = skeleton.articulationCount();
  std::vector<std::string> labels = source.labels();
  for (const Articulation& a : skeleton.articulations()) {
    labels.push_back(source.markerIndex(a.name) >= 0 ? a.name + "_joint" : a.name);
  }
  const int points = markerCount + joints;
  FilledTrial filled;
  filled.trial = MarkerTrial(labels, source.frameCount(), source.rate());
  filled.trial.setFirstFrame(source.firstFrame());
  filled.trial.setSourceUnits("mm");
  filled.trial.setSourceFile(source.sourceFile());
  filled.filledMask.assign(static_cast<size_t>(source.frameCount()) * points, false);
  filled.filledSamples.assign(markerCount, 0);
  // A faulted sample (ghost, detached marker) is a gap too: filled from the skeleton; a swapped
  // label's samples are written under the label they belong to (withoutFaults).
  const MarkerTrial measured = withoutFaults(source, solution.faults);
  std::vector<Eigen::Isometry3d> world;
  for (int f = 0; f < source.frameCount(); ++f) {
    for (int k = 0; k < markerCount; ++k) {
      if (!measured.isMissing(f, k)) filled.trial.setPosition(f, k, measured.position(f, k));
    }
    if (f >= static_cast<int>(solution.motion.posed.size()) || !solution.motion.posed[f]) continue;
    forwardKinematics(skeleton, solution.motion.poses[f], &world);
    for (size_t m = 0; m < solution.markers.size(); ++m) {
      const int k = solution.markers[m].trialMarker;
      if (!measured.isMissing(f, k)) continue;
      filled.trial.setPosition(f, k,
                               world[solution.markers[m].segment] * solution.motion.markerLocal[m]);
      filled.filledMask[static_cast<size_t>(f) * points + k] = true;
      ++filled.filledSamples[k];
    }
    for (int j = 0; j < joints; ++j) {
      filled.trial.setPosition(f, markerCount + j, world[j].translation());
      filled.filledMask[static_cast<size_t>(f) * points + markerCount + j] = true;
    }
  }
  return filled;
}

}  // namespace skelfit
