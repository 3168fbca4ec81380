// The gym generator's zoo actors (GymActor::kZoo), labs and headings: joint and marker placement
// off the template's within the stated bounds, the truth under the solver's conventions, and the
// lab transforms exact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

GymOptions zooOptions(unsigned seed, double seconds = 0.5) {
  GymOptions options;
  options.seed = seed;
  options.actor = GymActor::kZoo;
  options.durationSeconds = seconds;
  options.noiseMm = 0.0;
  options.skinArtefactMm = 0.0;
  options.gapFraction = 0.0;
  return options;
}

/// Bone vector (mm) of an articulation in its parent's frame.
Eigen::Vector3d boneOf(const SkeletonTemplate& skeleton, const std::string& name) {
  const Articulation& a = skeleton.articulation(skeleton.find(name));
  return a.lengthScale * a.restTranslation;
}

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// The whole fit of a gym with the humanoid and cmu41 on two threads: the local stage, then the
/// global stage with `settings` (threads set here).
struct ZooFit {
  LocalResult start;
  GlobalResult fit;
};
ZooFit fitZooGym(const GymTrial& gym, GlobalSettings settings) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet("cmu41");
  LocalSettings local;
  local.adjustment.threads = 2;
  ZooFit r;
  r.start = runLocalStage(gym.trial, humanoid, markerSet, local);
  if (!r.start.adjustment.done) return r;
  settings.threads = 2;
  r.fit = runGlobalStage(gym.trial, r.start, markerSet, settings);
  return r;
}

/// The largest |fitted - true| length of the eight limb bones, mm.
double worstLimbBoneError(const SkeletonTemplate& fitted, const GymTrial& gym) {
  double worst = 0.0;
  for (const std::string& name : limbBoneNames()) {
    const Articulation& a = fitted.articulation(fitted.find(name.substr(name.find('-') + 1)));
    worst = std::max(worst, std::abs(a.lengthScale * a.restTranslation.norm() -
                                     gym.truth.boneLengths.at(name)));
  }
  return worst;
}

/// RMS distance (mm) of a fit's joint from the truth's over the frames the fit posed (none: 0);
/// `frames` receives how many those were.
double jointRmsAgainstTruth(const GlobalResult& fit, const GymTrial& gym, const std::string& name,
                            int* frames) {
  const int j = fit.skeleton.find(name);
  double squares = 0.0;
  *frames = 0;
  for (int f = 0; f < gym.trial.frameCount(); ++f) {
    if (!fit.posed[f]) continue;
    squares += (jointPositions(fit.skeleton, fit.poses[f])[j] - gym.truth.joints[f][j]).squaredNorm();
    ++*frames;
  }
  return std::sqrt(squares / std::max(*frames, 1));
}

/// The 12 evaluated limb joints, then the 6 trunk and shoulder-girdle joints.
std::vector<std::string> limbAndTrunkJointNames() {
  std::vector<std::string> names = evaluatedJointNames();
  for (const std::string& name : trunkJointNames()) names.push_back(name);
  return names;
}

/// Expects the fit's joint `name` within `boundMm` RMS of the truth (and posed in some frame),
/// printing its error.
void expectJointWithin(const GlobalResult& fit, const GymTrial& gym, const std::string& name,
                       double boundMm) {
  int frames = 0;
  const double rms = jointRmsAgainstTruth(fit, gym, name, &frames);
  ASSERT_GT(frames, 0) << name;
  std::printf("%s %.2f mm\n", name.c_str(), rms);
  EXPECT_LT(rms, boundMm) << name;
}

}  // namespace

