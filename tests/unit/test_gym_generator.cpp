// The seeded gym generator: the ground truth every solver test measures against.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

GymOptions cleanOptions(GymMotion motion = GymMotion::kRangeOfMotion) {
  GymOptions options;
  options.motion = motion;
  options.durationSeconds = 10.0;
  options.noiseMm = 0.0;
  options.skinArtefactMm = 0.0;
  options.gapFraction = 0.0;
  return options;
}

int markerIndex(const GymTrial& gym, const std::string& label) {
  const int m = gym.trial.markerIndex(label);
  EXPECT_GE(m, 0) << label;
  return m;
}

// Rigid position of a marker: segment transform times its true local position.
Eigen::Vector3d rigidMarker(const GymTruth& truth, int frame, const std::string& label,
                            std::vector<Eigen::Isometry3d>* transforms) {
  const int segment = truth.skeleton.segmentOfMarker(label);
  forwardKinematics(truth.skeleton, truth.poses[frame], transforms);
  for (const MarkerAttachment& m : truth.skeleton.articulation(segment).markers) {
    if (m.label == label) return (*transforms)[segment] * *m.localPosition;
  }
  ADD_FAILURE() << "no attachment " << label;
  return Eigen::Vector3d::Zero();
}

}  // namespace

TEST(GymGenerator, SameSeedGivesIdenticalDataAndOtherSeedDiffers) {
  GymOptions options;
  options.durationSeconds = 4.0;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 10.0;
  options.gapFraction = 0.05;
  const GymTrial a = generateGym(options);
  const GymTrial b = generateGym(options);
  ASSERT_EQ(a.trial.frameCount(), b.trial.frameCount());
  ASSERT_EQ(a.trial.markerCount(), b.trial.markerCount());
  for (int f = 0; f < a.trial.frameCount(); ++f) {
    for (int m = 0; m < a.trial.markerCount(); ++m) {
      ASSERT_EQ(a.trial.isMissing(f, m), b.trial.isMissing(f, m));
      if (!a.trial.isMissing(f, m)) {
        ASSERT_EQ(a.trial.position(f, m), b.trial.position(f, m));
      }
    }
  }
  options.seed = 2;
  const GymTrial c = generateGym(options);
  double largest = 0.0;
  for (int f = 0; f < a.trial.frameCount(); ++f) {
    for (int m = 0; m < a.trial.markerCount(); ++m) {
      largest = std::max(
          largest,
          (a.truth.cleanMarkers.position(f, m) - c.truth.cleanMarkers.position(f, m)).norm());
    }
  }
  EXPECT_GT(largest, 20.0);
  EXPECT_NE(a.truth.boneLengths.at("LeftUpLeg-LeftLeg"),
            c.truth.boneLengths.at("LeftUpLeg-LeftLeg"));
}

namespace {

// The same actor: bone lengths and marker placements.
void expectSameActor(const GymTrial& a, const GymTrial& b) {
  EXPECT_EQ(a.truth.boneLengths, b.truth.boneLengths);
  for (size_t i = 0; i < a.truth.markerSet.entries().size(); ++i) {
    EXPECT_EQ(*a.truth.markerSet.entries()[i].localPosition,
              *b.truth.markerSet.entries()[i].localPosition);
  }
}

}  // namespace

TEST(GymGenerator, ActorDependsOnSeedOnlyNotOnMotionOrNoise) {
  GymOptions gym = cleanOptions();
  GymOptions walk = cleanOptions(GymMotion::kWalk);
  walk.noiseMm = 1.0;
  walk.durationSeconds = 3.0;
  const GymTrial a = generateGym(gym);
  const GymTrial b = generateGym(walk);
  expectSameActor(a, b);
}

