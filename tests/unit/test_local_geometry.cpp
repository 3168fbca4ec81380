// Building blocks of the local technique on small hand-built cases: sphere and circle fits,
// density weights, Bron-Kerbosch, the threshold search, segment referentials, the three-axis
// decomposition, the Ceres functors (gradient checks) and the settings' JSON.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/CostFunctors.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/Partition.h"
#include "skelfit/solver/Referential.h"
#include "skelfit/solver/PoseSolver.h"
#include "skelfit/solver/SkeletonAdjustment.h"
#include "skelfit/solver/SphereFit.h"

using namespace skelfit;

namespace {

// Points on a spherical cap around centre (half-angle in degrees), with Gaussian noise.
std::vector<Eigen::Vector3d> spherePoints(const Eigen::Vector3d& centre, double radius,
                                          double halfAngle, double noise, unsigned seed,
                                          int count = 400) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, noise);
  std::vector<Eigen::Vector3d> points;
  const double cosMax = std::cos(halfAngle * M_PI / 180.0);
  for (int i = 0; i < count; ++i) {
    const double z = cosMax + (1.0 - cosMax) * uniform(random);
    const double phi = 2.0 * M_PI * uniform(random);
    const double s = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d d(s * std::cos(phi), s * std::sin(phi), z);
    points.push_back(centre + radius * d +
                     Eigen::Vector3d(gauss(random), gauss(random), gauss(random)));
  }
  return points;
}

}  // namespace

TEST(SphereFit, RecoversCentreAndRadiusOfANoisyCap) {
  const Eigen::Vector3d centre(10, -20, 30);
  const auto points = spherePoints(centre, 200.0, 60.0, 0.3, 1);
  const std::vector<double> ones(points.size(), 1.0);
  const RotationFit fit = fitSphere(points, ones);
  ASSERT_TRUE(fit.valid);
  EXPECT_FALSE(fit.circle);
  EXPECT_LT((fit.centre - centre).norm(), 1.0);
  EXPECT_NEAR(fit.radius, 200.0, 1.0);
  EXPECT_NEAR(fit.rmsResidual, 0.3 * std::sqrt(1.0), 0.15);
  EXPECT_NEAR(fit.arcDegrees, 120.0, 5.0);
  // eq. 11: x = eps / (1 - cos(alpha / 2)) >= eps / 2.
  EXPECT_NEAR(fit.precision, fit.maxDeviation / (1.0 - std::cos(fit.arcDegrees * M_PI / 360.0)),
              1e-9);
  EXPECT_GT(fit.information.trace(), 0.0);
}

TEST(SphereFit, GeometricFitImprovesOnTheAlgebraicStart) {
  // Anisotropic noise biases the algebraic fit; the geometric one (eq. 5-7) does better.
  const Eigen::Vector3d centre(0, 0, 0);
  auto points = spherePoints(centre, 100.0, 40.0, 0.0, 2);
  std::mt19937 random(3);
  std::normal_distribution<double> gauss(0.0, 2.0);
  for (auto& p : points) p += gauss(random) * p.normalized();
  const std::vector<double> ones(points.size(), 1.0);
  const RotationFit algebraic = algebraicSphere(points, ones);
  const RotationFit geometric = fitSphere(points, ones);
  ASSERT_TRUE(algebraic.valid && geometric.valid);
  auto cost = [&](const RotationFit& f) {
    double sum = 0.0;
    for (const auto& p : points) sum += std::pow((p - f.centre).norm() - f.radius, 2);
    return sum;
  };
  EXPECT_LE(cost(geometric), cost(algebraic) + 1e-9);
}