TEST(GymZoo, JointPlacementMovesWithinTheStatedBounds) {
  double largestShoulder = 0.0, largestHip = 0.0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    GymOptions options = zooOptions(seed);
    const GymTrial zoo = generateGym(options);
    options.actor = GymActor::kTemplate;
    const GymTrial plain = generateGym(options);
    const SkeletonTemplate& z = zoo.truth.skeleton;
    const SkeletonTemplate& t = plain.truth.skeleton;
    // Same bone-length coefficients: the zoo only moves joints.
    for (int i = 0; i < z.articulationCount(); ++i) {
      EXPECT_EQ(z.articulation(i).lengthScale, t.articulation(i).lengthScale);
    }
    // Hip centres: each moved by d within +-15 mm per axis, then both by minus their mean
    // shift, so the root stays midway: the hips are symmetric about it.
    const Eigen::Vector3d left = boneOf(z, "LeftUpLeg"), right = boneOf(z, "RightUpLeg");
    EXPECT_LT((left + right).norm(), 1e-9) << seed;
    const Eigen::Vector3d halfDifference = left - boneOf(t, "LeftUpLeg");
    EXPECT_LE(halfDifference.cwiseAbs().maxCoeff(), 15.0 + 1e-9) << seed;
    largestHip = std::max(largestHip, halfDifference.cwiseAbs().maxCoeff());
    // Lumbar pivot: +-20 mm, less the hips' mean shift (+-15 mm).
    EXPECT_LE((boneOf(z, "Spine") - boneOf(t, "Spine")).cwiseAbs().maxCoeff(), 35.0 + 1e-9);
    EXPECT_LE((boneOf(z, "Neck") - boneOf(t, "Neck")).cwiseAbs().maxCoeff(), 20.0 + 1e-9);
    for (const char* name : {"LeftShoulder", "RightShoulder", "LeftArm", "RightArm"}) {
      const double moved = (boneOf(z, name) - boneOf(t, name)).cwiseAbs().maxCoeff();
      EXPECT_LE(moved, 25.0 + 1e-9) << name << " seed " << seed;
      largestShoulder = std::max(largestShoulder, moved);
    }
    // The pelvis markers moved with the re-centred frame: a marker's distance to the hip centres
    // is the template's scaled nominal distance up to the marker's own offset (<= 20 mm) and the
    // hip's move (<= 15 * sqrt(3) mm).
    const MarkerSet& markers = zoo.truth.markerSet;
    const int lfwt = markers.find("LFWT");
    ASSERT_GE(lfwt, 0);
    const double toHip = (*markers.entries()[lfwt].localPosition - left).norm();
    const double nominalToHip =
        (*plain.truth.markerSet.entries()[lfwt].localPosition - boneOf(t, "LeftUpLeg")).norm();
    EXPECT_LE(std::abs(toHip - nominalToHip), 20.0 + 5.0 + 15.0 * std::sqrt(3.0) + 1e-6);
  }
  // Over eight actors the placements really differ from the template's.
  EXPECT_GT(largestHip, 8.0);
  EXPECT_GT(largestShoulder, 15.0);
}

TEST(GymZoo, KneeAxisIsTiltedAndItsCentreIsMidwayBetweenHipAndAnkle) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    GymOptions options = zooOptions(seed);
    const GymTrial zoo = generateGym(options);
    options.actor = GymActor::kTemplate;
    const GymTrial plain = generateGym(options);
    for (const std::string side : {"Left", "Right"}) {
      const std::string name = side + "Leg";
      const SkeletonTemplate& z = zoo.truth.skeleton;
      const Articulation& knee = z.articulation(z.find(name));
      const Articulation& before = plain.truth.skeleton.articulation(z.find(name));
      ASSERT_EQ(knee.dofs.size(), 1u);
      const Eigen::Vector3d axis = knee.restRotation * knee.dofs[0].axis;
      const Eigen::Vector3d templateAxis = before.restRotation * before.dofs[0].axis;
      const double tilt = angleBetween(axis, templateAxis) / kDegree;
      EXPECT_GE(tilt, 1.0 - 1e-9) << name << " seed " << seed;
      EXPECT_LE(tilt, 5.0 + 1e-9) << name << " seed " << seed;
      // The knee (the joint, the truth's centre) is the point of the tilted axis midway between
      // the hip and ankle centres along it: the hip-to-knee and the knee-to-ankle bones have the
      // same component along the axis.
      const Eigen::Vector3d bone = knee.lengthScale * knee.restTranslation;
      const Eigen::Vector3d shank = knee.restRotation * boneOf(z, side + "Foot");
      EXPECT_LT(std::abs(bone.dot(axis) - shank.dot(axis)), 1e-9 * bone.norm()) << name;
    }
    // The shank is physically unchanged: knee joint plus ankle offset is the template's ankle.
    for (const char* side : {"Left", "Right"}) {
      const std::string leg = std::string(side) + "Leg", foot = std::string(side) + "Foot";
      const Eigen::Vector3d ankle = boneOf(zoo.truth.skeleton, leg) + boneOf(zoo.truth.skeleton, foot);
      const Eigen::Vector3d before =
          boneOf(plain.truth.skeleton, leg) + boneOf(plain.truth.skeleton, foot);
      EXPECT_LT((ankle - before).norm(), 1e-9) << side;
    }
  }
}

TEST(GymZoo, ForearmsCarryAnAngleOfFiveToFifteenDegreesTowardTheTemplatesUp) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    const GymTrial zoo = generateGym(zooOptions(seed));
    const SkeletonTemplate& z = zoo.truth.skeleton;
    for (const char* side : {"Left", "Right"}) {
      const std::string arm = std::string(side) + "ForeArm", hand = std::string(side) + "Hand";
      const Eigen::Vector3d humerus = boneOf(z, arm);  // in the upper arm's frame
      const Articulation& forearm = z.articulation(z.find(arm));
      // At zero flexion the forearm frame is the upper arm's (rest rotation identity).
      ASSERT_TRUE(forearm.restRotation.isApprox(Eigen::Quaterniond::Identity()));
      const Eigen::Vector3d radius = boneOf(z, hand);
      const double carrying = angleBetween(humerus, radius) / kDegree;
      EXPECT_GE(carrying, 5.0 - 1e-9) << side << " seed " << seed;
      EXPECT_LE(carrying, 15.0 + 1e-9) << side << " seed " << seed;
      EXPECT_GT(radius.normalized().y(), std::sin(4.9 * kDegree)) << side;  // toward up
      // The flexion axis is still the template's; the twist axis runs along the forearm.
      for (const Dof& dof : forearm.dofs) {
        if (dof.name == "twist") {
          EXPECT_GT(std::abs(dof.axis.dot(radius.normalized())), 1.0 - 1e-12);
        }
      }
    }
  }
}

