// BVH export: exact header text, Z-X-Y Euler decomposition (also at gimbal lock), round trips of
// humanoid poses through the reader, units, reader errors.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"

using namespace skelfit;

namespace {

constexpr double kDegree = M_PI / 180.0;

SkeletonTemplate twoJointTemplate() {
  SkeletonTemplate skeleton;
  skeleton.setName("tiny");
  Articulation base;
  base.name = "Base";
  base.restTranslation = Eigen::Vector3d(10, 20, 30);
  base.dofs = {Dof{"yaw", Eigen::Vector3d::UnitY()}};
  skeleton.addArticulation(base);
  Articulation tip;
  tip.name = "Tip";
  tip.parent = 0;
  tip.restTranslation = Eigen::Vector3d(0, 100, 0);
  tip.lengthScale = 1.5;
  tip.dofs = {Dof{"flex", Eigen::Vector3d::UnitX()}};
  tip.endSite = Eigen::Vector3d(0, 50, 0);
  skeleton.addArticulation(tip);
  return skeleton;
}

// Compares BVH joint positions (converted back to mm and to the lab) with the template's.
double largestJointError(const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
                         const BvhOptions& options) {
  const BvhDocument bvh = parseBvh(bvhText(skeleton, poses, 100.0, options), "memory");
  EXPECT_EQ(bvh.frames.size(), poses.size());
  EXPECT_EQ(bvh.joints.size(), static_cast<size_t>(skeleton.articulationCount()));
  const Eigen::Matrix3d labToBvh = labToBvhRotation(options.labUp);
  const double unit = millimetresPerUnit(options.units);
  double largest = 0.0;
  for (size_t f = 0; f < poses.size(); ++f) {
    std::vector<Eigen::Isometry3d> expected;
    forwardKinematics(skeleton, poses[f], &expected);
    const std::vector<Eigen::Isometry3d> got = bvhJointTransforms(bvh, static_cast<int>(f));
    for (int i = 0; i < skeleton.articulationCount(); ++i) {
      const Articulation& a = skeleton.articulation(i);
      const int j = bvh.find(a.name);
      EXPECT_GE(j, 0) << a.name;
      if (j < 0) continue;
      const Eigen::Vector3d want = labToBvh * expected[i].translation();
      largest = std::max(largest, (unit * got[j].translation() - want).norm());
      if (a.endSite) {
        EXPECT_TRUE(bvh.joints[j].endSite.has_value()) << a.name;
        const Eigen::Vector3d wantEnd = labToBvh * (expected[i] * (a.lengthScale * *a.endSite));
        const Eigen::Vector3d gotEnd = unit * (got[j] * *bvh.joints[j].endSite);
        largest = std::max(largest, (gotEnd - wantEnd).norm());
      }
    }
  }
  return largest;
}

Pose randomPose(const SkeletonTemplate& skeleton, std::mt19937* engine) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Pose pose;
  for (const Articulation& a : skeleton.articulations()) {
    for (const Dof& dof : a.dofs) {
      pose.dofValues.push_back(dof.lowerLimit + (dof.upperLimit - dof.lowerLimit) * unit(*engine));
    }
  }
  pose.rootPosition = Eigen::Vector3d(4000 * unit(*engine) - 2000, 4000 * unit(*engine) - 2000,
                                      500 + 1000 * unit(*engine));
  pose.rootOrientation = Eigen::Quaterniond(unit(*engine) - 0.5, unit(*engine) - 0.5,
                                            unit(*engine) - 0.5, unit(*engine) - 0.5)
                             .normalized();
  return pose;
}

}  // namespace