TEST(SphereFit, CircleOfAHingeGivesAxisAndCentre) {
  // A marker 150 mm from a hinge axis along (0, 0, 1) through (5, 5, 5), over 100 degrees.
  const Eigen::Vector3d centre(5, 5, 5);
  std::vector<Eigen::Vector3d> points;
  std::mt19937 random(4);
  std::normal_distribution<double> gauss(0.0, 0.2);
  for (int i = 0; i < 300; ++i) {
    const double a = (i / 299.0) * 100.0 * M_PI / 180.0;
    points.push_back(centre + Eigen::Vector3d(150 * std::cos(a), 150 * std::sin(a), 40) +
                     Eigen::Vector3d(gauss(random), gauss(random), gauss(random)));
  }
  const std::vector<double> ones(points.size(), 1.0);
  EXPECT_LT(fitPlane(points, ones).planarity, 0.05);
  const RotationFit fit = fitCircle(points, ones);
  ASSERT_TRUE(fit.valid);
  EXPECT_TRUE(fit.circle);
  EXPECT_GT(std::abs(fit.axis.z()), 0.999);
  const Eigen::Vector3d onAxis = centre + Eigen::Vector3d(0, 0, 40);
  EXPECT_LT((fit.centre - onAxis).norm(), 1.0);
  EXPECT_NEAR(fit.radius, 150.0, 0.5);
  EXPECT_NEAR(fit.arcDegrees, 100.0, 2.0);
  // Nothing is known along the axis.
  EXPECT_LT(std::abs(fit.axis.dot(fit.information * fit.axis)), 1e-6 * fit.information.trace());
}

TEST(SphereFit, DensityWeightsFavourSparseRegions) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 90; ++i) points.emplace_back(0.01 * i, 0, 0);         // dense near 0
  for (int i = 0; i < 10; ++i) points.emplace_back(10.0 - 0.01 * i, 1, 1);  // sparse far corner
  const auto weights = densityWeights(points, 5);
  double mean = 0.0;
  for (double w : weights) mean += w;
  EXPECT_NEAR(mean / weights.size(), 1.0, 1e-9);
  EXPECT_GT(weights.back(), 3.0 * weights.front());
}

TEST(Partition, BronKerboschFindsTheMaximalCliquesOfAKnownGraph) {
  // Two triangles sharing vertex 2, an edge 5-6 and an isolated vertex 7.
  AdjacencyGraph graph(8, VertexSet(8));
  auto edge = [&](int a, int b) {
    graph[a].set(b);
    graph[b].set(a);
  };
  edge(0, 1), edge(1, 2), edge(0, 2), edge(2, 3), edge(3, 4), edge(2, 4), edge(5, 6);
  const auto cliques = maximalCliques(graph);
  const std::vector<std::vector<int>> expected = {{0, 1, 2}, {2, 3, 4}, {5, 6}, {7}};
  EXPECT_EQ(cliques, expected);
}

TEST(Partition, BronKerboschOnACompleteGraphOfSeventyVertices) {
  const int n = 70;  // more than one 64-bit word
  AdjacencyGraph graph(n, VertexSet(n));
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a != b) graph[a].set(b);
    }
  }
  const auto cliques = maximalCliques(graph);
  ASSERT_EQ(cliques.size(), 1u);
  EXPECT_EQ(static_cast<int>(cliques[0].size()), n);
}