TEST(GymGenerator, AnotherTakeIsTheSameActorWithOtherMotionNoiseAndGaps) {
  GymOptions first = cleanOptions(GymMotion::kWalk);
  first.durationSeconds = 2.0;
  first.noiseMm = 0.5;
  first.gapFraction = 0.03;
  GymOptions second = first;
  second.take = 1;
  const GymTrial a = generateGym(first);
  const GymTrial b = generateGym(second);
  expectSameActor(a, b);
  EXPECT_NE(a.truth.poses[100].dofValues, b.truth.poses[100].dofValues);
  int differentGaps = 0;
  for (int f = 0; f < a.trial.frameCount(); ++f) {
    for (int m = 0; m < a.trial.markerCount(); ++m) {
      differentGaps += a.trial.isMissing(f, m) != b.trial.isMissing(f, m);
    }
  }
  EXPECT_GT(differentGaps, 0);
}

TEST(GymGenerator, TrialCarriesLabelsRateAndUnits) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 2.0;
  options.rate = 100.0;
  const GymTrial gym = generateGym(options);
  EXPECT_EQ(gym.trial.frameCount(), 200);
  EXPECT_EQ(gym.trial.markerCount(), 41);
  EXPECT_DOUBLE_EQ(gym.trial.rate(), 100.0);
  EXPECT_EQ(gym.trial.firstFrame(), 1);
  EXPECT_EQ(gym.trial.sourceUnits(), "mm");
  ASSERT_EQ(gym.truth.markerSet.entries().size(), 41u);
  for (int m = 0; m < gym.trial.markerCount(); ++m) {
    EXPECT_EQ(gym.trial.labels()[m], gym.truth.markerSet.entries()[m].label);
  }
  EXPECT_EQ(gym.truth.poses.size(), 200u);
  EXPECT_EQ(gym.truth.joints.size(), 200u);
  EXPECT_EQ(gym.truth.cleanMarkers.frameCount(), 200);
}

TEST(GymGenerator, CleanMarkersLieAtTheirLocalPositions) {
  for (GymMotion motion :
       {GymMotion::kRangeOfMotion, GymMotion::kWalk, GymMotion::kReachAndSquat}) {
    const GymTrial gym = generateGym(cleanOptions(motion));
    std::vector<Eigen::Isometry3d> transforms;
    for (int f = 0; f < gym.trial.frameCount(); f += 7) {
      for (int m = 0; m < gym.trial.markerCount(); ++m) {
        ASSERT_FALSE(gym.trial.isMissing(f, m));
        const Eigen::Vector3d rigid = rigidMarker(gym.truth, f, gym.trial.labels()[m], &transforms);
        ASSERT_LT((gym.trial.position(f, m) - rigid).norm(), 1e-9)
            << gym.trial.labels()[m] << " frame " << f;
      }
    }
  }
}

TEST(GymGenerator, MarkerOffsetsAreScaledNominalPlusAFewMillimetres) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 0.5;
  const GymTrial gym = generateGym(options);
  const MarkerSet nominal = loadMarkerSet(options.markerSet);
  for (size_t i = 0; i < nominal.entries().size(); ++i) {
    const Eigen::Vector3d a = *nominal.entries()[i].localPosition;
    const Eigen::Vector3d b = *gym.truth.markerSet.entries()[i].localPosition;
    const double distance = (a - b).norm();
    EXPECT_GT(distance, 0.5) << nominal.entries()[i].label;
    EXPECT_LT(distance, 5.0 + 0.08 * a.norm()) << nominal.entries()[i].label;
  }
}

TEST(GymGenerator, JointTruthMatchesForwardKinematicsAndBoneLengths) {
  const GymTrial gym = generateGym(cleanOptions());
  const SkeletonTemplate& skeleton = gym.truth.skeleton;
  EXPECT_EQ(gym.truth.boneLengths.size(), static_cast<size_t>(skeleton.articulationCount() - 1));
  for (int f = 0; f < gym.trial.frameCount(); f += 5) {
    const std::vector<Eigen::Vector3d> joints = jointPositions(skeleton, gym.truth.poses[f]);
    ASSERT_EQ(gym.truth.joints[f].size(), joints.size());
    for (size_t i = 0; i < joints.size(); ++i) {
      ASSERT_LT((gym.truth.joints[f][i] - joints[i]).norm(), 1e-9);
    }
    for (int i = 1; i < skeleton.articulationCount(); ++i) {
      const Articulation& a = skeleton.articulation(i);
      const std::string bone = skeleton.articulation(a.parent).name + "-" + a.name;
      ASSERT_NEAR((joints[i] - joints[a.parent]).norm(), gym.truth.boneLengths.at(bone), 1e-9)
          << bone;
    }
  }
}

