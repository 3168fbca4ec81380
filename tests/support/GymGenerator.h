#pragma once
// Seeded generator of synthetic gym trials with known answers.
//
// An actor is made from the humanoid template with chosen bone lengths (slight left/right
// asymmetry); a motion exercises each joint over a chosen range; markers of a marker set are
// placed on their segments; soft-tissue artefact (smooth displacement of a marker on its segment,
// driven by the neighbouring joint angles), measurement noise and occlusion gaps are added.
// The truth (per-frame poses, joint centres, bone lengths, clean marker positions) is returned.
//
// The lab is Z up with the actor standing on the floor z = 0 around the origin (GymOptions::lab
// and headingDegrees turn it: a Y-up lab, any heading). A zoo actor (GymActor::kZoo) also has
// its joints and markers placed off the template's. The actor (bone
// lengths, marker placements, artefact model) depends only on seed, scale, asymmetry and marker
// set, not on the motion, duration, noise or gaps: trials generated with the same seed are of
// the same actor (calibrate on kRangeOfMotion, then solve kWalk with the calibrated skeleton).
// See GymGenerator.cpp for the models.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::test {

enum class GymMotion {
  kRangeOfMotion,  ///< the calibration gym: each joint exercised in turn, then combined
  kWalk,           ///< a walking-like cyclic motion
  kReachAndSquat,  ///< reaching, squatting and turning
};

/// Who is in front of the cameras.
enum class GymActor {
  /// The humanoid template with varied bone lengths, markers 2-5 mm off the marker set's nominal
  /// placement (the default: every trial generated before the zoo existed is unchanged).
  kTemplate,
  /// An actor of the zoo: bone lengths varied as for kTemplate, joint placement off the
  /// template's (hip centres +-15 mm per axis in the pelvis frame, lumbar and neck pivots +-20 mm,
  /// sternoclavicular and gleno-humeral joints +-25 mm, knee flexion axes tilted by 1-5 degrees,
  /// elbow carrying angles of 5-15 degrees), markers up to 20 mm off their nominal placement
  /// (never closer to the bone), and the motion varied (per-DOF amplitude, pace, neutral
  /// posture). Drawn from streams of their own: the kTemplate actor of a seed is not changed.
  kZoo,
};

/// The lab's vertical axis. The trial is generated Z up and then turned by the heading (about the
/// vertical) and, for kYUp, by the fixed rotation (x, y, z) -> (x, z, -y).
enum class GymLab { kZUp, kYUp };

struct GymOptions {
  unsigned seed = 1;
  /// Another take of the same actor: the motion, noise and gaps are drawn anew for each take;
  /// the actor (bones, marker placements, artefact model) is the seed's. 0 is the seed's own.
  unsigned take = 0;
  GymMotion motion = GymMotion::kRangeOfMotion;
  double durationSeconds = 20.0;
  double rate = 120.0;
  double noiseMm = 0.2;         ///< standard deviation of measurement noise per axis
  double skinArtefactMm = 0.0;  ///< peak artefact on thigh and upper arm markers (others less)
  double gapFraction = 0.0;     ///< share of samples hidden, in gaps of several frames
  double rangeOfMotion = 1.0;   ///< fraction of the full exercise range of each joint
  double asymmetry = 0.02;      ///< relative left/right difference of bone lengths
  double scale = 1.0;           ///< overall size of the actor relative to the template
  std::string markerSet = "cmu41";
  /// Peak angle (degrees) by which markers flagged noisy on a segment with a single bone below it
  /// slide around that bone's axis (skin over a twisting limb): angle(t) = peak sin(2 pi 0.3 t +
  /// m), m the marker's index. 0 (the default) leaves them fixed.
  double slideDegrees = 0.0;
  GymActor actor = GymActor::kTemplate;
  GymLab lab = GymLab::kZUp;
  /// The whole trial turned about the lab vertical through the origin by this many degrees.
  /// None: 0 for a kTemplate actor, a seeded heading in [0, 360) (per take) for a kZoo actor.
  std::optional<double> headingDegrees;
};

/// Applies one of the command-line options the test tools share for a trial's duration and
/// quality (--seconds, --noise, --artefact, --gaps, --range) to `options`. False when `option` is
/// none of them; std::invalid_argument when its value is not a number.
bool applyGymOption(const std::string& option, const std::string& value, GymOptions* options);

/// Reads a test tool's "--option value" pairs: the options of applyGymOption into `options`, the
/// others through `other(option, value)`, which returns false for an option it does not know.
/// std::invalid_argument for a missing value, an unknown option or a bad number.
void parseToolArguments(int argc, char** argv, GymOptions* options,
                        const std::function<bool(const std::string&, const std::string&)>& other);

/// The trial written to a C3D file in the scratch directory `scratch` and read back, as
/// `skelfit fit` reads it (the file stores single precision).
MarkerTrial throughC3dFile(const MarkerTrial& trial, const std::string& scratch);

/// The realistic gym of the accuracy targets: 0.5 mm noise, 12 mm skin artefact, 3 % gaps.
GymOptions realisticGymOptions(unsigned seed, double seconds = 20.0);

/// A zoo actor's realistic gym: realisticGymOptions with actor kZoo, the lab Y up for odd seeds
/// and Z up for even ones, the heading seeded.
GymOptions zooGymOptions(unsigned seed, double seconds = 20.0);

/// Turns `options` into the noise-only preset: 0.2 mm noise, no skin artefact, no gaps.
void makeNoiseOnly(GymOptions* options);

struct GymTruth {
  /// The actor: the template with its true length scales and marker local positions attached.
  SkeletonTemplate skeleton;
  /// The marker set with the true local positions (the nominal one is
  /// loadMarkerSet(GymOptions::markerSet)).
  MarkerSet markerSet;
  std::vector<Pose> poses;  ///< per frame
  /// Joint centres per frame, [frame][articulation], lab mm.
  std::vector<std::vector<Eigen::Vector3d>> joints;
  /// "<Parent>-<Child>" -> distance between the two joints, mm.
  std::map<std::string, double> boneLengths;
  /// Marker positions with skin artefact but without noise or gaps.
  MarkerTrial cleanMarkers;
  /// The lab's vertical ("Z up" or "Y up") and the heading the trial was turned by, degrees.
  std::string lab = "Z up";
  double headingDegrees = 0.0;
};

struct GymTrial {
  MarkerTrial trial;  ///< what a capture system would deliver (noise, artefact, gaps)
  GymTruth truth;
};

/// Generates a trial; deterministic for given options.
GymTrial generateGym(const GymOptions& options);

/// The first DOF value of the truth's poses outside its template limits, or a pose with the wrong
/// number of DOF values, described ("frame 12: LeftLeg.flex = 2.71 beyond [0, 2.6]"); empty when
/// every pose keeps within the limits.
std::string firstDofOutsideLimits(const GymTruth& truth);

/// The point of a segment's bones nearest `local` (segment frame, mm): the bones are the segments
/// from its joint (the origin) to each child joint and to its end site, scaled. A zoo marker's
/// offset never points toward it.
Eigen::Vector3d nearestBonePoint(const SkeletonTemplate& skeleton, int segment,
                                 const Eigen::Vector3d& local);

}  // namespace skelfit::test