TEST(Partition, SpreadsOfRigidAndMovingPairsAndTheThresholdSearch) {
  // Markers 0-2 on one rigid body, 3-4 on another that rotates around 0; one wild frame on 1.
  MarkerTrial trial({"A", "B", "C", "D", "E"}, 200, 100.0);
  for (int f = 0; f < 200; ++f) {
    const double a = f * 0.01;
    trial.setPosition(f, 0, {0, 0, 0});
    trial.setPosition(f, 1, f == 50 ? Eigen::Vector3d(100, 40, 0) : Eigen::Vector3d(100, 0, 0));
    trial.setPosition(f, 2, {0, 0, 100});
    trial.setPosition(f, 3, {200 * std::cos(a), 0, 200 * std::sin(a)});
    trial.setPosition(f, 4, {300 * std::cos(a), 0, 300 * std::sin(a)});
  }
  const SpreadMatrix spreads = computeSpreadMatrix(trial);
  EXPECT_NEAR(spreads.spread(0, 2), 0.0, 1e-9);
  EXPECT_GT(spreads.spread(0, 1), 5.0);         // the bad frame breaks max - min
  EXPECT_LT(spreads.robustSpread(0, 1), 1e-9);  // but not the percentile range
  EXPECT_GT(spreads.robustSpread(1, 3), 50.0);
  const PartitionResult partition = partitionMarkers(spreads, 1.0);
  const std::vector<std::vector<int>> expected = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_EQ(partition.sets, expected);
  EXPECT_EQ(partition.sharedMarkers, std::vector<int>{0});
  const PartitionResult searched = searchThreshold(spreads, 2);
  EXPECT_EQ(searched.sets, expected);
  EXPECT_GT(searched.threshold, 0.1);
}

TEST(Referential, PaperConstructionOnKnownMarkers) {
  // Three markers with weights; the lab pose of the segment is a known rotation + translation.
  const std::vector<Eigen::Vector3d> local = {{0, 0, 0}, {200, 0, 0}, {50, 80, 0}, {60, 10, 30}};
  const std::vector<double> weights = {1.0, 1.0, 1.0, 0.25};
  std::vector<Track> tracks(local.size(), Track(20));
  std::vector<Eigen::Isometry3d> poses(20);
  for (int f = 0; f < 20; ++f) {
    poses[f] = Eigen::Translation3d(f, 2.0 * f, 100) *
               Eigen::AngleAxisd(0.05 * f, Eigen::Vector3d(1, 2, 3).normalized());
    for (size_t i = 0; i < local.size(); ++i) tracks[i][f] = poses[f] * local[i];
  }
  tracks[3][0] = unknownPosition();  // the calibration frame is the first with all seen
  tracks[2][7] = unknownPosition();  // a frame with one marker missing: rigid fit
  std::vector<const Track*> pointers;
  for (const auto& t : tracks) pointers.push_back(&t);
  SegmentReferential referential;
  std::string why;
  ASSERT_TRUE(referential.calibrate(pointers, weights, &why)) << why;
  EXPECT_EQ(referential.calibrationFrame(), 1);
  EXPECT_EQ(referential.axisPoint(), 1);   // farthest (weighted) from the centroid
  EXPECT_EQ(referential.planePoint(), 2);  // farthest (weighted) from the x axis
  // The referential moves rigidly with the segment: its pose relative to the segment is fixed.
  const Eigen::Isometry3d relative = poses[1].inverse() * referential.labFromSegment(1);
  for (int f = 1; f < 20; ++f) {
    ASSERT_TRUE(referential.has(f));
    const Eigen::Isometry3d r = poses[f].inverse() * referential.labFromSegment(f);
    EXPECT_LT((r.matrix() - relative.matrix()).norm(), 1e-9) << f;
  }
  EXPECT_TRUE(referential.has(0));  // three markers seen: rigid fit
  // Origin at the weighted centroid, x toward the axis point.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < local.size(); ++i) centroid += weights[i] * local[i];
  centroid /= 3.25;
  EXPECT_LT((relative.translation() - centroid).norm(), 1e-9);
  EXPECT_LT((relative.linear().col(0) - (local[1] - centroid).normalized()).norm(), 1e-9);
}

TEST(Referential, RefusesCollinearPoints) {
  std::vector<Track> tracks(3, Track(5));
  for (int f = 0; f < 5; ++f) {
    for (int i = 0; i < 3; ++i) tracks[i][f] = Eigen::Vector3d(100.0 * i, 0, 0);
  }
  SegmentReferential referential;
  std::string why;
  EXPECT_FALSE(referential.calibrate({&tracks[0], &tracks[1], &tracks[2]}, {1, 1, 1}, &why));
  EXPECT_NE(why.find("collinear"), std::string::npos);
}

