#pragma once
// The per-frame pose pass with a fixed skeleton, shared by the global stage (stages 0 and 2) and
// the solve of further trials with a calibrated skeleton.
//
// Frames are cut into chunks solved independently (in parallel): within a chunk each frame starts
// from the previous frame's solved pose and, with smoothness, a second sweep pulls every frame
// toward the mean of both neighbours (more sweeps alternate backward and forward). The chunks have
// a fixed number of frames, with `overlapFrames` solved on either side and discarded, and every
// chunk starts from the poses as they were before the pass, so the result depends on the data
// only, never on the thread count or on the order in which the threads finish.

#include <cstdint>
#include <string>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/PoseSolver.h"

namespace skelfit::motion {

/// Frames per chunk of the per-frame pose passes (10 s at 120 Hz), whatever the thread count.
inline constexpr int kChunkFrames = 1200;
/// Frames solved on either side of a chunk and discarded, so that chunk boundaries are warm.
inline constexpr int kOverlapFrames = 60;

struct MotionPassOptions {
  std::string stageName = "motion";  ///< reported to the progress callback
  double progressBase = 0.0;         ///< progress reported from base to base + span
  double progressSpan = 1.0;
  /// Adds the symmetric smoothing sweeps (when the smoothness weight is positive).
  bool finalPass = false;
  /// Symmetric smoothing sweeps of the final pass, alternately forward and backward: each is a
  /// block Gauss-Seidel step on the smoothness objective (every frame pulled toward the mean of
  /// its neighbours with weight sqrt(2) lambda_s), so more sweeps take away the lag the forward
  /// sweep leaves in fast motion.
  int smoothingSweeps = 1;
  /// The forward sweep pulls each frame toward the previous one. Without, it fits each frame to
  /// its markers alone (warm-started) and only the symmetric sweeps smooth, from a start that
  /// does not lag behind fast motion.
  bool smoothFirstSweep = true;
  /// Frames solved in this pass (others keep their pose); null: every frame.
  const std::vector<std::uint8_t>* active = nullptr;
  /// Frames per chunk, whatever the thread count; 0: the whole trial in one.
  int chunkFrames = kChunkFrames;
  /// Frames solved before and after each chunk and discarded, so that each chunk's first kept
  /// frame is warm-started like any other.
  int overlapFrames = kOverlapFrames;
  /// A frame without a solved predecessor in its chunk starts from a rigid fit of its best-seen
  /// segment (rest DOFs) instead of the pose it holds; with restartMisfits, an articulation whose
  /// markers are left far off (then, or later in the forward sweep) is restarted from a grid of
  /// its DOF values.
  bool coldStart = false;
  /// With coldStart: the grid restarts of articulations left far off, after a cold start and in
  /// warm-started frames (at most every 30 frames). Without, a cold start is the rigid fit and
  /// its continuation solve only.
  bool restartMisfits = true;
  /// Markers that must be seen for a frame to be posed; 0: max(4, markers / 4).
  int minimumSeen = 0;
};

/// The smallest number of seen markers for a frame to be posed, by the rule of `options`.
int minimumSeenMarkers(int markerCount, const MotionPassOptions& options);

/// Solves the poses of the frames; `posed` receives which frames had enough markers. Frames that
/// could not be posed keep the nearest earlier posed frame's pose. Returns false when cancelled.
bool solveMotion(const SkeletonTemplate& skeleton, const std::vector<PointTarget>& targets,
                 const MarkerTrial& trial, const std::vector<GlobalMarker>& markers,
                 const GlobalSettings& settings, int threads, std::vector<Pose>* poses,
                 std::vector<std::uint8_t>* posed, const GlobalProgress& progress,
                 const MotionPassOptions& options);

/// Residuals of solved poses: per marker RMS over posed frames where it is seen (NaN: never),
/// per frame RMS (NaN when not posed) and the overall RMS, in mm, of each marker's distance to
/// its model (targets[k]: fixed point, or the circle or sphere it slides on). Markers whose model
/// has a non-finite position are left out.
void motionResiduals(const SkeletonTemplate& skeleton, const MarkerTrial& trial,
                     const std::vector<GlobalMarker>& markers,
                     const std::vector<PointTarget>& targets,
                     const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed,
                     std::vector<double>* markerRms, std::vector<double>* frameRms, double* rms);

}  // namespace skelfit::motion