TEST(Bvh, HeaderAndMotionOfATwoJointTemplateMatchGoldenText) {
  const SkeletonTemplate skeleton = twoJointTemplate();
  Pose pose;
  pose.rootPosition = Eigen::Vector3d(1, 2, 3);
  pose.dofValues = {90 * kDegree, -30 * kDegree};
  BvhOptions options;
  options.units = BvhUnits::kMillimetres;
  options.labUp = LabUpAxis::kY;
  options.decimals = 3;
  const std::string golden =
      "HIERARCHY\n"
      "ROOT Base\n"
      "{\n"
      "\tOFFSET 0.000 0.000 0.000\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "\tJOINT Tip\n"
      "\t{\n"
      "\t\tOFFSET 0.000 150.000 0.000\n"
      "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "\t\tEnd Site\n"
      "\t\t{\n"
      "\t\t\tOFFSET 0.000 75.000 0.000\n"
      "\t\t}\n"
      "\t}\n"
      "}\n"
      "MOTION\n"
      "Frames: 1\n"
      "Frame Time: 0.010000000\n"
      "11.000 22.000 33.000 0.000 0.000 90.000 0.000 -30.000 0.000\n";
  EXPECT_EQ(bvhText(skeleton, {pose}, 100.0, options), golden);
}

TEST(Bvh, ZUpLabIsTurnedToYUpAndUnitsConvert) {
  const SkeletonTemplate skeleton = twoJointTemplate();
  Pose pose;
  pose.rootPosition = Eigen::Vector3d(100, 200, 300);  // Z-up lab, mm
  pose.dofValues = {0, 0};
  BvhOptions options;  // cm, Z-up lab
  const BvhDocument bvh = parseBvh(bvhText(skeleton, {pose}, 120.0, options), "memory");
  // Offsets in cm; the root at (x, z, -y) of the lab position plus its folded offset.
  EXPECT_TRUE(bvh.joints[1].offset.isApprox(Eigen::Vector3d(0, 15, 0)));
  const Eigen::Vector3d root = bvhJointPositions(bvh, 0)[0];
  EXPECT_LT((root - Eigen::Vector3d(11, 33, -22)).norm(), 1e-6);
  EXPECT_NEAR(bvh.frameTime, 1.0 / 120.0, 1e-9);
  for (BvhUnits units : {BvhUnits::kMillimetres, BvhUnits::kCentimetres, BvhUnits::kMetres}) {
    options.units = units;
    const BvhDocument scaled = parseBvh(bvhText(skeleton, {pose}, 120.0, options), "memory");
    EXPECT_NEAR(scaled.joints[1].offset.y() * millimetresPerUnit(units), 150.0, 1e-6);
  }
}

TEST(Bvh, EulerZxyReconstructsRotationsIncludingGimbalLock) {
  std::mt19937 engine(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d r =
        Eigen::Quaterniond(angle(engine), angle(engine), angle(engine), angle(engine))
            .normalized()
            .toRotationMatrix();
    EXPECT_LT((rotationZxy(eulerZxy(r)) - r).norm(), 1e-12);
  }
  for (double delta : {0.0, 1e-14, 1e-12, 1e-10, 1e-9, 1e-8, 1e-6, 1e-3}) {
    for (double sign : {-1.0, 1.0}) {
      const Eigen::Vector3d angles(0.7, sign * (M_PI / 2 - delta), -1.1);
      const Eigen::Matrix3d r = rotationZxy(angles);
      EXPECT_LT((rotationZxy(eulerZxy(r)) - r).norm(), 1e-9) << delta;
      const Eigen::Vector3d previous(0.5, sign * M_PI / 2, -0.9);
      EXPECT_LT((rotationZxy(eulerZxy(r, previous)) - r).norm(), 1e-9) << delta;
    }
  }
}