TEST(SkeletonAdjustment, ThreeAxisDecompositionRoundTripsNearNinetyDegrees) {
  const Eigen::Vector3d axes[3] = {Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, 1),
                                   Eigen::Vector3d(1, 0, 0)};
  for (const Eigen::Vector3d& q :
       {Eigen::Vector3d(0.3, 1.5, -0.4), Eigen::Vector3d(-0.2, -1.2, 1.0),
        Eigen::Vector3d(2.0, 0.1, 0.5)}) {
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(q[0], axes[0]) * Eigen::AngleAxisd(q[1], axes[1]) *
                               Eigen::AngleAxisd(q[2], axes[2]))
                                  .toRotationMatrix();
    const Eigen::Vector3d near = q + Eigen::Vector3d::Constant(0.05);
    const Eigen::Vector3d angles = decomposeRotation(r, axes[0], axes[1], axes[2], &near);
    EXPECT_LT((angles - q).norm(), 1e-9);
  }
}

TEST(CostFunctors, GradientsOfTheChainJointCostMatchNumericDifferences) {
  // Root, a three-DOF quaternion joint, a two-DOF angle joint, then the target joint.
  std::vector<ChainLink> links(4);
  links[0].translation = Eigen::Vector3d(0, 0, 0);
  links[1].translation = Eigen::Vector3d(88, 0, 0);
  links[1].dofBlock = 2;
  links[1].quaternion = true;
  links[1].scaleBlock = 3;
  links[2].translation = Eigen::Vector3d(0, -420, 10);
  links[2].rest = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
  links[2].dofBlock = 4;
  links[2].axes = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1)};
  links[2].scaleBlock = 5;
  links[3].translation = Eigen::Vector3d(0, -410, 0);
  links[3].scaleBlock = 6;
  const Eigen::Vector3d target(10, -800, 50);
  const double weight = 1.5;
  std::unique_ptr<ceres::CostFunction> cost(
      ChainJointCost::Create(links, {4, 1, 2, 1, 1}, &target, &weight));
  double rootPosition[3] = {5, 900, -3};
  Eigen::Quaterniond rootQ(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
  double rootQuaternion[4] = {rootQ.w(), rootQ.x(), rootQ.y(), rootQ.z()};
  Eigen::Quaterniond hip(Eigen::AngleAxisd(1.4, Eigen::Vector3d(0.3, 0.2, 1).normalized()));
  double hipQuaternion[4] = {hip.w(), hip.x(), hip.y(), hip.z()};
  double hipScale = 1.05, knee[2] = {0.8, -0.1}, kneeScale = 0.97, footScale = 1.02;
  std::vector<const double*> parameters = {rootPosition, rootQuaternion, hipQuaternion, &hipScale,
                                           knee,         &kneeScale,     &footScale};
  ceres::QuaternionManifold rootManifold, hipManifold;
  std::vector<const ceres::Manifold*> manifolds = {nullptr, &rootManifold, &hipManifold, nullptr,
                                                   nullptr, nullptr,       nullptr};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(parameters.data(), 1e-7, &results);
  // Compare whole blocks: a rotation's tangent Jacobian has structural zeros (the diagonal of a
  // cross product) where relative errors of rounding noise are meaningless.
  ASSERT_EQ(results.local_jacobians.size(), parameters.size());
  for (size_t b = 0; b < parameters.size(); ++b) {
    const auto& user = results.local_jacobians[b];
    const auto& numeric = results.local_numeric_jacobians[b];
    EXPECT_LE((user - numeric).norm(), 1e-6 * std::max(1.0, user.norm())) << "block " << b;
  }
}

