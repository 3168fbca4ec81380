#pragma once
// Real actors recorded by other labs (tests/data/real): reading a lab's ASF skeleton, cutting a
// long trial to the frames a fit needs, and the Plug-in Gait joint-centre outputs of Vicon Nexus.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"

namespace skelfit::test {

/// Bone lengths of an Acclaim ASF skeleton (`:bonedata`, one `begin ... end` block per bone with
/// `name` and `length`), in mm. ASF lengths are in units of 1/L inch, L the `length` of the
/// `:units` section (1 when absent; CMU and HDM05 files say 0.45), so mm = length * 25.4 / L.
/// InputError naming the file: unreadable (kIo), no `:bonedata`, a block without a name or a
/// length, a length or unit that is not a positive finite number, a bone named twice (kInvalid).
std::map<std::string, double> readAsfBoneLengths(const std::filesystem::path& file);

/// Frames begin, begin + step, ... (below end) of `trial`, and only the markers whose label is
/// in `labels` (all when empty; in the trial's order). The rate is divided by `step`; the first
/// frame number is the source's first frame + begin, so frame numbers still name source frames
/// when step is 1. std::invalid_argument when the range is empty or outside the trial, step < 1,
/// or a label is not in the trial.
MarkerTrial cutTrial(const MarkerTrial& trial, int begin, int end, int step,
                     const std::vector<std::string>& labels = {});

/// Only the markers of `trial` that `markerSet` knows (MarkerSet::match: subject prefixes
/// ignored), every frame: what a fit must see when the file also carries a lab's model outputs
/// (Nexus's joint centres as points), which the partition would otherwise take for markers.
MarkerTrial markerSetMarkersOnly(const MarkerTrial& trial, const MarkerSet& markerSet);

/// Plug-in Gait's segment origins that Vicon Nexus writes as points beside the markers, and the
/// humanoid template's joint each one is: FEO the femur's origin = the knee joint centre, TIO the
/// tibia's = the ankle joint centre, HUO the humerus's = the elbow joint centre, RAO the radius's
/// = the wrist joint centre (Plug-in Gait reference guide: a segment's origin is its distal joint
/// centre).
struct NexusJointCentre {
  std::string point;  ///< e.g. "LFEO"
  std::string joint;  ///< e.g. "LeftLeg"
};
const std::vector<NexusJointCentre>& nexusJointCentres();

/// The Plug-in Gait segment origins kept in the cut trials (PELO, LFEO, ... RHNO: every *O point
/// of the Plug-in Gait model outputs).
const std::vector<std::string>& nexusSegmentOrigins();

}  // namespace skelfit::test