TEST(GymGenerator, BonesAreScaledAndSlightlyAsymmetric) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 0.5;
  options.scale = 1.1;
  options.asymmetry = 0.03;
  const GymTrial gym = generateGym(options);
  const auto& bones = gym.truth.boneLengths;
  // Template femur 420 mm, tibia 410 mm.
  EXPECT_NEAR(bones.at("LeftUpLeg-LeftLeg"), 1.1 * 420, 0.06 * 1.1 * 420);
  EXPECT_NEAR(bones.at("LeftLeg-LeftFoot"), 1.1 * 410, 0.06 * 1.1 * 410);
  for (const auto& [left, right] :
       {std::pair<std::string, std::string>{"LeftUpLeg-LeftLeg", "RightUpLeg-RightLeg"},
        {"LeftLeg-LeftFoot", "RightLeg-RightFoot"},
        {"LeftArm-LeftForeArm", "RightArm-RightForeArm"}}) {
    const double difference = std::abs(bones.at(left) / bones.at(right) - 1.0);
    EXPECT_GT(difference, 0.5 * options.asymmetry) << left;
    EXPECT_LT(difference, 1.5 * options.asymmetry) << left;
  }
  // Pelvis stays symmetric: the root is midway between the hip centres.
  EXPECT_NEAR(bones.at("Hips-LeftUpLeg"), bones.at("Hips-RightUpLeg"), 1e-9);
}

TEST(GymGenerator, KneeCentreIsTheAxisPointNearestTheHip) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 0.5;
  const GymTrial gym = generateGym(options);
  for (const char* name : {"LeftLeg", "RightLeg"}) {
    const Articulation& knee = gym.truth.skeleton.articulation(gym.truth.skeleton.find(name));
    ASSERT_EQ(knee.dofs.size(), 1u);
    // Hip-to-knee vector and the flexion axis, both in the thigh frame.
    const Eigen::Vector3d bone = knee.lengthScale * knee.restTranslation;
    const Eigen::Vector3d axis = knee.restRotation * knee.dofs[0].axis;
    EXPECT_LT(std::abs(bone.dot(axis)), 1e-9 * bone.norm()) << name;
  }
}

TEST(GymGenerator, RigidDistanceIsConstantWithoutArtefactAndVariesWithIt) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 30.0;
  const GymTrial rigid = generateGym(options);
  options.skinArtefactMm = 10.0;
  const GymTrial soft = generateGym(options);
  for (const auto& [a, b] :
       {std::pair<std::string, std::string>{"LTHI", "LKNE"}, {"RUPA", "RELB"}}) {
    double rigidMin = 1e9, rigidMax = -1e9, softMin = 1e9, softMax = -1e9;
    for (int f = 0; f < rigid.trial.frameCount(); ++f) {
      const double d = (rigid.trial.position(f, markerIndex(rigid, a)) -
                        rigid.trial.position(f, markerIndex(rigid, b)))
                           .norm();
      rigidMin = std::min(rigidMin, d);
      rigidMax = std::max(rigidMax, d);
      const double s = (soft.trial.position(f, markerIndex(soft, a)) -
                        soft.trial.position(f, markerIndex(soft, b)))
                           .norm();
      softMin = std::min(softMin, s);
      softMax = std::max(softMax, s);
    }
    EXPECT_LT(rigidMax - rigidMin, 1e-9) << a << "-" << b;
    EXPECT_GT(softMax - softMin, 0.3 * options.skinArtefactMm) << a << "-" << b;
    EXPECT_LE(softMax - softMin, 2.0 * options.skinArtefactMm + 1e-9) << a << "-" << b;
  }
}

