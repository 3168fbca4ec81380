#pragma once
// Real actors recorded by other labs (tests/data/real): reading a lab's ASF skeleton, cutting a
// long trial to the frames a fit needs, and the Plug-in Gait joint-centre outputs of Vicon Nexus.

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"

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
/// = the wrist joint centre, CLO the clavicle's = the shoulder (gleno-humeral) joint centre
/// (Plug-in Gait reference guide: a segment's origin is its distal joint centre; the humerus's
/// proximal point, which Nexus writes as HUP, is CLO sample for sample).
struct NexusJointCentre {
  std::string point;  ///< e.g. "LFEO"
  std::string joint;  ///< e.g. "LeftLeg"
};
const std::vector<NexusJointCentre>& nexusJointCentres();

/// Plug-in Gait's chord function with the flexion axis given: the point X at `distance` from
/// `marker` (the knee or ankle marker) such that X - proximal is perpendicular to X - marker
/// (`proximal` the joint centre above: the hip's for the knee, the knee's for the ankle), and
/// X - marker as nearly parallel to `axis` (pointing from the marker into the joint) as that
/// allows. Plug-in Gait takes the
/// plane holding X from a wand marker instead (the thigh's for the knee, the shank's for the
/// ankle); with `axis` a fitted flexion axis this is its joint centre with the wand turned into
/// that axis. NaN when the distance is not below |marker - proximal|, or the axis is zero.
Eigen::Vector3d chordJointCentre(const Eigen::Vector3d& proximal, const Eigen::Vector3d& marker,
                                 double distance, const Eigen::Vector3d& axis);

/// A fitted hip, knee or ankle against Plug-in Gait's centre with the fitted flexion axes in
/// place of the wands (compareWithChordCentres).
struct ChordComparison {
  std::string joint;     ///< the humanoid template's: LeftUpLeg (hip), LeftLeg (knee), LeftFoot...
  double mean = NAN;     ///< mean distance over the frames, mm
  double inward = NAN;   ///< mean component of fit - Plug-in Gait along the axis into the joint
  double proximal = NAN; ///< mean component toward the joint above (across the axis)
  double axisAngleDeg = NAN;  ///< knees: mean angle between the fitted and Nexus's flexion axes
  int frames = 0;
};

/// The fitted hips, knees and ankles of a Plug-in Gait trial (with the femurs' axis points of
/// nexusFemurAxisPoints and the knee and ankle markers) against Plug-in Gait's definitions
/// with the fit's own flexion axes in place of the wands. The hip: Nexus's (its femur's
/// proximal point). The knee: chordJointCentre from Nexus's hip centre and the KNE marker at
/// Nexus's own knee centre's distance from it, toward the fitted knee axis; the ankle: the same
/// from that knee centre and the ANK marker toward the fitted ankle's first axis. Each axis is
/// taken pointing from the marker toward Nexus's centre. Per frame where the fit is posed and
/// the points are seen; order left hip, knee, ankle, then right. std::invalid_argument when the
/// trial lacks a point or the skeleton a joint.
std::vector<ChordComparison> compareWithChordCentres(const MarkerTrial& trial,
                                                     const SkeletonTemplate& skeleton,
                                                     const std::vector<Pose>& poses,
                                                     const std::vector<std::uint8_t>& posed);

/// A fitted flexion angle against the one Nexus's joint centres give, frame by frame
/// (compareFlexionWithNexus).
struct FlexionComparison {
  std::string joint;   ///< LeftUpLeg: the hip's flexion, LeftLeg: the knee's, LeftForeArm: the
                       ///< elbow's; then the right
  double nexusLow = NAN, nexusHigh = NAN;  ///< Nexus's range over the frames, degrees
  double offset = NAN;       ///< mean of fit - Nexus, degrees
  double sd = NAN;           ///< standard deviation of fit - Nexus over the frames, degrees
  double correlation = NAN;  ///< of the two angle curves
  int frames = 0;
};

/// The hips', knees' and elbows' flexion of a Plug-in Gait trial, fitted against Nexus's, both
/// computed the same way from joint centres: the hip's is the thigh line (hip centre to knee
/// centre) turned forward from straight down in Plug-in Gait's pelvis frame (origin midway
/// between LASI and RASI, y toward LASI, x forward toward it from the PSIS' midpoint,
/// z = x × y); the knee's the angle between the thigh line and the shank line (knee centre to
/// ankle centre), 0 for a straight leg; the elbow's the same between the upper arm (shoulder to
/// elbow) and the forearm (elbow to wrist). Nexus's centres are its femur's proximal point (the
/// hip), FEO, TIO, CLO (the shoulder), HUO and RAO. The offset between the curves is where the
/// centres sit; the spread of the difference is how the motion is followed. Per frame where the
/// fit is posed and the points are seen; order left hip, knee, elbow, then right.
/// std::invalid_argument when the trial lacks a point or the skeleton a joint.
std::vector<FlexionComparison> compareFlexionWithNexus(const MarkerTrial& trial,
                                                       const SkeletonTemplate& skeleton,
                                                       const std::vector<Pose>& poses,
                                                       const std::vector<std::uint8_t>& posed);

