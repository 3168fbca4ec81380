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
  const std::vector<int> markers(skeleton.articulationCount(), 3);
  // Length coefficients alone, and free offsets shared between mirrored joints.
  for (bool free : {false, true}) {
    const global::OffsetModel model = global::offsetModel(skeleton, true, free, markers);
    std::mt19937 random(5);
    std::vector<double> x(layout.ambientSize);
    layout.encode(skeleton, randomPose(skeleton, random), x.data());
    std::vector<double> theta = model.parametersOf(skeleton);
    for (double& t : theta) t *= 1.05;
    double local[3] = {40, -120, 30};
    global::PoseManifold manifold(layout);
    for (const char* segment : {"LeftHand", "RightFoot", "Head", "Hips", "LeftLeg", "RightArm"}) {
      global::MarkerCost cost(skeleton, layout, model, skeleton.find(segment),
                              Eigen::Vector3d(10, 20, 900), 0.7);
      std::vector<const ceres::Manifold*> manifolds = {&manifold, nullptr, nullptr};
      ceres::NumericDiffOptions options;
      ceres::GradientChecker checker(&cost, &manifolds, options);
      ceres::GradientChecker::ProbeResults results;
      const double* parameters[3] = {x.data(), theta.data(), local};
      EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results))
          << segment << (free ? " (free offsets)" : "") << ": " << results.error_log;
    }
  }
}

TEST(GlobalModel, FreeOffsetsWhereTheDataPlaceTheJointAndLengthsWhereTheyAreAGauge) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  std::vector<int> markers(skeleton.articulationCount(), 3);
  markers[skeleton.find("LeftToeBase")] = 0;
  markers[skeleton.find("RightToeBase")] = 0;
  const std::vector<std::uint8_t> free = global::freeOffsetJoints(skeleton, markers);
  std::vector<std::string> names[4];
  for (int i = 1; i < skeleton.articulationCount(); ++i) {
    names[free[i]].push_back(skeleton.articulation(i).name);
  }
  EXPECT_EQ(names[global::kFreeOffset],
            (std::vector<std::string>{"Spine", "Neck", "LeftShoulder", "LeftArm", "LeftForeArm",
                                      "LeftHand", "RightShoulder", "RightArm", "RightForeArm",
                                      "RightHand", "LeftFoot", "RightFoot"}));
  EXPECT_EQ(names[global::kPlaneOffset], (std::vector<std::string>{"LeftLeg", "RightLeg"}));
  EXPECT_EQ(names[global::kLengthOffset],
            (std::vector<std::string>{"Spine1", "Head", "LeftUpLeg", "LeftToeBase", "RightUpLeg",
                                      "RightToeBase"}));
  // The knee moves in the plane normal to its axis (x in the thigh's frame): y and z only.
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers);
  for (const auto& term : model.terms[skeleton.find("LeftLeg")]) {
    EXPECT_NEAR(term.basis.x(), 0.0, 1e-9);
  }
}