TEST(Bvh, EulerAnglesStayContinuousThroughWholeTurns) {
  // A root turning twice about the vertical: the written angles are unwrapped past 180 degrees.
  // Template Y up carried to the Z-up lab (as the gym does), then turned about the lab Z.
  const SkeletonTemplate skeleton = twoJointTemplate();
  Eigen::Matrix3d labFromTemplate;
  labFromTemplate << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  std::vector<Pose> standing, lying;
  for (int f = 0; f <= 200; ++f) {
    Pose pose;
    pose.dofValues = {0.2, 0.3};
    const Eigen::AngleAxisd turn(4 * M_PI * f / 200.0, Eigen::Vector3d::UnitZ());
    pose.rootOrientation = Eigen::Quaterniond(turn * labFromTemplate);
    standing.push_back(pose);
    // Template Y left horizontal in the lab: the root rotation sits at the Z-X-Y singularity.
    pose.rootOrientation = Eigen::Quaterniond(turn);
    lying.push_back(pose);
  }
  // Passing exactly through the singularity, Euler angles cannot stay continuous; the motion
  // must still be exact.
  EXPECT_LT(largestJointError(skeleton, lying, BvhOptions()), 1e-3);
  EXPECT_LT(largestJointError(skeleton, standing, BvhOptions()), 1e-3);
  const BvhDocument bvh = parseBvh(bvhText(skeleton, standing, 100.0, BvhOptions()), "memory");
  for (size_t f = 1; f < bvh.frames.size(); ++f) {
    for (int c = 3; c < 9; ++c) {
      EXPECT_LT(std::abs(bvh.frames[f][c] - bvh.frames[f - 1][c]), 5.0) << f;
    }
  }
  double lowest = 1e9, highest = -1e9;
  for (const auto& frame : bvh.frames) {
    for (int c = 3; c < 6; ++c) {
      lowest = std::min(lowest, frame[c]);
      highest = std::max(highest, frame[c]);
    }
  }
  EXPECT_GT(highest - lowest, 700.0);  // two turns, unwrapped
}

TEST(Bvh, RandomHumanoidPosesRoundTripWithinATenthOfAMillimetre) {
  SkeletonTemplate humanoid = loadTemplate("humanoid");
  humanoid.articulation(humanoid.find("LeftLeg")).lengthScale = 1.07;
  humanoid.articulation(humanoid.find("RightForeArm")).lengthScale = 0.93;
  std::mt19937 engine(11);
  std::vector<Pose> poses;
  for (int i = 0; i < 300; ++i) poses.push_back(randomPose(humanoid, &engine));
  for (BvhUnits units : {BvhUnits::kMillimetres, BvhUnits::kCentimetres, BvhUnits::kMetres}) {
    for (LabUpAxis up : {LabUpAxis::kZ, LabUpAxis::kY}) {
      BvhOptions options;
      options.units = units;
      options.labUp = up;
      EXPECT_LT(largestJointError(humanoid, poses, options), 0.1);
    }
  }
}

TEST(Bvh, NearGimbalLockPosesRoundTrip) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const int spine = humanoid.dofOffset(humanoid.find("Spine"));
  const int hip = humanoid.dofOffset(humanoid.find("LeftUpLeg"));
  const int arm = humanoid.dofOffset(humanoid.find("RightArm"));
  std::vector<Pose> poses;
  for (double delta : {0.0, 1e-12, 1e-9, 1e-7, 1e-5, -1e-9, -1e-5}) {
    for (double sign : {-1.0, 1.0}) {
      Pose pose;
      pose.dofValues = humanoid.restDofValues();
      // Flexion about X by +-90 degrees puts the Z-X-Y decomposition at its singularity.
      pose.dofValues[spine] = sign * (M_PI / 2 - delta);
      pose.dofValues[spine + 1] = 0.3;
      pose.dofValues[spine + 2] = -0.4;
      pose.dofValues[hip] = sign * (M_PI / 2 + delta);
      pose.dofValues[hip + 1] = 0.2;
      pose.dofValues[hip + 2] = 0.5;
      pose.dofValues[arm] = 0.4;
      pose.dofValues[arm + 1] = -M_PI / 2 + delta;
      // Root at the singularity too: lab Z-up, so the root frame's X flexed 90 degrees.
      pose.rootOrientation =
          Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(sign * delta, Eigen::Vector3d::UnitX()));
      pose.rootPosition = Eigen::Vector3d(100, -50, 900);
      poses.push_back(pose);
    }
  }
  EXPECT_LT(largestJointError(humanoid, poses, BvhOptions()), 0.1);
}

TEST(Bvh, GymTruthMotionRoundTripsForEveryFrame) {
  test::GymOptions options;
  options.durationSeconds = 20.0;
  options.noiseMm = 0.0;
  const test::GymTrial gym = test::generateGym(options);
  for (BvhUnits units : {BvhUnits::kCentimetres, BvhUnits::kMetres}) {
    BvhOptions bvhOptions;
    bvhOptions.units = units;
    EXPECT_LT(largestJointError(gym.truth.skeleton, gym.truth.poses, bvhOptions), 0.5);
  }
}

