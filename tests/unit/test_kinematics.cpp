// Forward kinematics of a small template: D_i = T(p t) R Rot(a0,q0)...
#include <gtest/gtest.h>

#include <cmath>

#include "skelfit/core/Error.h"
#include "skelfit/core/SkeletonTemplate.h"

using namespace skelfit;

namespace {

SkeletonTemplate twoLinkArm() {
  SkeletonTemplate skeleton;
  Articulation root;
  root.name = "Base";
  root.dofs = {Dof{"yaw", Eigen::Vector3d::UnitZ()}};
  skeleton.addArticulation(root);
  Articulation elbow;
  elbow.name = "Elbow";
  elbow.parent = 0;
  elbow.restTranslation = Eigen::Vector3d(300, 0, 0);
  elbow.dofs = {Dof{"flex", Eigen::Vector3d::UnitZ()}};
  skeleton.addArticulation(elbow);
  Articulation hand;
  hand.name = "Hand";
  hand.parent = 1;
  hand.restTranslation = Eigen::Vector3d(250, 0, 0);
  skeleton.addArticulation(hand);
  return skeleton;
}

}  // namespace

TEST(Kinematics, PlanarTwoLinkArmMatchesClosedForm) {
  SkeletonTemplate skeleton = twoLinkArm();
  Pose pose;
  pose.rootPosition = Eigen::Vector3d(10, 20, 30);
  pose.dofValues = {M_PI / 6, M_PI / 4};
  const auto joints = jointPositions(skeleton, pose);
  ASSERT_EQ(joints.size(), 3u);
  const Eigen::Vector3d elbow = pose.rootPosition + 300 * Eigen::Vector3d(std::cos(M_PI / 6),
                                                                         std::sin(M_PI / 6), 0);
  const double total = M_PI / 6 + M_PI / 4;
  const Eigen::Vector3d hand = elbow + 250 * Eigen::Vector3d(std::cos(total), std::sin(total), 0);
  EXPECT_LT((joints[1] - elbow).norm(), 1e-9);
  EXPECT_LT((joints[2] - hand).norm(), 1e-9);
}

TEST(Kinematics, LengthScaleMultipliesBone) {
  SkeletonTemplate skeleton = twoLinkArm();
  skeleton.articulation(2).lengthScale = 1.2;
  Pose pose;
  pose.dofValues = {0, 0};
  const auto joints = jointPositions(skeleton, pose);
  EXPECT_NEAR((joints[2] - joints[1]).norm(), 300.0, 1e-9);
}

TEST(Kinematics, AddArticulationRejectsUnknownParentAndZeroAxis) {
  SkeletonTemplate skeleton = twoLinkArm();
  Articulation orphan;
  orphan.name = "Orphan";
  orphan.parent = 7;
  EXPECT_THROW(skeleton.addArticulation(orphan), InputError);
  Articulation bad;
  bad.name = "Bad";
  bad.parent = 0;
  bad.dofs = {Dof{"flex", Eigen::Vector3d::Zero()}};
  EXPECT_THROW(skeleton.addArticulation(bad), InputError);
  Articulation duplicate;
  duplicate.name = "Elbow";
  duplicate.parent = 0;
  EXPECT_THROW(skeleton.addArticulation(duplicate), InputError);
}