TEST(GlobalModel, OffsetModelReproducesAndAppliesOffsets) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  skeleton.articulation(skeleton.find("LeftArm")).lengthScale = 1.1;
  skeleton.articulation(skeleton.find("RightArm")).lengthScale = 1.1;
  skeleton.articulation(skeleton.find("LeftLeg")).lengthScale = 0.9;
  skeleton.articulation(skeleton.find("RightLeg")).lengthScale = 0.9;
  const std::vector<int> markers(skeleton.articulationCount(), 3);
  const global::OffsetModel model = global::offsetModel(skeleton, true, true, markers);
  std::vector<double> theta = model.parametersOf(skeleton);
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    const Articulation& a = skeleton.articulation(i);
    EXPECT_LT((model.offset(skeleton, i, theta.data()) - a.lengthScale * a.restTranslation).norm(),
              1e-9)
        << a.name;
  }
  // Symmetric free offsets share their parameters, mirrored in x.
  const int left = skeleton.find("LeftArm"), right = skeleton.find("RightArm");
  ASSERT_EQ(model.terms[left].size(), 3u);
  theta[model.terms[left][0].parameter] += 0.1;  // the joint 10 % of the bone further out
  theta[model.terms[left][2].parameter] -= 0.05;
  SkeletonTemplate fitted = skeleton;
  model.apply(theta.data(), &fitted);
  const Eigen::Vector3d l =
      fitted.articulation(left).lengthScale * fitted.articulation(left).restTranslation;
  const Eigen::Vector3d r =
      fitted.articulation(right).lengthScale * fitted.articulation(right).restTranslation;
  const double length = skeleton.articulation(left).restTranslation.norm();
  EXPECT_NEAR(l.x(), 1.1 * 150 + 0.1 * length, 1e-9);
  EXPECT_NEAR(l.z(), 1.1 * -60 - 0.05 * length, 1e-9);
  EXPECT_NEAR(r.x(), -l.x(), 1e-9);
  EXPECT_NEAR(r.y(), l.y(), 1e-9);
  EXPECT_NEAR(r.z(), l.z(), 1e-9);
  // The template's length is kept as the rest length; the coefficient carries the change.
  EXPECT_NEAR(fitted.articulation(left).restTranslation.norm(), length, 1e-9);
}

// The pelvis origin midway between the hip centres is the pelvis frame's gauge: the hips share
// one length coefficient whether or not the bones are symmetric, so that no prior chooses where
// along their axis the origin sits. Not when the template's hips are not mirror images (the
// origin is not midway there), and no other pair without `symmetric`.
TEST(GlobalModel, TheHipsShareOneCoefficientSoThePelvisOriginStaysMidway) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const std::vector<int> markers(skeleton.articulationCount(), 3);
  const int left = skeleton.find("LeftUpLeg"), right = skeleton.find("RightUpLeg");
  for (const bool freeOffsets : {true, false}) {
    const global::OffsetModel model = global::offsetModel(skeleton, false, freeOffsets, markers);
    ASSERT_EQ(model.terms[left].size(), 1u);
    ASSERT_EQ(model.terms[right].size(), 1u);
    EXPECT_EQ(model.terms[left][0].parameter, model.terms[right][0].parameter);
    EXPECT_LT((model.terms[right][0].basis - Eigen::Vector3d(-88, 0, 0)).norm(), 1e-9);
    // One coefficient: the two hips as long as each other, the origin between them.
    std::vector<double> theta = model.parametersOf(skeleton);
    theta[model.terms[left][0].parameter] = 1.07;
    EXPECT_LT((model.offset(skeleton, left, theta.data()) +
               model.offset(skeleton, right, theta.data())).norm(), 1e-9);
    // The knees (a symmetric pair below the root's children) keep their own parameters.
    const int leftKnee = skeleton.find("LeftLeg"), rightKnee = skeleton.find("RightLeg");
    EXPECT_NE(model.terms[leftKnee][0].parameter, model.terms[rightKnee][0].parameter);
  }
  skeleton.articulation(right).restTranslation = Eigen::Vector3d(-80, 0, 0);
  const global::OffsetModel uneven = global::offsetModel(skeleton, false, true, markers);
  EXPECT_NE(uneven.terms[left][0].parameter, uneven.terms[right][0].parameter);
}

