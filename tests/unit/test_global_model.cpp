// Analytic Jacobians of the global stage's cost functions, checked with ceres::GradientChecker
// (through the pose manifold), and the manifold's Plus/Minus consistency.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <random>

#include "../../src/solver/src/GlobalModel.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/GlobalStage.h"

using namespace skelfit;

namespace {

Pose randomPose(const SkeletonTemplate& skeleton, std::mt19937& random) {
  std::uniform_real_distribution<double> angle(-0.8, 0.8);
  Pose pose;
  pose.rootPosition = Eigen::Vector3d(100, -50, 950);
  pose.rootOrientation = Eigen::AngleAxisd(angle(random), Eigen::Vector3d(0.3, 1, 0.2).normalized());
  pose.dofValues.resize(skeleton.dofCount());
  for (double& q : pose.dofValues) q = angle(random);
  return pose;
}

}  // namespace

TEST(GlobalModel, MarkerCostJacobianMatchesNumericThroughTheManifold) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const global::PoseLayout layout(skeleton);
  int groupCount = 0;
  const std::vector<int> group = boneGroups(skeleton, true, &groupCount);
  std::mt19937 random(5);
  std::vector<double> x(layout.ambientSize);
  layout.encode(skeleton, randomPose(skeleton, random), x.data());
  std::vector<double> scales(groupCount, 1.05);
  double local[3] = {40, -120, 30};
  global::PoseManifold manifold(layout);
  for (const char* segment : {"LeftHand", "RightFoot", "Head", "Hips", "LeftLeg"}) {
    global::MarkerCost cost(skeleton, layout, group, groupCount, skeleton.find(segment),
                            Eigen::Vector3d(10, 20, 900), 0.7);
    std::vector<const ceres::Manifold*> manifolds = {&manifold, nullptr, nullptr};
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&cost, &manifolds, options);
    ceres::GradientChecker::ProbeResults results;
    const double* parameters[3] = {x.data(), scales.data(), local};
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << segment << ": " << results.error_log;
  }
}

TEST(GlobalModel, FramePriorJacobianMatchesNumeric) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const global::PoseLayout layout(skeleton);
  std::mt19937 random(7);
  Pose pose = randomPose(skeleton, random);
  // Push some angles beyond their limits so the limit rows are exercised.
  pose.dofValues[skeleton.dofOffset(skeleton.find("LeftLeg"))] = -0.5;
  // The limit rows have kinks at the limits: keep every angle clear of them for the numeric diff.
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    const auto& dofs = skeleton.articulation(i).dofs;
    for (size_t k = 0; k < dofs.size(); ++k) {
      double& q = pose.dofValues[skeleton.dofOffset(i) + k];
      for (double limit : {dofs[k].lowerLimit, dofs[k].upperLimit}) {
        if (std::abs(q - limit) < 0.1) q = limit + (q > limit ? 0.15 : -0.15);
      }
    }
  }
  std::vector<double> x(layout.ambientSize);
  layout.encode(skeleton, pose, x.data());
  global::PoseManifold manifold(layout);
  global::FramePriorCost cost(skeleton, layout, 1.5, true, 50.0);
  std::vector<const ceres::Manifold*> manifolds = {&manifold};
  ceres::NumericDiffOptions options;
  ceres::GradientChecker checker(&cost, &manifolds, options);
  ceres::GradientChecker::ProbeResults results;
  const double* parameters[1] = {x.data()};
  EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
}

TEST(GlobalModel, ManifoldMinusInvertsPlusAndEncodingRoundTrips) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const global::PoseLayout layout(skeleton);
  global::PoseManifold manifold(layout);
  std::mt19937 random(11);
  const Pose pose = randomPose(skeleton, random);
  std::vector<double> x(layout.ambientSize), y(layout.ambientSize);
  layout.encode(skeleton, pose, x.data());
  std::vector<double> delta(layout.tangentSize), back(layout.tangentSize);
  std::uniform_real_distribution<double> small(-0.3, 0.3);
  for (double& d : delta) d = small(random);
  manifold.Plus(x.data(), delta.data(), y.data());
  manifold.Minus(y.data(), x.data(), back.data());
  for (int i = 0; i < layout.tangentSize; ++i) EXPECT_NEAR(back[i], delta[i], 1e-9) << i;

  Pose decoded;
  layout.decode(skeleton, x.data(), &pose, &decoded);
  const auto a = jointPositions(skeleton, pose);
  const auto b = jointPositions(skeleton, decoded);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT((a[i] - b[i]).norm(), 1e-9);
}