TEST(GymZoo, MarkersAreUpToTwentyMillimetresOffAndNeverCloserToTheBone) {
  const MarkerSet nominal = loadMarkerSet("cmu41");
  double largest = 0.0;
  int checked = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    const GymTrial zoo = generateGym(zooOptions(seed));
    const SkeletonTemplate& z = zoo.truth.skeleton;
    for (size_t i = 0; i < nominal.entries().size(); ++i) {
      const MarkerSetEntry& entry = zoo.truth.markerSet.entries()[i];
      const int segment = z.find(entry.segment);
      // Segments whose content the zoo does not carry along (the pelvis is re-centred, the shank
      // shifted along the knee axis, the forearm turned): the offset is the whole difference
      // from the scaled nominal placement.
      const std::string& s = entry.segment;
      const bool shank = s.find("Leg") != std::string::npos && s.find("UpLeg") == std::string::npos;
      if (s == "Hips" || shank || s.find("ForeArm") != std::string::npos) continue;
      double scale = 0.0;
      const std::vector<int> children = z.children(segment);
      for (int c : children) scale += z.articulation(c).lengthScale;
      scale = children.empty() ? z.articulation(segment).lengthScale : scale / children.size();
      const Eigen::Vector3d placed = *nominal.entries()[i].localPosition * scale;
      const Eigen::Vector3d mine = *entry.localPosition;
      const double off = (mine - placed).norm();
      EXPECT_LE(off, 20.0 + 1e-9) << entry.label;
      largest = std::max(largest, off);
      // Outside the body: the offset never brings the marker nearer its segment's bones (the
      // segments from its joint to its child joints); the inward component is reflected.
      const double before = (placed - nearestBonePoint(z, segment, placed)).norm();
      const double after = (mine - nearestBonePoint(z, segment, mine)).norm();
      EXPECT_GE(after, before - 1e-9) << entry.label << " seed " << seed;
      ++checked;
    }
  }
  EXPECT_GT(checked, 8 * 20);
  EXPECT_GT(largest, 15.0);
}

TEST(GymZoo, TruthIsTheForwardKinematicsInEitherLab) {
  for (GymLab lab : {GymLab::kZUp, GymLab::kYUp}) {
    GymOptions options = zooOptions(3, 4.0);
    options.lab = lab;
    const GymTrial gym = generateGym(options);
    const SkeletonTemplate& skeleton = gym.truth.skeleton;
    std::vector<Eigen::Isometry3d> transforms;
    for (int f = 0; f < gym.trial.frameCount(); f += 13) {
      const std::vector<Eigen::Vector3d> joints = jointPositions(skeleton, gym.truth.poses[f]);
      for (size_t i = 0; i < joints.size(); ++i) {
        ASSERT_LT((gym.truth.joints[f][i] - joints[i]).norm(), 1e-8);
      }
      forwardKinematics(skeleton, gym.truth.poses[f], &transforms);
      for (int m = 0; m < gym.trial.markerCount(); ++m) {
        const int segment = skeleton.segmentOfMarker(gym.trial.labels()[m]);
        Eigen::Vector3d local = Eigen::Vector3d::Zero();
        for (const MarkerAttachment& a : skeleton.articulation(segment).markers) {
          if (a.label == gym.trial.labels()[m]) local = *a.localPosition;
        }
        ASSERT_LT((gym.trial.position(f, m) - transforms[segment] * local).norm(), 1e-8);
      }
      for (int i = 1; i < skeleton.articulationCount(); ++i) {
        const Articulation& a = skeleton.articulation(i);
        const std::string bone = skeleton.articulation(a.parent).name + "-" + a.name;
        ASSERT_NEAR((joints[i] - joints[a.parent]).norm(), gym.truth.boneLengths.at(bone), 1e-8);
      }
    }
  }
}