TEST(GlobalModel, LandmarkPriorIsZeroWithinItsToleranceAndItsJacobianMatchesNumeric) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  const std::vector<int> markers(skeleton.articulationCount(), 3);
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers);
  std::vector<double> theta = model.parametersOf(skeleton);
  const int knee = skeleton.find("LeftLeg");
  // A lateral epicondyle 50 mm to the side of the knee (at (0, -420, 0) in the thigh's frame).
  global::LandmarkPriorCost cost(model.count, model.terms[knee], Eigen::Vector3d(50, 0, 0), 10.0,
                                 2.0);
  double inside[3] = {56, -426, 3};  // 9 mm from its nominal spot: inside the tolerance
  double residual[3] = {1.0, 1.0, 1.0};
  const double* parameters[2] = {theta.data(), inside};
  ASSERT_TRUE(cost.Evaluate(parameters, residual, nullptr));
  EXPECT_EQ(Eigen::Vector3d(residual[0], residual[1], residual[2]), Eigen::Vector3d::Zero());
  double outside[3] = {50, -440, 0};  // 20 mm beyond the knee: 10 mm past the tolerance
  parameters[1] = outside;
  ASSERT_TRUE(cost.Evaluate(parameters, residual, nullptr));
  // 10 mm past the tolerance, pointing from the tolerance sphere to the landmark.
  EXPECT_NEAR(residual[0], 0.0, 1e-9);
  EXPECT_NEAR(residual[1], -2.0 * 10.0, 1e-9);
  EXPECT_NEAR(residual[2], 0.0, 1e-9);
  // A longer femur moves the knee with its epicondyle: the prior does not scale with the bone.
  std::vector<double> longer = theta;
  longer[model.terms[knee][0].parameter] *= 1.2;
  double moved[3] = {50, -1.2 * 420, 0};
  const double* scaled[2] = {longer.data(), moved};
  ASSERT_TRUE(cost.Evaluate(scaled, residual, nullptr));
  EXPECT_NEAR(Eigen::Vector3d(residual[0], residual[1], residual[2]).norm(), 0.0, 1e-9);
  ceres::NumericDiffOptions options;
  const std::vector<const ceres::Manifold*> manifolds = {nullptr, nullptr};
  ceres::GradientChecker checker(&cost, &manifolds, options);
  ceres::GradientChecker::ProbeResults results;
  // At a landmark off the knee's axis, so that both the part along v and the sideways part
  // (1 - tolerance / |v|) of the Jacobian are checked.
  double sideways[3] = {62, -437, 9};
  parameters[1] = sideways;
  EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
  ASSERT_TRUE(cost.Evaluate(parameters, residual, nullptr));
  const Eigen::Vector3d v(12, -17, 9);  // sideways - (0, -420, 0) - (50, 0, 0)
  EXPECT_NEAR(Eigen::Vector3d(residual[0], residual[1], residual[2]).norm(),
              2.0 * (v.norm() - 10.0), 1e-9);
}

TEST(GlobalModel, TheKneesAxesAreFittedAndNotTheMarkerFreeToes) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  std::vector<int> markers(skeleton.articulationCount(), 3);
  markers[skeleton.find("LeftToeBase")] = 0;
  markers[skeleton.find("RightToeBase")] = 0;
  const global::AxisModel axes = global::axisModel(skeleton, markers, true, false);
  std::vector<std::string> names;
  for (const auto& axis : axes.axes) names.push_back(skeleton.articulation(axis.articulation).name);
  EXPECT_EQ(names, (std::vector<std::string>{"LeftLeg", "RightLeg"}));
  EXPECT_EQ(axes.count, 4);
  // With a fitted axis the knee's offset is free along the thigh and along the axis (held on the
  // plane by HingePlaneCost); across both it is the thigh frame's gauge (parentGaugeAxis).
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers, &axes);
  EXPECT_EQ(model.free[skeleton.find("LeftLeg")], global::kFreeOffset);
  ASSERT_EQ(model.terms[skeleton.find("LeftLeg")].size(), 2u);
  EXPECT_LT((model.terms[skeleton.find("LeftLeg")][0].basis - Eigen::Vector3d(0, -420, 0)).norm(),
            1e-9);
  EXPECT_LT((model.terms[skeleton.find("LeftLeg")][1].basis - Eigen::Vector3d(420, 0, 0)).norm(),
            1e-9);
  // phi tilts the axis: (0.1, 0) turns it by atan(0.1) toward e0, and apply() writes it.
  const double phi[4] = {0.1, 0.0, 0.0, -0.05};
  const Eigen::Vector3d rest = skeleton.articulation(skeleton.find("LeftLeg")).dofs[0].axis;
  const Eigen::Vector3d tilted = axes.axis(0, phi);
  EXPECT_NEAR(std::acos(tilted.dot(rest)), std::atan(0.1), 1e-12);
  EXPECT_NEAR(tilted.norm(), 1.0, 1e-12);
  SkeletonTemplate fitted = skeleton;
  axes.apply(phi, &fitted);
  EXPECT_LT((fitted.articulation(skeleton.find("LeftLeg")).dofs[0].axis - tilted).norm(), 1e-12);
  EXPECT_NEAR(std::acos(fitted.articulation(skeleton.find("RightLeg")).dofs[0].axis.dot(
                  skeleton.articulation(skeleton.find("RightLeg")).dofs[0].axis)),
              std::atan(0.05), 1e-12);
}