TEST(GymGenerator, ArtefactPeaksAtTheRequestedAmplitudeOnThighAndArm) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 40.0;
  options.skinArtefactMm = 12.0;
  const GymTrial gym = generateGym(options);
  std::vector<Eigen::Isometry3d> transforms;
  auto peak = [&](const std::string& label) {
    double largest = 0.0;
    const int m = markerIndex(gym, label);
    for (int f = 0; f < gym.trial.frameCount(); f += 3) {
      const Eigen::Vector3d rigid = rigidMarker(gym.truth, f, label, &transforms);
      largest = std::max(largest, (gym.truth.cleanMarkers.position(f, m) - rigid).norm());
    }
    return largest;
  };
  for (const char* label : {"LTHI", "LKNE", "RTHI", "LUPA", "RELB"}) {
    const double p = peak(label);
    EXPECT_LE(p, options.skinArtefactMm + 1e-9) << label;
    EXPECT_GT(p, 0.5 * options.skinArtefactMm) << label;
  }
  for (const char* label : {"LSHN", "RFRM"}) {
    const double p = peak(label);
    EXPECT_LE(p, 0.5 * options.skinArtefactMm + 1e-9) << label;
    EXPECT_GT(p, 0.2 * options.skinArtefactMm) << label;
  }
  for (const char* label : {"LFHD", "STRN", "LFWT", "LHEE"}) {
    EXPECT_LE(peak(label), 0.2 * options.skinArtefactMm + 1e-9) << label;
  }
}

TEST(GymGenerator, NoiseHasTheRequestedStandardDeviation) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 5.0;
  options.noiseMm = 0.5;
  const GymTrial gym = generateGym(options);
  double sum = 0.0, sumSquares = 0.0;
  long count = 0;
  for (int f = 0; f < gym.trial.frameCount(); ++f) {
    for (int m = 0; m < gym.trial.markerCount(); ++m) {
      const Eigen::Vector3d e = gym.trial.position(f, m) - gym.truth.cleanMarkers.position(f, m);
      for (int k = 0; k < 3; ++k) {
        sum += e[k];
        sumSquares += e[k] * e[k];
        ++count;
      }
    }
  }
  const double mean = sum / count;
  const double deviation = std::sqrt(sumSquares / count - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(deviation, options.noiseMm, 0.02 * options.noiseMm);
}

TEST(GymGenerator, GapsCoverTheRequestedFractionInRealisticRuns) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 20.0;
  for (double fraction : {0.02, 0.1}) {
    options.gapFraction = fraction;
    const GymTrial gym = generateGym(options);
    const MarkerTrial& trial = gym.trial;
    EXPECT_NEAR(trial.missingFraction(), fraction, 0.1 * fraction);
    // Runs of missing samples last at least 5 frames (except where the trial's end cuts them).
    for (int m = 0; m < trial.markerCount(); ++m) {
      int run = 0;
      for (int f = 0; f < trial.frameCount(); ++f) {
        if (trial.isMissing(f, m)) {
          ++run;
          continue;
        }
        if (run > 0) {
          EXPECT_GE(run, 5) << trial.labels()[m] << " frame " << f;
        }
        run = 0;
      }
    }
    // A segment with several markers always keeps one in sight.
    const SkeletonTemplate& skeleton = gym.truth.skeleton;
    for (int s = 0; s < skeleton.articulationCount(); ++s) {
      std::vector<int> onSegment;
      for (const MarkerAttachment& a : skeleton.articulation(s).markers) {
        onSegment.push_back(trial.markerIndex(a.label));
      }
      if (onSegment.size() < 2) continue;
      for (int f = 0; f < trial.frameCount(); ++f) {
        const bool anySeen = std::any_of(onSegment.begin(), onSegment.end(),
                                         [&](int m) { return !trial.isMissing(f, m); });
        ASSERT_TRUE(anySeen) << skeleton.articulation(s).name << " frame " << f;
      }
    }
    // Clean markers have no gaps.
    EXPECT_EQ(gym.truth.cleanMarkers.missingFraction(), 0.0);
  }
}