TEST(GymZoo, YUpLabAndHeadingAreExactRotationsOfTheZUpTrial) {
  GymOptions options = zooOptions(5, 2.0);
  options.headingDegrees = 0.0;
  options.noiseMm = 0.3;
  const GymTrial zUp = generateGym(options);
  options.lab = GymLab::kYUp;
  const GymTrial yUp = generateGym(options);
  options.lab = GymLab::kZUp;
  options.headingDegrees = 90.0;
  const GymTrial turned = generateGym(options);
  EXPECT_EQ(zUp.truth.lab, "Z up");
  EXPECT_EQ(yUp.truth.lab, "Y up");
  EXPECT_EQ(turned.truth.headingDegrees, 90.0);
  double lowestZ = 1e9, lowestY = 1e9;
  // The markers without noise (the noise is drawn in the final lab, the same numbers).
  for (int f = 0; f < zUp.trial.frameCount(); ++f) {
    for (int m = 0; m < zUp.trial.markerCount(); ++m) {
      const Eigen::Vector3d p = zUp.truth.cleanMarkers.position(f, m);
      const Eigen::Vector3d y = yUp.truth.cleanMarkers.position(f, m);
      const Eigen::Vector3d t = turned.truth.cleanMarkers.position(f, m);
      ASSERT_LT((y - Eigen::Vector3d(p.x(), p.z(), -p.y())).norm(), 1e-9);
      ASSERT_LT((t - Eigen::Vector3d(-p.y(), p.x(), p.z())).norm(), 1e-9);
      ASSERT_LT(((yUp.trial.position(f, m) - y) - (zUp.trial.position(f, m) - p)).norm(), 1e-9);
      lowestZ = std::min(lowestZ, p.z());
      lowestY = std::min(lowestY, y.y());
    }
  }
  // Standing on the floor of either lab: the lowest marker (a heel or toe) is just above it.
  EXPECT_GT(lowestZ, 0.0);
  EXPECT_LT(lowestZ, 80.0);
  EXPECT_NEAR(lowestY, lowestZ, 1e-9);
}

TEST(GymZoo, ActorIsTheSeedsWhateverTheTakeAndMotionDiffers) {
  GymOptions options = zooOptions(6, 3.0);
  const GymTrial first = generateGym(options);
  options.take = 1;
  const GymTrial second = generateGym(options);
  const SkeletonTemplate& a = first.truth.skeleton;
  const SkeletonTemplate& b = second.truth.skeleton;
  for (int i = 0; i < a.articulationCount(); ++i) {
    EXPECT_EQ(a.articulation(i).restTranslation, b.articulation(i).restTranslation);
    EXPECT_EQ(a.articulation(i).lengthScale, b.articulation(i).lengthScale);
  }
  for (size_t i = 0; i < first.truth.markerSet.entries().size(); ++i) {
    EXPECT_EQ(*first.truth.markerSet.entries()[i].localPosition,
              *second.truth.markerSet.entries()[i].localPosition);
  }
  // The seeded heading and the motion are the take's.
  EXPECT_NE(first.truth.headingDegrees, second.truth.headingDegrees);
  EXPECT_GE(first.truth.headingDegrees, 0.0);
  EXPECT_LT(first.truth.headingDegrees, 360.0);
  EXPECT_NE(first.truth.poses[200].dofValues, second.truth.poses[200].dofValues);
  // The zoo's motion is not the template actor's.
  options.take = 0;
  options.actor = GymActor::kTemplate;
  const GymTrial plain = generateGym(options);
  EXPECT_NE(first.truth.poses[200].dofValues, plain.truth.poses[200].dofValues);
}

TEST(GymZoo, DofsStayWithinTemplateLimitsForEveryMotion) {
  for (GymMotion motion : {GymMotion::kRangeOfMotion, GymMotion::kWalk, GymMotion::kReachAndSquat}) {
    GymOptions options = zooOptions(7, 20.0);
    options.motion = motion;
    const GymTrial gym = generateGym(options);
    EXPECT_EQ(firstDofOutsideLimits(gym.truth), "");
  }
}

TEST(GymZoo, PresetsAndInvalidHeading) {
  GymOptions options = zooGymOptions(3);
  EXPECT_EQ(options.actor, GymActor::kZoo);
  EXPECT_EQ(options.lab, GymLab::kYUp);
  EXPECT_EQ(zooGymOptions(4).lab, GymLab::kZUp);
  EXPECT_EQ(options.skinArtefactMm, 12.0);
  makeNoiseOnly(&options);
  EXPECT_EQ(options.noiseMm, 0.2);
  EXPECT_EQ(options.skinArtefactMm, 0.0);
  EXPECT_EQ(options.gapFraction, 0.0);
  options.headingDegrees = std::nan("");
  EXPECT_THROW(generateGym(options), std::invalid_argument);
}

