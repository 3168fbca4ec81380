#pragma once
// Seeded generator of synthetic gym trials with known answers.
//
// An actor is made from the humanoid template with chosen bone lengths (slight left/right
// asymmetry); a motion exercises each joint over a chosen range; markers of a marker set are
// placed on their segments; soft-tissue artefact (smooth displacement of a marker on its segment,
// driven by the neighbouring joint angles), measurement noise and occlusion gaps are added.
// The truth (per-frame poses, joint centres, bone lengths, clean marker positions) is returned.
//
// The lab is Z up with the actor standing on the floor z = 0 around the origin. The actor (bone
// lengths, marker placements, artefact model) depends only on seed, scale, asymmetry and marker
// set, not on the motion, duration, noise or gaps: trials generated with the same seed are of
// the same actor (calibrate on kRangeOfMotion, then solve kWalk with the calibrated skeleton).
// See GymGenerator.cpp for the models.

#include <functional>
#include <map>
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
};

struct GymTrial {
  MarkerTrial trial;  ///< what a capture system would deliver (noise, artefact, gaps)
  GymTruth truth;
};

/// Generates a trial; deterministic for given options.
GymTrial generateGym(const GymOptions& options);

}  // namespace skelfit::test
