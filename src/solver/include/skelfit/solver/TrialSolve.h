#pragma once
// Solving a session trial with the actor's fitted skeleton (the post-processing phase of the
// paper's introduction: the skeleton of the gym derives the angular trajectories of every other
// captured motion).
//
// The skeleton is fixed: bone lengths (length coefficients), marker placements on their segments
// and attachment weights come from the calibration. Only the per-frame pose P_f (root position and
// orientation, every DOF) is solved, minimising the global stage's motion objective
//
//   sum_k rho_H( (w_k |o_k(f) - W_{s_k}(P_f) m_k|)^2 ) + (lambda_rest |q(f) (-) q^rest|)^2
//   + (lambda_s |P_f (-) P_{f-1}|)^2                                     (then both neighbours)
//
// where m_k is the marker's placement, or, for a marker the calibration modelled as sliding on a
// circle around its bone (MarkerAttachment::circle), the point of that circle nearest the
// observation (the per-frame angle eliminated, as in the global stage; PointTarget kCircle).
//
// with the same pass as the global stage (PoseSolver, warm-started from the previous frame, then
// symmetric smoothing sweeps). Frames are solved in chunks of 10 s (1200 frames) with 0.5 s
// (60 frames) solved on either side and discarded; a chunk's first frame starts from a
// rigid fit of its best-seen segment. The chunks depend only on the frame count, so the result is
// the same, bit for bit, for any thread count. Where no marker of an articulation's subtree is seen
// (a hand whose only marker is hidden) the data say nothing about its DOFs: they are interpolated
// between the frames around the gap (the limit of the smoothness term), so that the predicted
// markers fill the gap smoothly. Frames with fewer than the minimum number of seen
// markers are not posed but flagged (they keep the previous posed frame's pose).
//
// solveTrial may run on a background thread: it reads its inputs only, reports progress on the
// calling thread and stops early when the callback returns false (TrialSolution::cancelled).

#include <cstdint>
#include <string>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/Faults.h"
#include "skelfit/solver/GlobalStage.h"

namespace skelfit {

/// Symmetric smoothing sweeps after the forward one, alternately backward and forward: block
/// Gauss-Seidel steps toward the minimum of the smoothness objective over the whole trial, which
/// removes the lag a single forward sweep leaves in fast motion (a walk's root trails the
/// markers by two frames otherwise).
inline constexpr int kTrialSmoothingSweeps = 2;

struct TrialSolveSettings {
  /// Loss, smoothness, rest weight, joint limits, iterations per frame and threads of the motion
  /// pass (the project's global settings); the skeleton settings are not used.
  GlobalSettings motion;
  /// Markers that must be seen for a frame to be posed; 0: max(4, model markers / 4), the global
  /// stage's rule.
  int minimumSeen = 0;
  /// Capture faults among the skeleton's markers (detectFaults over skeletonGroups): their
  /// samples are solved as missing, and filled from the skeleton in gapFilledTrial; a swapped
  /// label's samples are solved and written under the label they belong to (withoutFaults).
  FaultSettings faults;

  bool isValid(std::string* why) const;
};

/// A trial solved with a fixed skeleton.
struct TrialSolution {
  bool cancelled = false;
  /// The trial's markers that the skeleton carries (matched by label, subject prefix ignored).
  std::vector<GlobalMarker> markers;
  /// Labels of the trial that the skeleton does not carry (not used).
  std::vector<std::string> unknownLabels;
  /// Labels the skeleton carries that the trial lacks.
  std::vector<std::string> absentMarkers;
  /// skeleton: the fitted skeleton as given; poses, posed, markerLocal (the placements),
  /// markerRms, frameRms, rms, timings ("trial_solve"). Its calibration fields are unused.
  GlobalResult motion;
  std::vector<int> seenMarkers;  ///< per frame: model markers seen
  int minimumSeen = 0;           ///< the rule applied
  FaultReport faults;            ///< the trial's capture faults (left out of the solve)
  /// Frames not posed (too few markers seen), ascending.
  std::vector<int> flaggedFrames() const;
};

/// The model markers of a trial for a fitted skeleton: every trial marker whose label (or label
/// without its `Subject:` prefix) is attached to the skeleton with a known position and a
/// positive weight, in trial order.
std::vector<GlobalMarker> skeletonMarkers(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                                          std::vector<std::string>* unknownLabels = nullptr,
                                          std::vector<std::string>* absentMarkers = nullptr);

/// Solves every frame's pose of `trial` with `fitted` fixed. InputError (kInvalid, naming the
/// trial) for invalid settings, a skeleton without placed markers, or a trial sharing none of
/// its markers. Progress: stage "trial", fraction 0..1, cost 0; return false to cancel.
TrialSolution solveTrial(const MarkerTrial& trial, const SkeletonTemplate& fitted,
                         const TrialSolveSettings& settings, const GlobalProgress& progress = {});

/// The trial's markers with their gaps filled from the solved skeleton, then the joint centres.
struct FilledTrial {
  /// The source's markers (all of them, same labels and order; a seen sample is copied
  /// unchanged, a swapped label's under the label it belongs to, a missing or faulted
  /// (TrialSolution::faults) sample of a model marker in a posed frame is predicted, a faulted
  /// sample of another marker left missing), then one point
  /// per joint (the joint's name, or `<name>_joint` when the trial has a marker of that name) in
  /// every posed frame. Rate, first frame follow the source; units mm.
  MarkerTrial trial;
  /// Per sample (frames x points): not measured, i.e. filled gaps and joint centres. For
  /// C3dWriteOptions::filledMask (residual 0, the C3D convention for interpolated samples).
  std::vector<bool> filledMask;
  std::vector<int> filledSamples;  ///< per source marker: gap samples filled
};

FilledTrial gapFilledTrial(const MarkerTrial& source, const TrialSolution& solution);

}  // namespace skelfit