TEST(CostFunctors, GradientsOfThePriorsMatchNumericDifferences) {
  ceres::NumericDiffOptions numeric;
  {
    std::unique_ptr<ceres::CostFunction> cost(ScalePriorCost::Create(1.1, 3.0));
    double scale = 0.9;
    const double* parameters[] = {&scale};
    const std::vector<const ceres::Manifold*>* none = nullptr;
    ceres::GradientChecker checker(cost.get(), none, numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
  }
  {
    std::unique_ptr<ceres::CostFunction> cost(
        AnglePriorCost<2>::Create(Eigen::Vector2d(0.1, -0.2), 2.0));
    double angles[2] = {0.5, 0.3};
    const double* parameters[] = {angles};
    const std::vector<const ceres::Manifold*>* none = nullptr;
    ceres::GradientChecker checker(cost.get(), none, numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
  }
  {
    const Eigen::Quaterniond prior(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
    std::unique_ptr<ceres::CostFunction> cost(QuaternionPriorCost::Create(
        Eigen::Vector4d(prior.w(), prior.x(), prior.y(), prior.z()), 5.0));
    const Eigen::Quaterniond q(Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 1, 0).normalized()));
    double quaternion[4] = {q.w(), q.x(), q.y(), q.z()};
    const double* parameters[] = {quaternion};
    ceres::QuaternionManifold manifold;
    std::vector<const ceres::Manifold*> manifolds = {&manifold};
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
    // About the angle between the rotations times the weight.
    double residuals[3];
    cost->Evaluate(parameters, residuals, nullptr);
    const double angle = prior.angularDistance(q);
    EXPECT_NEAR(Eigen::Vector3d(residuals[0], residuals[1], residuals[2]).norm(),
                5.0 * 2.0 * std::sin(angle / 2.0), 1e-9);
  }
}

TEST(LocalSettings, JsonRoundTripAndValidation) {
  LocalSettings settings;
  settings.threshold = 7.5;
  settings.expectedSetCount = 17;
  settings.centreWeighting = CentreWeighting::kRadius;
  settings.overrides.push_back({"LTHI", "LeftUpLeg", 0.3, 1});
  settings.adjustment.symmetric = true;
  const LocalSettings back = localSettingsFromJson(localSettingsToJson(settings), "test");
  EXPECT_EQ(back.threshold, 7.5);
  EXPECT_EQ(back.expectedSetCount, 17);
  EXPECT_EQ(back.centreWeighting, CentreWeighting::kRadius);
  ASSERT_EQ(back.overrides.size(), 1u);
  EXPECT_EQ(back.overrides[0].segment, "LeftUpLeg");
  EXPECT_EQ(back.overrides[0].noisy, 1);
  EXPECT_TRUE(back.adjustment.symmetric);
  std::string why;
  LocalSettings bad;
  bad.noisyWeight = 2.0;
  EXPECT_FALSE(bad.isValid(&why));
  EXPECT_NE(why.find("noisyWeight"), std::string::npos);
  EXPECT_THROW(localSettingsFromJson("{\"passes\": 0}", "settings.json"), InputError);
  EXPECT_THROW(localSettingsFromJson("{not json", "settings.json"), InputError);
  // Hinges midway along their axes: the default; a project written before the setting keeps the
  // point nearest the parent joint, one written since what it stored.
  EXPECT_TRUE(LocalSettings{}.hingesMidway);
  EXPECT_TRUE(localSettingsFromJson("{}", "settings.json").hingesMidway);
  EXPECT_FALSE(localSettingsFromProject("{\"passes\": 2}", "actor.skelfit").hingesMidway);
  EXPECT_TRUE(localSettingsFromProject(localSettingsToJson(LocalSettings{}), "actor.skelfit")
                  .hingesMidway);
  LocalSettings nearest;
  nearest.hingesMidway = false;
  EXPECT_FALSE(localSettingsFromJson(localSettingsToJson(nearest), "test").hingesMidway);
  EXPECT_THROW(localSettingsFromProject("{not json", "actor.skelfit"), InputError);
}

// Exact copies of markers (HDM05's unlabelled `*0`, `*1`, `*2` repeat three markers sample for
// sample): the copy is found, the marker set's marker is the one kept, and a trajectory that
// differs by a millimetre, or one seen mostly without the other, is no copy.
TEST(Partition, DuplicateMarkersAreExactCopiesAndTheNamedOneIsKept) {
  const MarkerSet cmu41 = loadMarkerSet("cmu41");
  const int frames = 50;
  // 0 "*1" copies CLAV (1); 2 "LFWT" and 3 "RFWT" are both named and identical: the later one
  // is the copy; 4 "*5" is CLAV 1 mm off; 5 "*6" equals CLAV in frames 0-29 and is 200 mm away
  // after; 6 "*7" is seen with CLAV in 8 frames only.
  MarkerTrial trial({"*1", "CLAV", "LFWT", "RFWT", "*5", "*6", "*7"}, frames, 100.0);
  for (int f = 0; f < frames; ++f) {
    const Eigen::Vector3d clav(10.0 * f, 5.0, 1400.0 + 0.5 * f);
    const Eigen::Vector3d waist(3.0 * f, 100.0, 1000.0);
    if (f % 7 != 3) trial.setPosition(f, 0, clav);  // the copy may miss frames
    trial.setPosition(f, 1, clav);
    trial.setPosition(f, 2, waist);
    trial.setPosition(f, 3, waist);
    trial.setPosition(f, 4, clav + Eigen::Vector3d(0.0, 0.0, 1.0));
    trial.setPosition(f, 5, clav + Eigen::Vector3d(f < 30 ? 0.0 : 200.0, 0.0, 0.0));
    if (f < 8) trial.setPosition(f, 6, clav);
  }
  // The same with CLAV missing in frames 30-49, for the share of frames seen without it.
  MarkerTrial alone = trial;
  for (int f = 30; f < frames; ++f) alone.setMissing(f, 1);
  const std::vector<int> copies = duplicateMarkers(trial, cmu41);
  ASSERT_EQ(copies.size(), 7u);
  EXPECT_EQ(copies[0], 1);   // *1 copies CLAV
  EXPECT_EQ(copies[1], -1);  // CLAV is kept
  EXPECT_EQ(copies[2], -1);
  EXPECT_EQ(copies[3], 2);   // RFWT, the later of two named twins
  EXPECT_EQ(copies[4], -1);  // 1 mm off
  EXPECT_EQ(copies[5], -1);  // differs in frames 30-49
  EXPECT_EQ(copies[6], -1);  // 8 common frames only
  // With CLAV missing in frames 30-49, "*6" equals it wherever both are seen (30 frames) but is
  // seen without it in 20 of its 50: no copy; nor is "*1", seen without it in 17 of its 43.
  const std::vector<int> partly = duplicateMarkers(alone, cmu41);
  EXPECT_EQ(partly[5], -1);
  EXPECT_EQ(partly[0], -1);
  // The assignment leaves the copies on no segment and says of which marker they are copies.
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  PartitionResult partition;
  partition.sets = {{0, 1, 4, 5, 6}};
  const auto assignments = assignMarkers(trial, cmu41, humanoid, partition, {});
  EXPECT_EQ(assignments[0].segment, -1);
  EXPECT_EQ(assignments[0].source, "duplicate");
  EXPECT_EQ(assignments[0].duplicateOf, 1);
  EXPECT_EQ(assignments[1].segment, humanoid.find("Spine1"));
  EXPECT_EQ(assignments[3].segment, -1);
  EXPECT_EQ(assignments[3].duplicateOf, 2);
  EXPECT_EQ(assignments[4].segment, humanoid.find("Spine1"));  // by the partition
  // An override still puts a copy on a segment.
  const auto overridden =
      assignMarkers(trial, cmu41, humanoid, partition, {MarkerOverride{"*1", "Spine1"}});
  EXPECT_EQ(overridden[0].segment, humanoid.find("Spine1"));
  EXPECT_EQ(overridden[0].source, "override");
  // A model output (Nexus's CentreOfMass in POINT:MODELED_MARKERS) rigid with CLAV is on no
  // segment and in no rigid set; an override still puts it on one.
  MarkerTrial outputs = trial;
  outputs.setLabel(4, "CentreOfMass");
  outputs.setPointGroup(4, "MODELED_MARKERS");
  const SpreadMatrix spreads = computeSpreadMatrix(outputs);
  EXPECT_TRUE(std::isinf(spreads.spread(1, 4)));
  EXPECT_NEAR(spreads.spread(1, 0), 0.0, 1e-9);
  const auto withOutput = assignMarkers(outputs, cmu41, humanoid, partition, {});
  EXPECT_EQ(withOutput[4].segment, -1);
  EXPECT_EQ(withOutput[4].source, "model output");
  EXPECT_EQ(withOutput[1].segment, humanoid.find("Spine1"));
  const auto outputOverridden = assignMarkers(outputs, cmu41, humanoid, partition,
                                              {MarkerOverride{"CentreOfMass", "Spine1"}});
  EXPECT_EQ(outputOverridden[4].segment, humanoid.find("Spine1"));
}

// A rigid set's segment: its labelled members vote with their marker-set weights, so that a
// marker over the joint (RKNE, weight 0.5, rigid with the shank too in a trial that bends the
// knee little) does not take the shank's cluster markers onto the thigh; a tie leaves the set
// on no segment. A derived point of the set (Nexus's LFEO) is on none either, even when rigid
// with markers, unless an override puts it on one.
TEST(Partition, RigidSetsVoteWithTheirMarkersWeights) {
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  ASSERT_EQ(gait.entries()[gait.find("RKNE")].weight, 0.5);
  ASSERT_EQ(gait.entries()[gait.find("RTIB")].weight, 1.0);
  ASSERT_EQ(gait.entries()[gait.find("RTHI")].weight, 1.0);
  const MarkerTrial trial({"RKNE", "RTIB", "*1", "RTHI", "*2", "LFEO", "LKNE"}, 4, 100.0);
  PartitionResult partition;
  partition.sets = {{0, 1, 2}, {1, 3, 4}, {5, 6}};
  std::vector<SetAssociation> associations;
  const auto assignments = assignMarkers(trial, gait, humanoid, partition, {}, &associations);
  ASSERT_EQ(associations.size(), 3u);
  // RTIB (1.0) outvotes RKNE (0.5): the set, and its unlabelled *1, are on the shank.
  EXPECT_EQ(associations[0].segment, humanoid.find("RightLeg"));
  EXPECT_EQ(associations[0].disagreeing, std::vector<int>{0});
  EXPECT_EQ(assignments[2].segment, humanoid.find("RightLeg"));
  EXPECT_EQ(assignments[2].source, "partition");
  // RTIB against RTHI, 1.0 each: no segment; *2 is left out.
  EXPECT_EQ(associations[1].segment, -1);
  EXPECT_TRUE(associations[1].disagreeing.empty());
  EXPECT_EQ(assignments[4].segment, -1);
  EXPECT_EQ(assignments[4].source, "");
  // Labelled markers keep their label's segment whatever their sets say.
  EXPECT_EQ(assignments[0].segment, humanoid.find("RightUpLeg"));
  EXPECT_EQ(assignments[1].segment, humanoid.find("RightLeg"));
  // LFEO, in a set with LKNE, is a derived point of plugin-gait.
  EXPECT_EQ(associations[2].segment, humanoid.find("LeftUpLeg"));
  EXPECT_EQ(assignments[5].segment, -1);
  EXPECT_EQ(assignments[5].source, "derived point");
  const auto overridden =
      assignMarkers(trial, gait, humanoid, partition, {MarkerOverride{"LFEO", "LeftUpLeg"}});
  EXPECT_EQ(overridden[5].segment, humanoid.find("LeftUpLeg"));
  EXPECT_EQ(overridden[5].source, "override");
}