// The truth's joint centres follow the solver's conventions (the knee on its tilted axis midway
// between the hip and the ankle, the root midway between the hips, elbow and wrist where their
// axes meet): the local stage, which fits centres of rotation to the markers without the
// template's geometry, finds them on a noise-only zoo gym to about a millimetre (0.3-1.0 mm on
// seed 2 of 20 s; the gleno-humeral centres, which one acromion marker pins, 4-5 mm, are not
// checked). With hingesMidway off it leaves the knees at their axis' point nearest the hip: seed
// 2's left knee 25.9 mm from the truth's along its tilted axis.
TEST(GymZoo, LocalStageFindsTheTruthsJointCentresOnANoiseOnlyGym) {
  GymOptions options = zooOptions(2, 20.0);
  options.noiseMm = 0.2;
  const GymTrial gym = generateGym(options);
  LocalSettings settings;
  settings.adjustment.threads = 2;
  auto rmsOf = [&](const LocalResult& local, const char* name) {
    const JointEstimate* joint = local.joint(name);
    EXPECT_NE(joint, nullptr) << name;
    if (!joint) return std::numeric_limits<double>::infinity();
    double squares = 0.0;
    int frames = 0;
    for (int f = 0; f < gym.trial.frameCount(); ++f) {
      if (!joint->positions[f].allFinite()) continue;
      squares += (joint->positions[f] - gym.truth.joints[f][joint->articulation]).squaredNorm();
      ++frames;
    }
    EXPECT_GT(frames, gym.trial.frameCount() / 2) << name;
    return std::sqrt(squares / std::max(frames, 1));
  };
  const LocalResult local =
      runLocalStage(gym.trial, loadTemplate("humanoid"), loadMarkerSet("cmu41"), settings);
  for (const char* name : {"Hips", "LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg", "LeftFoot",
                           "RightFoot", "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"}) {
    EXPECT_LT(rmsOf(local, name), 2.5) << name;
  }
  settings.hingesMidway = false;
  const LocalResult nearest =
      runLocalStage(gym.trial, loadTemplate("humanoid"), loadMarkerSet("cmu41"), settings);
  EXPECT_GT(rmsOf(nearest, "LeftLeg"), 20.0);
  EXPECT_LT(rmsOf(nearest, "LeftFoot"), 2.5);  // the ankle is no hinge
}