/// A fitted knee flexion axis against the axis Nexus's own femur and tibia turn about
/// (compareKneeAxesWithNexusSegments).
struct KneeAxisComparison {
  std::string joint;               ///< LeftLeg or RightLeg
  double nexusToFunctionalDeg = NAN;  ///< Nexus's knee axis (FEO to FEL, the thigh wand's) from
                                      ///< the axis its femur and tibia frames turn about
  double fitToFunctionalDeg = NAN;    ///< mean over the frames of the fitted axis from that one
  double fitToNexusDeg = NAN;         ///< mean over the frames of the fitted axis from Nexus's
  double share = NAN;  ///< how much of the relative rotation is about that one axis (1: a hinge)
  int frames = 0;
};

/// The knee flexion axes of a Plug-in Gait trial with Nexus's femur and tibia frames (the femur's
/// FEO, FEL and FEP, the tibia's TIO, TIL and TIP: origin, lateral and proximal points): the
/// functional axis is the dominant direction of the rotations of the tibia relative to the femur
/// between pairs of frames at least 20 degrees apart (eigenvector of the sum of angle * u u^T
/// over the pairs' rotation axes u, in the femur's frame), and does not depend on how Nexus's
/// frames are turned on their bones (a wand set off a few degrees turns a frame by a constant
/// rotation). Angles between axes are in [0, 90] degrees (axes, not directions). Per frame where
/// the fit is posed and the points are seen; order left, right. std::invalid_argument when the
/// trial lacks a point or the skeleton a joint.
std::vector<KneeAxisComparison> compareKneeAxesWithNexusSegments(
    const MarkerTrial& trial, const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
    const std::vector<std::uint8_t>& posed);

/// Per frame the joint positions of the posed frames (empty rows elsewhere).
std::vector<std::vector<Eigen::Vector3d>> posedJoints(const SkeletonTemplate& skeleton,
                                                      const std::vector<Pose>& poses,
                                                      const std::vector<std::uint8_t>& posed);

/// Mean distance (mm) of joint `joint` (rows of `joints`, as posedJoints gives them) from the
/// trial's point `point` over the frames where both are known, their count in `frames`; NaN
/// when there is no such frame or no such point.
double meanDistance(const MarkerTrial& trial, const std::string& point, int joint,
                    const std::vector<std::vector<Eigen::Vector3d>>& joints, int* frames);

/// A fitted joint against the midpoint of two markers of a trial: OpenSim's static trial's
/// femoral epicondyles for the knee, its malleoli for the ankle (compareWithMarkerMidpoints).
struct MidpointComparison {
  std::string joint;  ///< the humanoid template's: LeftLeg (knee), LeftFoot (ankle)...
  std::string lateral, medial;  ///< the two markers
  double mean = NAN;            ///< mean distance over the frames, mm
  int frames = 0;
};

/// OpenSim gait2354's knees and ankles (left knee, left ankle, right knee, right ankle), each with
/// its lateral and medial markers (L.Knee.Lat, L.Knee.Med, ...), `mean` and `frames` unset.
std::vector<MidpointComparison> openSimEpicondylesAndMalleoli();

/// Fills each row's mean distance of the fitted joint from the midpoint of its two markers over
/// the frames where the fit is posed and both markers are seen. std::invalid_argument when the
/// trial lacks a marker or the skeleton a joint.
void compareWithMarkerMidpoints(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                                const std::vector<Pose>& poses,
                                const std::vector<std::uint8_t>& posed,
                                std::vector<MidpointComparison>* rows);

/// The Plug-in Gait segment origins kept in the cut trials (PELO, LFEO, ... RHNO: every *O point
/// of the Plug-in Gait model outputs).
const std::vector<std::string>& nexusSegmentOrigins();

/// The femurs' proximal and lateral axis points that the cut trials keep beside the origins
/// (LFEP, LFEL, RFEP, RFEL). Nexus writes a femur's axis points as far from its origin (the knee
/// centre) as the hip centre is in that frame (414 to 442 mm over the walk: its knee centres
/// follow the thigh wands), so the proximal point is the hip joint centre (fixed in Nexus's
/// pelvis frame, 112.3 mm either side of its origin in both trials); the lateral point gives
/// Plug-in Gait's knee flexion axis (the plane of the thigh wand).
const std::vector<std::string>& nexusFemurAxisPoints();

/// The tibias' lateral and proximal axis points that the cut trials keep beside their origins
/// (LTIL, LTIP, RTIL, RTIP): with TIO they give Nexus's tibia frames.
const std::vector<std::string>& nexusTibiaAxisPoints();

}  // namespace skelfit::test