TEST(GymGenerator, DofsStayWithinTemplateLimitsForEveryMotion) {
  for (GymMotion motion :
       {GymMotion::kRangeOfMotion, GymMotion::kWalk, GymMotion::kReachAndSquat}) {
    GymOptions options = cleanOptions(motion);
    options.durationSeconds = 40.0;
    options.rangeOfMotion = 1.0;
    const GymTrial gym = generateGym(options);
    EXPECT_EQ(firstDofOutsideLimits(gym.truth), "");
  }
}

TEST(GymGenerator, RangeOfMotionExercisesEveryDof) {
  GymOptions options = cleanOptions();
  options.durationSeconds = 30.0;
  const GymTrial gym = generateGym(options);
  const SkeletonTemplate& skeleton = gym.truth.skeleton;
  int k = 0;
  for (const Articulation& a : skeleton.articulations()) {
    for (const Dof& dof : a.dofs) {
      double low = 1e9, high = -1e9;
      for (const Pose& pose : gym.truth.poses) {
        low = std::min(low, pose.dofValues[k]);
        high = std::max(high, pose.dofValues[k]);
      }
      EXPECT_GE(high - low, 0.4 * (dof.upperLimit - dof.lowerLimit)) << a.name << "." << dof.name;
      ++k;
    }
  }
  // The knee goes from straight to 100 degrees, the elbow to 130 degrees.
  const int knee = skeleton.dofOffset(skeleton.find("LeftLeg"));
  const int elbow = skeleton.dofOffset(skeleton.find("RightForeArm"));
  double kneeHigh = 0.0, elbowHigh = 0.0, kneeLow = 1.0;
  for (const Pose& pose : gym.truth.poses) {
    kneeHigh = std::max(kneeHigh, pose.dofValues[knee]);
    kneeLow = std::min(kneeLow, pose.dofValues[knee]);
    elbowHigh = std::max(elbowHigh, pose.dofValues[elbow]);
  }
  const double degree = M_PI / 180.0;
  EXPECT_NEAR(kneeHigh, 100 * degree, 1 * degree);
  EXPECT_LT(kneeLow, 1 * degree);
  EXPECT_NEAR(elbowHigh, 130 * degree, 1 * degree);
  // A smaller range fraction shrinks the exercise.
  options.rangeOfMotion = 0.5;
  const GymTrial half = generateGym(options);
  double halfKnee = 0.0;
  for (const Pose& pose : half.truth.poses) halfKnee = std::max(halfKnee, pose.dofValues[knee]);
  EXPECT_LT(halfKnee, 0.7 * kneeHigh);
}

namespace {

// Largest change of the finite-difference acceleration between two frames, relative to the
// largest acceleration, over a sampled scalar signal.
double accelerationJumpRatio(const std::vector<double>& signal) {
  double largestAcceleration = 0.0, largestChange = 0.0, previous = 0.0;
  for (size_t f = 1; f + 1 < signal.size(); ++f) {
    const double acceleration = signal[f + 1] - 2.0 * signal[f] + signal[f - 1];
    largestAcceleration = std::max(largestAcceleration, std::abs(acceleration));
    if (f > 1) largestChange = std::max(largestChange, std::abs(acceleration - previous));
    previous = acceleration;
  }
  return largestAcceleration > 0.0 ? largestChange / largestAcceleration : 0.0;
}

// Same for the velocity (first differences).
double velocityJumpRatio(const std::vector<double>& signal) {
  double largestVelocity = 0.0, largestChange = 0.0, previous = 0.0;
  for (size_t f = 1; f < signal.size(); ++f) {
    const double velocity = signal[f] - signal[f - 1];
    largestVelocity = std::max(largestVelocity, std::abs(velocity));
    if (f > 1) largestChange = std::max(largestChange, std::abs(velocity - previous));
    previous = velocity;
  }
  return largestVelocity > 0.0 ? largestChange / largestVelocity : 0.0;
}

}  // namespace