TEST(Bvh, WriteBvhWritesTheTextAtomically) {
  const std::filesystem::path directory = test::scratchDirectory("bvh-write");
  const SkeletonTemplate skeleton = twoJointTemplate();
  Pose pose;
  pose.dofValues = {0.1, 0.2};
  const std::filesystem::path file = directory / "motion.bvh";
  writeBvh(skeleton, {pose, pose}, 60.0, BvhOptions(), file);
  EXPECT_EQ(test::readFileBytes(file), bvhText(skeleton, {pose, pose}, 60.0, BvhOptions()));
  const BvhDocument bvh = readBvh(file);
  EXPECT_EQ(bvh.frames.size(), 2u);
  EXPECT_EQ(bvh.channelCount, 9);
  // A failed write (directory missing) leaves no partial file behind and reports the problem.
  EXPECT_ANY_THROW(writeBvh(skeleton, {pose}, 60.0, BvhOptions(), directory / "no" / "x.bvh"));
  EXPECT_FALSE(std::filesystem::exists(directory / "no"));
}

TEST(Bvh, RejectsPosesThatDoNotFitTheTemplate) {
  const SkeletonTemplate skeleton = twoJointTemplate();
  Pose pose;
  pose.dofValues = {0.1};
  EXPECT_THROW(bvhText(skeleton, {pose}, 60.0), std::invalid_argument);
  pose.dofValues = {0.1, std::nan("")};
  EXPECT_THROW(bvhText(skeleton, {pose}, 60.0), std::invalid_argument);
  pose.dofValues = {0.1, 0.2};
  EXPECT_THROW(bvhText(skeleton, {pose}, 0.0), std::invalid_argument);
  BvhOptions options;
  options.decimals = 0;
  EXPECT_THROW(bvhText(skeleton, {pose}, 60.0, options), std::invalid_argument);
}

TEST(Bvh, ReaderReportsBrokenFiles) {
  Pose pose;
  pose.dofValues = {0.1, 0.2};
  const std::string good = bvhText(twoJointTemplate(), {pose}, 60.0);
  EXPECT_NO_THROW(parseBvh(good, "good.bvh"));
  auto kindOf = [](const std::string& text) {
    try {
      parseBvh(text, "bad.bvh");
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), "bad.bvh");
      return error.kind();
    }
    ADD_FAILURE() << "accepted:\n" << text;
    return ErrorKind::kIo;
  };
  EXPECT_EQ(kindOf(good.substr(0, good.size() / 2)), ErrorKind::kTruncated);
  EXPECT_EQ(kindOf(good.substr(0, good.find('\n', good.size() / 2))), ErrorKind::kTruncated);
  EXPECT_EQ(kindOf(good.substr(0, good.rfind(' '))), ErrorKind::kTruncated);
  std::string text = good;
  text.replace(text.find("Frames: 1"), 9, "Frames: 99999999");
  EXPECT_EQ(kindOf(text), ErrorKind::kTruncated);
  text = good;
  text.replace(text.find("Zrotation"), 9, "Wrotation");
  EXPECT_EQ(kindOf(text), ErrorKind::kCorrupt);
  text = good;
  text.replace(text.find("CHANNELS 3"), 10, "CHANNELS 9");
  EXPECT_EQ(kindOf(text), ErrorKind::kCorrupt);
  text = good;
  text.replace(text.find("OFFSET 0.000000 15.000000"), 25, "OFFSET 0.000000 nan");
  EXPECT_EQ(kindOf(text), ErrorKind::kInvalid);
  text = good;
  text.replace(text.find("Frame Time:"), 11, "Frame Tim:");
  EXPECT_EQ(kindOf(text), ErrorKind::kCorrupt);
  EXPECT_EQ(kindOf(good + " 1.0\n"), ErrorKind::kCorrupt);
  std::string deep = "HIERARCHY\n";
  for (int i = 0; i < 300; ++i) {
    deep += (i == 0 ? "ROOT j" : "JOINT j") + std::to_string(i) + "\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  }
  EXPECT_EQ(kindOf(deep), ErrorKind::kUnsupported);
  EXPECT_THROW(readBvh("/nonexistent/file.bvh"), InputError);
}