TEST(GlobalModel, TwistAxesTiltTowardTheFirstAxisOnlyAndNeedTwoMarkersOnEachSide) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  std::vector<int> markers(skeleton.articulationCount(), 3);
  markers[skeleton.find("LeftToeBase")] = 0;
  markers[skeleton.find("RightToeBase")] = 0;
  markers[skeleton.find("RightLeg")] = 1;  // the right foot's twist needs two on the shank
  const global::AxisModel axes = global::axisModel(skeleton, markers);
  std::vector<std::string> names;
  for (const auto& axis : axes.axes) names.push_back(skeleton.articulation(axis.articulation).name);
  // The knees' hinges (two parameters each), then the forearms' and the left foot's twists (one
  // each); not the hands (no child joint), the clavicles (their second axis is not along the
  // clavicle) or the right foot.
  EXPECT_EQ(names, (std::vector<std::string>{"LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm",
                                             "LeftFoot"}));
  EXPECT_EQ(axes.count, 2 + 2 + 1 + 1 + 1);
  const int forearm = skeleton.find("LeftForeArm");
  const global::AxisModel::Axis& twist = axes.axes[axes.of[forearm]];
  EXPECT_EQ(twist.dof, 1);
  EXPECT_EQ(twist.parameters, 1);
  EXPECT_FALSE(twist.hinge);
  const Articulation& elbow = skeleton.articulation(forearm);
  EXPECT_LT((twist.rest - elbow.dofs[1].axis.normalized()).norm(), 1e-12);
  // e0 is the flexion axis (normal to the twist's here): the carrying angle's direction.
  EXPECT_LT((twist.e0 - elbow.dofs[0].axis.normalized()).norm(), 1e-12);
  std::vector<double> phi(axes.count, 0.0);
  phi[twist.parameter] = std::tan(10.0 * M_PI / 180.0);
  const Eigen::Vector3d tilted = axes.axis(axes.of[forearm], phi.data());
  EXPECT_NEAR(std::acos(tilted.dot(twist.rest)) * 180.0 / M_PI, 10.0, 1e-9);
  EXPECT_NEAR(tilted.dot(twist.e1), 0.0, 1e-12);
  SkeletonTemplate fitted = skeleton;
  axes.apply(phi.data(), &fitted);
  EXPECT_LT((fitted.articulation(forearm).dofs[1].axis - tilted).norm(), 1e-12);
  EXPECT_LT((fitted.articulation(forearm).dofs[0].axis - elbow.dofs[0].axis).norm(), 1e-12);
  // A twist leaves the elbow's offset as it was (length only below the shoulder's ball joint).
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers, &axes);
  const global::OffsetModel without =
      global::offsetModel(skeleton, false, true, markers, nullptr);
  EXPECT_EQ(model.free[forearm], without.free[forearm]);
  EXPECT_EQ(model.terms[forearm].size(), without.terms[forearm].size());
  // Without the flag, no twist.
  EXPECT_EQ(global::axisModel(skeleton, markers, true, false).axes.size(), 2u);
  EXPECT_EQ(global::axisModel(skeleton, markers, false, true).axes.size(), 3u);
}