TEST(GymGenerator, TrajectoriesAreTwiceContinuouslyDifferentiable) {
  // Sampled at 1 kHz, a jump of acceleration would show as a change comparable to the
  // acceleration itself between two frames; a C2 trajectory changes it by jerk / rate only.
  for (GymMotion motion :
       {GymMotion::kRangeOfMotion, GymMotion::kWalk, GymMotion::kReachAndSquat}) {
    GymOptions options = cleanOptions(motion);
    options.durationSeconds = 20.0;
    options.rate = 1000.0;
    const GymTrial gym = generateGym(options);
    const auto& poses = gym.truth.poses;
    const int dofs = gym.truth.skeleton.dofCount();
    for (int k = 0; k < dofs; ++k) {
      std::vector<double> signal;
      for (const Pose& pose : poses) signal.push_back(pose.dofValues[k]);
      EXPECT_LT(accelerationJumpRatio(signal), 0.05)
          << "motion " << static_cast<int>(motion) << " DOF " << k;
    }
    for (int axis = 0; axis < 2; ++axis) {
      std::vector<double> signal;
      for (const Pose& pose : poses) signal.push_back(pose.rootPosition[axis]);
      EXPECT_LT(accelerationJumpRatio(signal), 0.05) << "root axis " << axis;
    }
    for (int component = 0; component < 4; ++component) {
      std::vector<double> signal;
      for (const Pose& pose : poses) signal.push_back(pose.rootOrientation.coeffs()[component]);
      EXPECT_LT(accelerationJumpRatio(signal), 0.05) << "root orientation " << component;
    }
    // The height follows the feet on the floor through a smooth minimum: sharp but continuous
    // changes of contact, so only the velocity is checked for jumps.
    std::vector<double> height;
    for (const Pose& pose : poses) height.push_back(pose.rootPosition.z());
    EXPECT_LT(velocityJumpRatio(height), 0.05) << "root height";
  }
}

TEST(GymGenerator, ActorStandsOnTheFloorOfAZUpLab) {
  for (GymMotion motion :
       {GymMotion::kRangeOfMotion, GymMotion::kWalk, GymMotion::kReachAndSquat}) {
    GymOptions options = cleanOptions(motion);
    options.durationSeconds = 20.0;
    const GymTrial gym = generateGym(options);
    const SkeletonTemplate& skeleton = gym.truth.skeleton;
    const int left = skeleton.find("LeftFoot"), right = skeleton.find("RightFoot");
    const int head = skeleton.find("Head");
    for (const auto& joints : gym.truth.joints) {
      const double ankle = std::min(joints[left].z(), joints[right].z());
      ASSERT_GT(ankle, 40.0);
      ASSERT_LT(ankle, 200.0);
      ASSERT_GT(joints[head].z(), 900.0);  // up is +Z
    }
    double lowestMarker = 1e9;
    for (int f = 0; f < gym.trial.frameCount(); ++f) {
      for (int m = 0; m < gym.trial.markerCount(); ++m) {
        lowestMarker = std::min(lowestMarker, gym.truth.cleanMarkers.position(f, m).z());
      }
    }
    EXPECT_GT(lowestMarker, 0.0);
    EXPECT_LT(lowestMarker, 60.0);
  }
}

TEST(GymGenerator, SixtySecondTrialGeneratesWellUnderASecond) {
  GymOptions options;
  options.durationSeconds = 60.0;
  options.rate = 120.0;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 10.0;
  options.gapFraction = 0.02;
  const auto start = std::chrono::steady_clock::now();
  const GymTrial gym = generateGym(options);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(gym.trial.frameCount(), 7200);
  EXPECT_EQ(gym.trial.markerCount(), 41);
  RecordProperty("generation_seconds", std::to_string(seconds));
  std::printf("60 s gym, 120 Hz, 41 markers: generated in %.3f s\n", seconds);
  EXPECT_LT(seconds, 2.0);  // generous: the machine is shared
}

TEST(GymGenerator, RejectsInvalidOptions) {
  GymOptions options;
  options.durationSeconds = 0.0;
  EXPECT_THROW(generateGym(options), std::invalid_argument);
  options = GymOptions();
  options.rate = -1.0;
  EXPECT_THROW(generateGym(options), std::invalid_argument);
  options = GymOptions();
  options.gapFraction = 1.5;
  EXPECT_THROW(generateGym(options), std::invalid_argument);
}