// With free offsets the global stage fits the knees' flexion axes. On the noise-only zoo gym whose
// left knee axis is tilted 3.7 degrees off the template's, with the settings for data without
// skin artefact (free offsets, no landmark prior, the offsets' prior only holding the gauges, 40
// calibration iterations, fixed priors), the whole fit meets the noise-only targets: every joint's RMS within
// max(local + 0.5, 1.5) mm, every limb bone within 2 mm (measured: joints 0.3-0.7 mm, bones
// within 0.5 mm), the fitted axes in the lab within 0.31 degrees of the truth's. With the
// template's axis (fit_axes off) the left knee is 18.3 mm RMS from the truth on this actor.
TEST(GymZoo, GlobalStageWithFreeOffsetsFitsTheTiltedKneeAxesAndMeetsTheNoiseOnlyTargets) {
  GymOptions options = zooOptions(2, 20.0);
  options.noiseMm = 0.2;
  const GymTrial gym = generateGym(options);
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  GlobalSettings settings;
  settings.freeOffsets = true;
  settings.markerPriorWeight = 0.0;
  settings.offsetPriorWeight = 0.001;
  settings.maxIterations = 40;
  settings.priorNoiseMm = 0.0;
  const ZooFit whole = fitZooGym(gym, settings);
  ASSERT_TRUE(whole.start.adjustment.done);
  const LocalResult& start = whole.start;
  const GlobalResult& fit = whole.fit;
  const SkeletonTemplate& fitted = fit.skeleton;
  double bestJoint = 1e9, worstJoint = 0.0, worstBone = 0.0, worstAxis = 0.0;
  for (const char* name : {"LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg", "LeftFoot",
                           "RightFoot", "LeftArm", "RightArm", "LeftForeArm", "RightForeArm",
                           "LeftHand", "RightHand"}) {
    const int j = fitted.find(name);
    const JointEstimate* estimate = start.joint(name);
    ASSERT_NE(estimate, nullptr) << name;
    double localSquares = 0.0, squares = 0.0;
    int localFrames = 0, frames = 0;
    for (int f = 0; f < gym.trial.frameCount(); ++f) {
      if (estimate->positions[f].allFinite()) {
        localSquares += (estimate->positions[f] - gym.truth.joints[f][j]).squaredNorm();
        ++localFrames;
      }
      if (!fit.posed[f]) continue;
      squares += (jointPositions(fitted, fit.poses[f])[j] - gym.truth.joints[f][j]).squaredNorm();
      ++frames;
    }
    ASSERT_GT(frames, gym.trial.frameCount() / 2) << name;
    ASSERT_GT(localFrames, 0) << name;
    const double localRms = std::sqrt(localSquares / localFrames);
    EXPECT_LE(std::sqrt(squares / frames), std::max(localRms + 0.5, 1.5)) << name;
    bestJoint = std::min(bestJoint, std::sqrt(squares / frames));
    worstJoint = std::max(worstJoint, std::sqrt(squares / frames));
  }
  for (const char* bone : {"LeftUpLeg-LeftLeg", "RightUpLeg-RightLeg", "LeftLeg-LeftFoot",
                           "RightLeg-RightFoot", "LeftArm-LeftForeArm", "RightArm-RightForeArm",
                           "LeftForeArm-LeftHand", "RightForeArm-RightHand"}) {
    const std::string name(bone);
    const Articulation& a = fitted.articulation(fitted.find(name.substr(name.find('-') + 1)));
    const double error =
        std::abs(a.lengthScale * a.restTranslation.norm() - gym.truth.boneLengths.at(name));
    EXPECT_LT(error, 2.0) << bone;
    worstBone = std::max(worstBone, error);
  }
  for (const char* name : {"LeftLeg", "RightLeg"}) {
    const int knee = fitted.find(name);
    double worstAngle = 0.0;
    std::vector<Eigen::Isometry3d> truthWorld, fitWorld;
    for (int f = 0; f < gym.trial.frameCount(); f += 10) {
      if (!fit.posed[f]) continue;
      forwardKinematics(gym.truth.skeleton, gym.truth.poses[f], &truthWorld);
      forwardKinematics(fitted, fit.poses[f], &fitWorld);
      const Eigen::Vector3d truthAxis =
          truthWorld[knee].linear() * gym.truth.skeleton.articulation(knee).dofs[0].axis;
      const Eigen::Vector3d fitAxis =
          fitWorld[knee].linear() * fitted.articulation(knee).dofs[0].axis;
      worstAngle = std::max(worstAngle, angleBetween(truthAxis, fitAxis));
    }
    EXPECT_LT(worstAngle, 0.5 * kDegree) << name;
    worstAxis = std::max(worstAxis, worstAngle / kDegree);
  }
  std::printf("joints %.2f-%.2f mm, worst bone %.2f mm, knee axes within %.2f degrees\n",
              bestJoint, worstJoint, worstBone, worstAxis);
  // The report's joint offsets give each fitted axis's tilt from the template's: the knees'
  // flexion axes (tilted 1-5 deg) to within 0.6 deg; the twist axes, the feet's (not tilted) to
  // within 0.6 deg, the forearms' (their carrying angles, 5-15 deg) part of the way: their prior
  // is weakPriorFactor times a hinge's (measured here, the prior fixed: 2.3 of 5.6 and 5.7 of
  // 11.3 deg; 4.6 and 10.0 with a hinge's prior, which lets the feet's drift 3.1 and 1.6 deg).
  std::vector<std::string> tilted;
  for (const GlobalResult::JointOffset& joint : fit.jointOffsets) {
    if (!std::isfinite(joint.axisTiltDegrees)) continue;
    tilted.push_back(joint.name);
    const int j = fitted.find(joint.name);
    const size_t dof = humanoid.articulation(j).dofs.size() - 1;  // the fitted DOF: the last
    const Eigen::Vector3d truthAxis = gym.truth.skeleton.articulation(j).dofs[dof].axis;
    const double truthTilt = angleBetween(truthAxis, humanoid.articulation(j).dofs[dof].axis);
    std::printf("%s: axis tilted %.2f deg (truth %.2f)\n", joint.name.c_str(),
                joint.axisTiltDegrees, truthTilt / kDegree);
    if (joint.name.find("ForeArm") == std::string::npos) {
      EXPECT_NEAR(joint.axisTiltDegrees, truthTilt / kDegree, 0.6) << joint.name;
      continue;
    }
    EXPECT_GT(truthTilt / kDegree, 4.9) << joint.name;
    // Toward the truth's axis, by at least a quarter of the carrying angle.
    const double left = angleBetween(fitted.articulation(j).dofs[dof].axis, truthAxis);
    EXPECT_LT(left, 0.75 * truthTilt) << joint.name;
    EXPECT_LT(joint.axisTiltDegrees, truthTilt / kDegree) << joint.name;
  }
  EXPECT_EQ(tilted, (std::vector<std::string>{"LeftForeArm", "RightForeArm", "LeftLeg",
                                              "LeftFoot", "RightLeg", "RightFoot"}));
}

