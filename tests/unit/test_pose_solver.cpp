// Per-frame pose fitting with analytic Jacobians (PoseSolver) and rotation decomposition.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/PoseSolver.h"

using namespace skelfit;

namespace {

// Pelvis-like root, a ball joint (3 orthogonal DOFs), a hinge and a 2-DOF joint.
SkeletonTemplate leg() {
  SkeletonTemplate skeleton;
  Articulation root;
  root.name = "Root";
  skeleton.addArticulation(root);
  Articulation hip;
  hip.name = "Hip";
  hip.parent = 0;
  hip.restTranslation = {90, 0, 0};
  hip.dofs = {Dof{"flex", {-1, 0, 0}}, Dof{"abduct", {0, 0, 1}}, Dof{"twist", {0, -1, 0}}};
  skeleton.addArticulation(hip);
  Articulation knee;
  knee.name = "Knee";
  knee.parent = 1;
  knee.restTranslation = {0, -420, 0};
  knee.dofs = {Dof{"flex", {1, 0, 0}, -0.1, 2.6}};
  skeleton.addArticulation(knee);
  Articulation ankle;
  ankle.name = "Ankle";
  ankle.parent = 2;
  ankle.restTranslation = {0, -410, 0};
  ankle.dofs = {Dof{"dorsiflex", {-1, 0, 0}, -0.9, 0.6}, Dof{"invert", {0, 0, 1}, -0.5, 0.5}};
  skeleton.addArticulation(ankle);
  return skeleton;
}

std::vector<PointTarget> markers() {
  return {{0, {120, 80, 60}, 1}, {0, {-120, 80, 60}, 1}, {0, {40, 90, -110}, 1},
          {1, {60, -200, 30}, 1}, {1, {50, -400, 0}, 1}, {1, {-30, -150, 50}, 1},
          {2, {30, -200, 40}, 1}, {2, {40, -400, -5}, 1}, {2, {-30, -100, 30}, 1},
          {3, {0, -40, -60}, 1}, {3, {40, -50, 110}, 1}, {3, {-20, -50, 120}, 1}};
}

// The pose the sliding-marker tests observe.
Pose slidingTruth() {
  Pose truth;
  truth.rootPosition = {100, 200, 900};
  truth.rootOrientation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY());
  truth.dofValues = {0.5, 0.2, -0.3, 0.9, 0.2, -0.1};
  return truth;
}

// Makes a fixed target slide on the circle around `axis` (through its segment's origin) that
// passes through its position, its mean placement there.
void slideAround(const Eigen::Vector3d& axis, PointTarget* target) {
  const Eigen::Vector3d centre = axis * axis.dot(target->local);
  const Eigen::Vector3d radial = target->local - centre;
  target->model = TargetModel::kCircle;
  target->axis = axis;
  target->local = centre;
  target->radius = radial.norm();
  target->reference = radial.normalized();
}

}  // namespace

TEST(DecomposeRotation, RecoversAnglesForOrthogonalAndMirroredAxes) {
  std::mt19937 random(3);
  std::uniform_real_distribution<double> angle(-1.2, 1.2);
  const Eigen::Vector3d axesSets[2][3] = {
      {{1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
      {{0, -1, 0}, {0, 0, 1}, {1, 0, 0}}};
  for (const auto& axes : axesSets) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d q(angle(random), angle(random), angle(random));
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(q[0], axes[0]) *
                                 Eigen::AngleAxisd(q[1], axes[1]) * Eigen::AngleAxisd(q[2], axes[2]))
                                    .toRotationMatrix();
      const Eigen::Vector3d got = decomposeRotation(r, axes[0], axes[1], axes[2], &q);
      EXPECT_LT((got - q).norm(), 1e-9);
    }
  }
}

TEST(DecomposeRotation, NonOrthogonalAxesStillReproduceTheRotation) {
  const Eigen::Vector3d a0 = Eigen::Vector3d(1, 0.3, 0).normalized();
  const Eigen::Vector3d a1 = Eigen::Vector3d(0, 1, 0.2).normalized();
  const Eigen::Vector3d a2 = Eigen::Vector3d(0.1, 0, 1).normalized();
  const Eigen::Vector3d q(0.4, -0.3, 0.7);
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(q[0], a0) * Eigen::AngleAxisd(q[1], a1) * Eigen::AngleAxisd(q[2], a2))
          .toRotationMatrix();
  const Eigen::Vector3d start = Eigen::Vector3d::Zero();
  const Eigen::Vector3d got = decomposeRotation(r, a0, a1, a2, &start);
  const Eigen::Matrix3d back =
      (Eigen::AngleAxisd(got[0], a0) * Eigen::AngleAxisd(got[1], a1) * Eigen::AngleAxisd(got[2], a2))
          .toRotationMatrix();
  EXPECT_LT((back - r).norm(), 1e-9);
}