TEST(GlobalModel, MarkerCostWithFittedAxesAndHingePlaneCostJacobiansMatchNumeric) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const global::PoseLayout layout(skeleton);
  std::vector<int> markers(skeleton.articulationCount(), 3);
  const global::AxisModel axes = global::axisModel(skeleton, markers);
  ASSERT_GT(axes.count, 0);
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers, &axes);
  std::mt19937 random(11);
  std::vector<double> x(layout.ambientSize);
  layout.encode(skeleton, randomPose(skeleton, random), x.data());
  std::vector<double> theta = model.parametersOf(skeleton);
  for (double& t : theta) t *= 1.03;
  std::vector<double> phi(axes.count);
  std::uniform_real_distribution<double> tilt(-0.1, 0.1);
  for (double& p : phi) p = tilt(random);
  double local[3] = {-30, -150, 45};
  global::PoseManifold manifold(layout);
  // Points below a knee (the shank, the foot), below a twist (the forearm, the hand, the toes),
  // and one above them all, which the axes do not move.
  ASSERT_GE(axes.of[skeleton.find("LeftForeArm")], 0);
  ASSERT_GE(axes.of[skeleton.find("LeftFoot")], 0);
  for (const char* segment : {"LeftLeg", "LeftFoot", "RightFoot", "LeftForeArm", "LeftHand",
                              "RightToeBase", "LeftUpLeg"}) {
    global::MarkerCost cost(skeleton, layout, model, skeleton.find(segment),
                            Eigen::Vector3d(10, 20, 900), 0.7, &axes);
    ASSERT_EQ(cost.parameter_block_sizes().size(), 4u);
    std::vector<const ceres::Manifold*> manifolds = {&manifold, nullptr, nullptr, nullptr};
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&cost, &manifolds, options);
    ceres::GradientChecker::ProbeResults results;
    const double* parameters[4] = {x.data(), theta.data(), local, phi.data()};
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << segment << ": " << results.error_log;
  }
  for (int i = 0; i < static_cast<int>(axes.axes.size()); ++i) {
    if (!axes.axes[i].hinge) continue;
    global::HingePlaneCost cost(skeleton, model, axes, i, 3.0);
    const std::vector<const ceres::Manifold*> manifolds = {nullptr, nullptr};
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&cost, &manifolds, options);
    ceres::GradientChecker::ProbeResults results;
    const double* parameters[2] = {theta.data(), phi.data()};
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
  }
  // The template's knee lies on the plane through the hip normal to its axis: zero residual.
  const std::vector<double> rest = model.parametersOf(skeleton);
  const std::vector<double> zero(axes.count, 0.0);
  global::HingePlaneCost cost(skeleton, model, axes, 0, 3.0);
  const double* parameters[2] = {rest.data(), zero.data()};
  double residual = 1.0;
  ASSERT_TRUE(cost.Evaluate(parameters, &residual, nullptr));
  EXPECT_NEAR(residual, 0.0, 1e-9);
  // The knee's place along its axis is a gauge: moved 8 mm along it with the ankle moved back,
  // the leg is the same. Midway (the default) the residual is lambda times twice the move (the
  // hip 8 mm to one side, the ankle 8 mm to the other), nearest the hip lambda times the move.
  const int knee = axes.axes[0].articulation;
  const int ankle = global::hingeChild(skeleton, model, knee);
  ASSERT_GE(ankle, 0);
  EXPECT_EQ(skeleton.articulation(ankle).name, skeleton.articulation(knee).name == "LeftLeg"
                                                   ? "LeftFoot"
                                                   : "RightFoot");
  SkeletonTemplate moved = skeleton;
  Articulation& k = moved.articulation(knee);
  Articulation& a = moved.articulation(ankle);
  const Eigen::Vector3d along = k.restRotation * k.dofs[0].axis.normalized();  // thigh frame
  k.restTranslation += 8.0 * along / k.lengthScale;
  a.restTranslation -= 8.0 * k.dofs[0].axis.normalized() / a.lengthScale;   // shank frame
  const std::vector<double> shifted = model.parametersOf(moved);
  const double* movedParameters[2] = {shifted.data(), zero.data()};
  ASSERT_TRUE(cost.Evaluate(movedParameters, &residual, nullptr));
  EXPECT_NEAR(residual, 3.0 * 16.0, 1e-6);
  global::HingePlaneCost nearest(skeleton, model, axes, 0, 3.0, false);
  ASSERT_TRUE(nearest.Evaluate(movedParameters, &residual, nullptr));
  EXPECT_NEAR(residual, 3.0 * 8.0, 1e-6);
}