// The priors are weighed against the residual the calibration measures (priorNoiseMm): on a
// noise-only zoo gym (0.2 mm noise, residual about 0.4 mm) the default settings weaken them
// about 25-fold, and the whole fit comes closer to the truth than with the priors fixed at the
// strength a real actor's gym (residual 7 to 9 mm) needs.
TEST(GymZoo, PriorsWeakenedToTheMeasuredResidualFreeANoiseOnlyFit) {
  GymOptions options = zooOptions(1, 20.0);
  options.noiseMm = 0.2;
  const GymTrial gym = generateGym(options);
  struct Figures {
    double jointsMean = 0.0, worstBone = 0.0;
  };
  auto figures = [&](const GlobalResult& fit) {
    Figures out;
    for (const std::string& name : evaluatedJointNames()) {
      int frames = 0;
      out.jointsMean +=
          jointRmsAgainstTruth(fit, gym, name, &frames) / evaluatedJointNames().size();
    }
    out.worstBone = worstLimbBoneError(fit.skeleton, gym);
    return out;
  };
  const GlobalSettings scaled;
  GlobalSettings fixed;
  fixed.priorNoiseMm = 0.0;
  const ZooFit scaledFit = fitZooGym(gym, scaled);
  const ZooFit fixedFit = fitZooGym(gym, fixed);
  ASSERT_TRUE(scaledFit.start.adjustment.done);
  EXPECT_EQ(fixedFit.fit.priorScale, 1.0);
  EXPECT_LT(scaledFit.fit.calibrationRms, 0.6);
  EXPECT_NEAR(scaledFit.fit.priorScale, scaledFit.fit.calibrationRms / scaled.priorNoiseMm, 1e-12);
  const Figures a = figures(scaledFit.fit), b = figures(fixedFit.fit);
  std::printf("joints mean %.2f mm (fixed priors %.2f), worst bone %.2f mm (%.2f)\n",
              a.jointsMean, b.jointsMean, a.worstBone, b.worstBone);
  EXPECT_LT(a.jointsMean, 1.5);
  EXPECT_LT(a.worstBone, 2.0);
  EXPECT_LT(a.jointsMean, 0.5 * b.jointsMean);
  EXPECT_LT(scaledFit.fit.rms, fixedFit.fit.rms);
}

// With the priors weakened to a tenth or less (a residual under 1 mm) the calibration runs four
// times its iterations and may rescale its priors a third time: in the default 10 it had not
// converged on this noise-only zoo actor (seed 9, 20 s, Y-up lab), whose left thigh came out
// 2.36 mm long (0.47 mm with 20), and with twice the iterations and two rescales its
// sternoclavicular joints ended 4.2 and 7.6 mm from the truth, where the local stage puts them
// 0.35 and 0.79 mm off.
TEST(GymZoo, ACalibrationWithWeakenedPriorsRunsToConvergence) {
  GymOptions options = zooGymOptions(9);
  makeNoiseOnly(&options);
  const GymTrial gym = generateGym(options);
  const GlobalSettings settings;
  const ZooFit whole = fitZooGym(gym, settings);
  ASSERT_TRUE(whole.start.adjustment.done);
  EXPECT_LE(whole.fit.priorScale, 0.1);
  EXPECT_GE(whole.fit.iterations, 4 * settings.maxIterations);
  const double worst = worstLimbBoneError(whole.fit.skeleton, gym);
  std::printf("worst limb bone %.2f mm after %d calibration iterations\n", worst,
              whole.fit.iterations);
  EXPECT_LT(worst, 1.2);
  for (const char* name : {"LeftShoulder", "RightShoulder"}) {
    expectJointWithin(whole.fit, gym, name, 3.5);
  }
  // The hips' precision relative to the pelvis markers, whose statistical part the pelvis
  // frame's turn about the axis through the hips (held by nothing but these weak priors) no
  // longer inflates: measured about 0.2 mm (6.07 mm while the turn counted), 0.8 mm with the
  // artefact part, at a 0.15 mm error.
  for (const char* name : {"LeftUpLeg", "RightUpLeg"}) {
    const GlobalResult::JointOffset* joint = whole.fit.jointOffset(name);
    ASSERT_NE(joint, nullptr) << name;
    std::printf("%s precision %.2f mm (statistical %.2f)\n", name, joint->precision,
                joint->precisionStatistical);
    EXPECT_LT(joint->precisionStatistical, 0.6) << name;
    EXPECT_LT(joint->precision, 1.2) << name;
  }
}

// Weakened further below a tenth (now to the fourth power of the scale's share of 0.1), the
// landmark prior no longer holds a noise-only actor's wrists where the marker set puts its
// wrist markers relative to them (this zoo actor's sit up to 20 mm off): seed 3's right wrist
// came out 1.72 mm from the truth, against the local stage's 0.3 mm; 0.55 mm now, and every
// limb joint within 1.5 mm. So are the trunk's four joints (lumbar, thoracic, neck, head). The
// sternoclavicular joints came out 2.38 and 6.01 mm from the truth while the per-frame pose
// priors kept their weights; 0.19 and 2.44 mm with those weakened too, and 0.44 and 0.56 mm
// with the clean calibration's fourfold iterations and third rescale, where the local stage,
// from the acromion markers' spheres alone, puts them 0.78 and 0.57 mm off: the target,
// max(local + 0.5, 1.5) mm, is met by both now (over the zoo, see the README). The bound
// below: 1.5 mm for every joint.
TEST(GymZoo, ANoiseOnlyFitKeepsTheLimbAndTrunkJointsWithinAMillimetreAndAHalf) {
  GymOptions options = zooGymOptions(3);
  makeNoiseOnly(&options);
  const GymTrial gym = generateGym(options);
  const ZooFit whole = fitZooGym(gym, GlobalSettings());
  ASSERT_TRUE(whole.start.adjustment.done);
  for (const std::string& name : limbAndTrunkJointNames()) {
    expectJointWithin(whole.fit, gym, name, 1.5);
  }
}