TEST(PoseSolver, RecoversAPoseFromAPerturbedStart) {
  const SkeletonTemplate skeleton = leg();
  PoseSolverSettings settings;
  settings.restWeight = 0.0;
  settings.huberMm = 0.0;
  PoseSolver solver(skeleton, markers(), settings);

  Pose truth;
  truth.rootPosition = {100, 200, 900};
  truth.rootOrientation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized());
  // Hip abducted near 90 degrees: an Euler singularity for a naive parameterisation.
  truth.dofValues = {0.6, 1.5, -0.4, 1.2, 0.3, -0.2};
  std::vector<Eigen::Vector3d> observed;
  solver.predict(truth, &observed);
  std::vector<std::uint8_t> seen(observed.size(), 1);

  Pose start;
  start.rootPosition = truth.rootPosition + Eigen::Vector3d(30, -20, 15);
  start.rootOrientation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY());
  start.dofValues = {0.3, 1.2, 0.0, 0.9, 0.1, 0.0};
  const PoseFitReport report = solver.solve(observed.data(), seen.data(), &start);
  EXPECT_LT(report.rmsMm, 1e-6);
  const auto joints = jointPositions(skeleton, start);
  const auto trueJoints = jointPositions(skeleton, truth);
  for (size_t i = 0; i < joints.size(); ++i) EXPECT_LT((joints[i] - trueJoints[i]).norm(), 1e-6);
}

TEST(PoseSolver, RobustLossIgnoresASwappedMarker) {
  const SkeletonTemplate skeleton = leg();
  PoseSolverSettings settings;
  settings.huberMm = 5.0;
  settings.restWeight = 0.0;
  PoseSolver solver(skeleton, markers(), settings);
  Pose truth;
  truth.rootPosition = {0, 0, 900};
  truth.dofValues = {0.2, 0.1, 0.0, 0.5, 0.1, 0.0};
  std::vector<Eigen::Vector3d> observed;
  solver.predict(truth, &observed);
  observed[7] += Eigen::Vector3d(150, 0, 0);  // a ghost marker 15 cm off
  std::vector<std::uint8_t> seen(observed.size(), 1);
  Pose pose = truth;
  pose.dofValues = {0.0, 0.0, 0.0, 0.3, 0.0, 0.0};
  solver.solve(observed.data(), seen.data(), &pose);
  const auto joints = jointPositions(skeleton, pose);
  const auto trueJoints = jointPositions(skeleton, truth);
  // The plain least-squares fit moves the ankle by centimetres; the robust one stays close.
  EXPECT_LT((joints[3] - trueJoints[3]).norm(), 6.0);
}

TEST(PoseSolver, MissingMarkersAndLimitsAreHonoured) {
  const SkeletonTemplate skeleton = leg();
  PoseSolver solver(skeleton, markers());
  Pose truth;
  truth.rootPosition = {0, 0, 900};
  truth.dofValues = {0.2, 0.1, 0.0, 0.5, 0.1, 0.0};
  std::vector<Eigen::Vector3d> observed;
  solver.predict(truth, &observed);
  std::vector<std::uint8_t> seen(observed.size(), 1);
  seen[9] = seen[10] = seen[11] = 0;  // the foot is not seen
  observed[9] = observed[10] = observed[11] = Eigen::Vector3d::Constant(NAN);
  Pose pose;
  pose.rootPosition = {0, 0, 880};
  pose.dofValues = {0.0, 0.0, 0.0, 3.0, 0.0, 0.0};  // knee beyond its limit
  const PoseFitReport report = solver.solve(observed.data(), seen.data(), &pose);
  EXPECT_EQ(report.seenTargets, 9);
  EXPECT_TRUE(std::isfinite(pose.dofValues[4]));
  EXPECT_LE(pose.dofValues[3], 2.6 + 1e-12);
  EXPECT_NEAR(pose.dofValues[3], 0.5, 1e-3);
}

