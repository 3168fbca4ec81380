#pragma once
// Capture faults in a marker trial: what real capture does to a trial's labels and samples, found
// from the data alone, so that the fit and the pose solve leave those samples out.
//
// Kinds, found in this order (the samples of a fault found are not used to look for the next):
//  - swap: two markers' labels exchanged for a stretch of frames. Found where both trajectories
//    jump in the same frame and each lands where the other was heading (the position predicted
//    from its two previous samples); the stretch lasts until the pair swaps back (or the trial
//    ends).
//  - ghost: a marker jumping to another position for one to three frames and back. Found as
//    samples far from the per-coordinate median of the marker's trajectory over a window
//    symmetric about the sample (up to +-3 frames of consecutive samples; a sample next to a gap
//    is not tested), and far from the cubic through the two nearest other samples on either side
//    (which must agree: a step is no ghost), so fast smooth motion is not taken for one.
//  - detached: a marker that came off its segment (lies still in the lab, or moves with another
//    segment). Found from the distances between markers on the same segment: each pair's own
//    reference (the middle of the shortest interval holding half of its distances) and robust
//    spread (that interval's half-width / 0.6745) give its thresholds; a marker is detached in
//    the frames where most of its distances to its segment mates (all of one or two) break
//    (beyond breakSpread spreads and breakFloorMm) while some distance between its mates holds,
//    for at least detachedMinSeconds, widened to where any of them starts to drift (4 spreads,
//    breakFloorMm / 3), and its start moved back (by at most detachedMinSeconds, over a few
//    frames where the marker passes its mates at their usual distances) to where most of those
//    distances leave their level of the moments before. With two markers on a segment the one
//    that lies still (or, failing that, whose distances to the markers of other segments change)
//    is the one detached; when the data cannot tell, both are. Also detached: a label carrying a
//    hidden marker of another segment (a relabelled trajectory) for detachedMinSeconds, whose
//    distances to two or more of that segment's markers stay rigid, beyond the range they keep
//    elsewhere and at the hidden marker's usual distances to them, while its own mates are
//    hidden or broken from it.
//  - gap: a marker missing for at least gapMinSeconds (reported only; the samples are missing
//    already).
//
// A swap loses no measurement: withoutFaults gives each swapped label's samples to its partner's
// label (where that label has none of its own: the pair's samples exchanged back, or a label
// carrying a hidden marker's trajectory handing it over). Other faulted samples are left out, as
// missing.
//
// Thresholds are relative to each trajectory's or pair's own robust spread, with floors in mm
// above skin artefact (12 mm on a thigh marker moves its distances by less than breakFloorMm).
// Only the markers of `groups` are examined; a group is the trial markers on one segment.

#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

enum class FaultKind { kSwap, kGhost, kDetached, kGap };

/// "swap", "ghost", "detached", "gap" (report.json's `kind`).
const char* faultKindName(FaultKind kind);

/// Frames first..last (inclusive), 0-based frame indices of the trial.
struct FrameRange {
  int first = 0;
  int last = 0;
  bool operator==(const FrameRange& other) const = default;
};

struct MarkerFault {
  int marker = -1;    ///< trial marker index
  std::string label;  ///< its label
  FaultKind kind = FaultKind::kGhost;
  std::string partner;  ///< swap: the label of the other marker of the pair
  std::vector<FrameRange> frames;  ///< ascending, disjoint
  int frameCount() const;
};

struct FaultSettings {
  /// Whether to look for faults at all (off: detectFaults returns nothing).
  bool enabled = true;
  /// A sample is a ghost (and a frame a jump) beyond this many robust spreads of the marker's
  /// deviation from its median-filtered (and predicted) trajectory, and beyond jumpFloorMm.
  double jumpSpread = 12.0;
  double jumpFloorMm = 20.0;
  /// Longest ghost, frames.
  int ghostMaxFrames = 3;
  /// A distance between segment mates breaks beyond this many of its robust spreads and
  /// breakFloorMm from its reference.
  double breakSpread = 8.0;
  double breakFloorMm = 30.0;
  /// Shortest stretch of broken distances reported as a detached marker.
  double detachedMinSeconds = 0.5;
  /// Shortest gap reported.
  double gapMinSeconds = 1.0;

  bool isValid(std::string* why) const;
};

struct FaultReport {
  /// Ordered by marker (trial order), then kind (swap, ghost, detached, gap).
  std::vector<MarkerFault> faults;
  /// Samples left out of the fit (ghosts, detached; gaps are missing already).
  int excludedSamples() const;
  /// Samples of swapped labels, given to the partner's label (each label of a pair counted).
  int relabelledSamples() const;
};

/// The trial markers on each segment of a marker set (matched as the fit matches them), one
/// group per segment with at least one matched marker, in template order of first appearance.
std::vector<std::vector<int>> markerSetGroups(const MarkerTrial& trial, const MarkerSet& markerSet);

/// The trial markers on each segment of a fitted skeleton (its attached markers, matched by label
/// or label without the subject prefix).
std::vector<std::vector<int>> skeletonGroups(const MarkerTrial& trial,
                                             const SkeletonTemplate& fitted);

/// Finds the faults of `trial` among the markers of `groups`. Deterministic; reads its inputs
/// only.
FaultReport detectFaults(const MarkerTrial& trial, const std::vector<std::vector<int>>& groups,
                         const FaultSettings& settings = {});

/// The trial with every faulted sample (swap, ghost, detached) marked missing, then each swapped
/// label's samples given to its partner's label in the frames where that one has none left (a
/// pair's exchanged back; a label that carried a hidden marker hands it over).
MarkerTrial withoutFaults(const MarkerTrial& trial, const FaultReport& report);

/// One warning line per fault, frames as the file numbers them (firstFrame-based):
/// "marker LFWT: ghost (jumps away and back) in frames 14, 51-52 (3 frames); left out of the fit",
/// "marker LKNE: label swapped with LTHI in frames 601-1200 (600 frames); samples given to LTHI".
std::string faultWarning(const MarkerFault& fault, const MarkerTrial& trial);

/// report.json's `faults`: a JSON array of {"marker", "kind", ["partner",] "frames",
/// "frame_count"} with `frames` the ranges [[first, last], ...] as the file numbers its frames
/// (inclusive); `partner` for swaps.
std::string faultsJson(const FaultReport& report, const MarkerTrial& trial);

}  // namespace skelfit
