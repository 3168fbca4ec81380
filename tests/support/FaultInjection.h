#pragma once
// Capture faults injected into a marker trial, as real capture makes them, for the tests and the
// fault-detection measurements (issue 14's case): two labels swapped for a stretch, single-frame
// ghosts, a marker that comes off and lies on the floor, a marker missing in half the frames.

#include <string>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/solver/Faults.h"

namespace skelfit::test {

struct FaultInjection {
  unsigned seed = 1;
  /// Labels swapped for swapSeconds from swapStart (share of the trial's duration).
  std::string swapA = "LKNE", swapB = "LTHI";
  double swapStart = 0.3, swapSeconds = 5.0;
  /// Marker jumping to a ghost ghostMm away (random direction) in ghostFrames scattered frames
  /// (at least 8 frames apart, outside the swap, each between two seen samples).
  std::string ghost = "LFWT";
  int ghostFrames = 40;
  double ghostMm = 80.0;
  /// Marker that comes off at detachStart (share of the duration): it falls to the floor over
  /// 0.4 s (10 mm above the lowest marker of the trial, along the lab vertical `up`: 0 x, 1 y,
  /// 2 z) and lies still there to the end.
  std::string detached = "LUPA";
  double detachStart = 0.55;
  int up = 2;
  /// Marker missing in alternate stretches of dropSeconds (half the frames).
  std::string dropped = "RFIN";
  double dropSeconds = 1.0;
};

/// What was injected, in 0-based frame indices, per marker label.
struct InjectedFaults {
  std::vector<FrameRange> swap;      ///< the swap's stretch (one range)
  std::vector<int> ghostFrames;      ///< ascending
  int detachedFrom = -1;             ///< first frame off the segment
  std::vector<FrameRange> dropped;   ///< the stretches hidden
};

/// The trial with the faults injected; a label the trial lacks (or an empty one) injects nothing
/// of that kind. Throws std::invalid_argument for a trial too short for them.
MarkerTrial injectFaults(const MarkerTrial& trial, const FaultInjection& injection,
                         InjectedFaults* injected = nullptr);

/// The intact trial with the samples that `injected` lost hidden instead (the ghost frames, the
/// detached marker from its fall on, the dropped stretches; a swap loses none, since its labels
/// can be exchanged back): the fit a detector that found every fault exactly, and nothing else,
/// would make. Its distance from the intact trial's fit is what the lost samples cost, whatever
/// the detection.
MarkerTrial hideInjectedFaults(const MarkerTrial& trial, const FaultInjection& injection,
                               const InjectedFaults& injected);

/// The index of the marker whose label, without any subject prefix, is `label`, or -1.
int markerByLabel(const MarkerTrial& trial, const std::string& label);

}  // namespace skelfit::test