TEST(DecomposeRotation, GimbalLockKeepsTheFirstAngleNearTheHint) {
  const Eigen::Vector3d a0(0, -1, 0), a1(0, 0, 1), a2(1, 0, 0);
  const Eigen::Vector3d q(0.4, M_PI / 2, -0.3);
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(q[0], a0) * Eigen::AngleAxisd(q[1], a1) * Eigen::AngleAxisd(q[2], a2))
          .toRotationMatrix();
  const Eigen::Vector3d hint(0.35, 1.5, -0.2);
  const Eigen::Vector3d got = decomposeRotation(r, a0, a1, a2, &hint);
  EXPECT_NEAR(got[0], 0.35, 1e-9);
  const Eigen::Matrix3d back =
      (Eigen::AngleAxisd(got[0], a0) * Eigen::AngleAxisd(got[1], a1) * Eigen::AngleAxisd(got[2], a2))
          .toRotationMatrix();
  EXPECT_LT((back - r).norm(), 1e-9);
}

TEST(PointTarget, NearestPointOnCircleAndSphere) {
  PointTarget circle;
  circle.model = TargetModel::kCircle;
  circle.local = {0, -200, 0};
  circle.axis = {0, -1, 0};
  circle.radius = 50;
  circle.reference = {1, 0, 0};
  // The observation's component along the axis is dropped, its radial direction kept.
  EXPECT_LT((circle.nearestPoint({0, -260, 80}) - Eigen::Vector3d(0, -200, 50)).norm(), 1e-12);
  EXPECT_LT((circle.nearestPoint({-30, -100, 0}) - Eigen::Vector3d(-50, -200, 0)).norm(), 1e-12);
  // On the axis every point is as near: the mean placement is kept.
  EXPECT_LT((circle.nearestPoint({0, -300, 0}) - Eigen::Vector3d(50, -200, 0)).norm(), 1e-12);
  EXPECT_LT((circle.restPoint() - Eigen::Vector3d(50, -200, 0)).norm(), 1e-12);
  PointTarget sphere;
  sphere.model = TargetModel::kSphere;
  sphere.radius = 40;
  EXPECT_LT((sphere.nearestPoint({0, 0, -10}) - Eigen::Vector3d(0, 0, -40)).norm(), 1e-12);
  PointTarget fixed;
  fixed.local = {1, 2, 3};
  EXPECT_EQ(fixed.nearestPoint({9, 9, 9}), fixed.local);
}

TEST(PointTarget, AnAttachmentsCircleBecomesACircleTargetAndBack) {
  MarkerAttachment attachment{"LTHI", Eigen::Vector3d(52, -187.5, 39), 0.75, true};
  const PointTarget fixed = attachmentTarget(2, attachment);
  EXPECT_EQ(fixed.model, TargetModel::kFixed);
  EXPECT_EQ(fixed.segment, 2);
  EXPECT_EQ(fixed.local, Eigen::Vector3d(52, -187.5, 39));
  EXPECT_EQ(fixed.weight, 0.75);
  EXPECT_FALSE(slidingCircle(fixed).has_value());

  attachment.circle = SlidingCircle{Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, -187.5, 0),
                                    65.0, Eigen::Vector3d(0.8, 0, 0.6)};
  const PointTarget circle = attachmentTarget(2, attachment);
  EXPECT_EQ(circle.model, TargetModel::kCircle);
  EXPECT_EQ(circle.segment, 2);
  EXPECT_EQ(circle.weight, 0.75);
  EXPECT_EQ(circle.local, Eigen::Vector3d(0, -187.5, 0));
  EXPECT_EQ(circle.axis, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(circle.radius, 65.0);
  EXPECT_EQ(circle.reference, Eigen::Vector3d(0.8, 0, 0.6));
  EXPECT_EQ(circle.restPoint(), attachment.circle->restPoint());
  // Observed a quarter turn away, the marker is on its circle there, not at its placement.
  EXPECT_LT((circle.nearestPoint({-60, -150, 80}) - Eigen::Vector3d(-39, -187.5, 52)).norm(),
            1e-12);
  const std::optional<SlidingCircle> back = slidingCircle(circle);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->axis, attachment.circle->axis);
  EXPECT_EQ(back->centre, attachment.circle->centre);
  EXPECT_EQ(back->radius, attachment.circle->radius);
  EXPECT_EQ(back->reference, attachment.circle->reference);
}