// Honest uncertainty: under skin artefact the bones' error is mostly a bias that the artefact
// leaves alike in every stretch of the gym, which the statistical part of the standard deviation
// (the residual-noise covariance or the sandwich over stretches) cannot see. The artefact part,
// artefact_sd_factor times the residual RMS of the markers around the bone, covers it. On this
// zoo actor (12 mm artefact, Y-up lab) the statistical part alone puts 4 of the 8 limb bones
// within 2 SD of the truth and the whole 7 (measured; over the zoo see the README).
TEST(GymZoo, BoneStandardDeviationsCoverTheSkinArtefactsBias) {
  const GymTrial gym = generateGym(zooGymOptions(5));
  const GlobalSettings settings;
  const ZooFit whole = fitZooGym(gym, settings);
  ASSERT_TRUE(whole.start.adjustment.done);
  const GlobalResult& fit = whole.fit;
  const SkeletonTemplate& fitted = fit.skeleton;
  int withinTotal = 0, withinStatistical = 0;
  for (const char* bone : {"LeftUpLeg-LeftLeg", "RightUpLeg-RightLeg", "LeftLeg-LeftFoot",
                           "RightLeg-RightFoot", "LeftArm-LeftForeArm", "RightArm-RightForeArm",
                           "LeftForeArm-LeftHand", "RightForeArm-RightHand"}) {
    const std::string name(bone);
    const int child = fitted.find(name.substr(name.find('-') + 1));
    const Articulation& a = fitted.articulation(child);
    const double error = a.lengthScale * a.restTranslation.norm() - gym.truth.boneLengths.at(name);
    ASSERT_TRUE(fit.boneLengthSd.count(name)) << bone;
    ASSERT_TRUE(fit.boneLengthSdStatistical.count(name)) << bone;
    const double total = fit.boneLengthSd.at(name);
    const double statistical = fit.boneLengthSdStatistical.at(name);
    // The artefact part: the factor times the residual RMS of the markers on the bone's segment,
    // its parent and its child.
    const int segment = a.parent, grand = fitted.articulation(segment).parent;
    double squares = 0.0;
    int count = 0;
    for (size_t k = 0; k < fit.markerModels.size(); ++k) {
      const int s = fit.markerModels[k].segment;
      if ((s == segment || s == child || s == grand) && std::isfinite(fit.markerRms[k])) {
        squares += fit.markerRms[k] * fit.markerRms[k];
        ++count;
      }
    }
    ASSERT_GT(count, 0) << bone;
    const double artefact = settings.artefactSdFactor * std::sqrt(squares / count);
    EXPECT_NEAR(total, std::hypot(statistical, artefact), 1e-9) << bone;
    withinTotal += std::abs(error) <= 2.0 * total;
    withinStatistical += std::abs(error) <= 2.0 * statistical;
  }
  std::printf("within 2 SD: %d of 8 (the statistical part alone: %d)\n", withinTotal,
              withinStatistical);
  EXPECT_GE(withinTotal, 7);
  EXPECT_LE(withinStatistical, 4);
}

// The joints' precision after the global stage, built as the bones' SD is: on the same actor
// (12 mm artefact) the whole fit's RMS error of the 12 limb and 6 trunk joints is within twice
// that precision for 16 of them, within twice its statistical part alone for 11 (measured; 17
// and 14 while a turn of the parent's frame that carries its markers along still counted; over
// the zoo see the README). Each joint the data place has one, at least its statistical part.
TEST(GymZoo, JointPrecisionsCoverTheWholeFitsJointError) {
  const GymTrial gym = generateGym(zooGymOptions(5));
  const ZooFit whole = fitZooGym(gym, GlobalSettings());
  ASSERT_TRUE(whole.start.adjustment.done);
  const GlobalResult& fit = whole.fit;
  int joints = 0, withinTotal = 0, withinStatistical = 0;
  for (const std::string& name : limbAndTrunkJointNames()) {
    const GlobalResult::JointOffset* joint = fit.jointOffset(name);
    ASSERT_NE(joint, nullptr) << name;
    ASSERT_TRUE(std::isfinite(joint->precision)) << name;
    EXPECT_GE(joint->precision, joint->precisionStatistical) << name;
    EXPECT_GT(joint->precisionStatistical, 0.0) << name;
    int frames = 0;
    const double rms = jointRmsAgainstTruth(fit, gym, name, &frames);
    ASSERT_GT(frames, 0) << name;
    std::printf("%s error %.2f mm, precision %.2f mm (statistical %.2f)\n", name.c_str(), rms,
                joint->precision, joint->precisionStatistical);
    ++joints;
    withinTotal += rms <= 2.0 * joint->precision;
    withinStatistical += rms <= 2.0 * joint->precisionStatistical;
  }
  std::printf("within twice the precision: %d of %d (the statistical part alone: %d)\n",
              withinTotal, joints, withinStatistical);
  EXPECT_GE(withinTotal, 15);
}