TEST(GlobalModel, TurnsOfAParentFrameItsJointsTakeAreGaugesTheOffsetsLeaveOut) {
  // A turn of the thigh's frame about the knee's axis is taken by the hip (a ball joint) and the
  // knee's flexion; of the shank's about the ankle's dorsiflexion axis by the knee's flexion
  // (the same axis) and the ankle's dorsiflexion; of the upper arm's about the elbow's flexion
  // axis by the shoulder and the elbow. Not so for the wrist (the forearm's last DOF, its twist,
  // is about another axis), the toes (the ankle ends with its inversion), a ball joint or a joint
  // whose parent segment has other bones (the sternoclavicular joints on the thorax).
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  auto gauge = [&](const char* name) { return global::parentGaugeAxis(skeleton, skeleton.find(name)); };
  for (const auto& [name, axis] :
       std::vector<std::pair<const char*, Eigen::Vector3d>>{{"LeftLeg", {1, 0, 0}},
                                                            {"RightLeg", {1, 0, 0}},
                                                            {"LeftFoot", {-1, 0, 0}},
                                                            {"RightFoot", {-1, 0, 0}},
                                                            {"LeftForeArm", {0, -1, 0}},
                                                            {"RightForeArm", {0, 1, 0}}}) {
    const std::optional<Eigen::Vector3d> found = gauge(name);
    ASSERT_TRUE(found.has_value()) << name;
    EXPECT_LT((*found - axis).norm(), 1e-12) << name;
  }
  for (const char* name : {"Hips", "Spine", "Neck", "LeftShoulder", "LeftArm", "LeftHand",
                           "RightHand", "LeftUpLeg", "LeftToeBase", "RightToeBase"}) {
    EXPECT_FALSE(gauge(name).has_value()) << name;
  }
  // The free offsets keep the rest direction and the axis, not the direction across both: the
  // ankle below the knee (0, -410, 0) with dorsiflexion about -x, the elbow (290, 0, 0) about -y.
  std::vector<int> markers(skeleton.articulationCount(), 3);
  const global::OffsetModel model = global::offsetModel(skeleton, false, true, markers);
  const auto& ankle = model.terms[skeleton.find("LeftFoot")];
  ASSERT_EQ(ankle.size(), 2u);
  EXPECT_LT((ankle[0].basis - Eigen::Vector3d(0, -410, 0)).norm(), 1e-9);
  EXPECT_LT((ankle[1].basis - Eigen::Vector3d(-410, 0, 0)).norm(), 1e-9);
  const auto& elbow = model.terms[skeleton.find("LeftForeArm")];
  ASSERT_EQ(elbow.size(), 2u);
  EXPECT_LT((elbow[0].basis - Eigen::Vector3d(290, 0, 0)).norm(), 1e-9);
  EXPECT_LT((elbow[1].basis - Eigen::Vector3d(0, -290, 0)).norm(), 1e-9);
  EXPECT_EQ(model.terms[skeleton.find("LeftHand")].size(), 3u);  // the wrist: free in 3-D
  // A knee without a fitted axis: in its plane, on the rest direction's line, its length only.
  EXPECT_EQ(model.free[skeleton.find("LeftLeg")], global::kPlaneOffset);
  EXPECT_EQ(model.terms[skeleton.find("LeftLeg")].size(), 1u);
  // A hinge about its own bone (a twist joint): a turn about the bone moves no offset, so there
  // is no gauge to leave out and the hinge keeps its plane.
  SkeletonTemplate twist = skeleton;
  twist.articulation(twist.find("LeftLeg")).dofs[0].axis = Eigen::Vector3d(0, -1, 0);
  EXPECT_FALSE(global::parentGaugeAxis(twist, twist.find("LeftLeg")).has_value());
  EXPECT_EQ(global::offsetModel(twist, false, true, markers).terms[twist.find("LeftLeg")].size(),
            2u);
}