TEST(PoseSolver, ASlidingMarkerOnItsCircleDoesNotBiasThePose) {
  // The thigh marker at (60, -200, 30) slides around the thigh's axis (skin over a twisting
  // bone): observed 0.6 rad away from its mean placement.
  const SkeletonTemplate skeleton = leg();
  std::vector<PointTarget> targets = markers();
  PointTarget& sliding = targets[3];
  const Eigen::Vector3d axis(0, -1, 0);
  slideAround(axis, &sliding);  // centre (0, -200, 0), radial (60, 0, 30)
  PoseSolverSettings settings;
  settings.restWeight = 0.0;
  settings.huberMm = 0.0;

  const Pose truth = slidingTruth();
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(skeleton, truth, &world);
  std::vector<Eigen::Vector3d> observed(targets.size());
  for (size_t k = 0; k < targets.size(); ++k) {
    observed[k] = world[targets[k].segment] * targets[k].local;
  }
  const Eigen::Vector3d slid =
      sliding.local + Eigen::AngleAxisd(0.6, axis) * (sliding.radius * sliding.reference);
  observed[3] = world[1] * slid;
  const std::vector<std::uint8_t> seen(targets.size(), 1);

  auto hipError = [&](const std::vector<PointTarget>& model, double* rms) {
    const PoseSolver solver(skeleton, model, settings);
    Pose pose = truth;
    pose.dofValues = {0.3, 0.0, 0.0, 0.7, 0.0, 0.0};
    *rms = solver.solve(observed.data(), seen.data(), &pose).rmsMm;
    return (jointPositions(skeleton, pose)[3] - jointPositions(skeleton, truth)[3]).norm();
  };
  double rmsSliding = 0.0, rmsFixed = 0.0;
  const double errorSliding = hipError(targets, &rmsSliding);
  std::vector<PointTarget> fixed = markers();
  const double errorFixed = hipError(fixed, &rmsFixed);
  EXPECT_LT(rmsSliding, 1e-5);
  EXPECT_LT(errorSliding, 1e-4);
  // Held fixed, the same marker pulls the leg by millimetres.
  EXPECT_GT(rmsFixed, 5.0);
  EXPECT_GT(errorFixed, 1.0);
}

TEST(PoseSolver, SlidingMarkersConvergeAboutAsFastAsFixedOnes) {
  // Every marker of the thigh and shank slides on a circle around its bone and is observed
  // 0.3 rad from its mean placement; from a start 0.2 rad off in every DOF the circles converge
  // about as fast as the same skeleton with fixed markers on unslid observations (measured: 7
  // iterations against 6; without the circle's tangent taken out of the Jacobian, the limit of
  // 10 and not converged).
  const SkeletonTemplate skeleton = leg();
  const std::vector<PointTarget> fixed = markers();
  std::vector<PointTarget> sliding = fixed;
  for (PointTarget& target : sliding) {
    if (target.segment == 1 || target.segment == 2) slideAround({0, -1, 0}, &target);
  }
  PoseSolverSettings settings;
  settings.huberMm = 0.0;
  settings.restWeight = 0.0;
  settings.maxIterations = 10;
  const Pose truth = slidingTruth();
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(skeleton, truth, &world);
  std::vector<Eigen::Vector3d> unslid(fixed.size()), slid(fixed.size());
  for (size_t k = 0; k < fixed.size(); ++k) {
    unslid[k] = world[fixed[k].segment] * fixed[k].local;
    slid[k] =
        sliding[k].model == TargetModel::kCircle
            ? world[sliding[k].segment] *
                  Eigen::Vector3d(sliding[k].local + Eigen::AngleAxisd(0.3, sliding[k].axis) *
                                                         (sliding[k].radius * sliding[k].reference))
            : unslid[k];
  }
  const std::vector<std::uint8_t> seen(fixed.size(), 1);
  auto solveFrom = [&](const std::vector<PointTarget>& targets,
                       const std::vector<Eigen::Vector3d>& observed, Pose* pose) {
    const PoseSolver solver(skeleton, targets, settings);
    *pose = truth;
    for (double& q : pose->dofValues) q += 0.2;
    return solver.solve(observed.data(), seen.data(), pose);
  };
  Pose onCircles, heldFixed;
  const PoseFitReport circles = solveFrom(sliding, slid, &onCircles);
  const PoseFitReport points = solveFrom(fixed, unslid, &heldFixed);
  std::printf("iterations: %d on circles, %d fixed\n", circles.iterations, points.iterations);
  EXPECT_TRUE(points.converged);
  EXPECT_TRUE(circles.converged);
  EXPECT_LT(circles.rmsMm, 1e-3);
  EXPECT_LE(circles.iterations, points.iterations + 1)
      << circles.iterations << " against " << points.iterations;
  EXPECT_LT((jointPositions(skeleton, onCircles)[3] - jointPositions(skeleton, truth)[3]).norm(),
            1e-2);
}
