// Envelope: a closed, outward skin over a fitted skeleton, its skinning and its exports.

#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "GymGenerator.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/envelope/EnvelopeExport.h"

namespace skelfit::envelope {
namespace {

// Distance from p to triangle abc (closest point by regions, Ericson's formulation).
double pointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  }
  const double denominator = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denominator) + ac * (vc * denominator))).norm();
}

double pointMeshDistance(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3f>& vertices,
                         const std::vector<std::array<int, 3>>& triangles) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : triangles) {
    best = std::min(
        best, pointTriangleDistance(p, vertices[t[0]].cast<double>(), vertices[t[1]].cast<double>(),
                                    vertices[t[2]].cast<double>()));
  }
  return best;
}

// Whether p is inside the closed mesh: its winding number (the triangles' solid angles seen from
// p, Van Oosterom and Strackee's formula, over 4 pi) is 1 inside and 0 outside.
bool insideMesh(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3f>& vertices,
                const std::vector<std::array<int, 3>>& triangles) {
  double solidAngle = 0.0;
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = vertices[t[0]].cast<double>() - p;
    const Eigen::Vector3d b = vertices[t[1]].cast<double>() - p;
    const Eigen::Vector3d c = vertices[t[2]].cast<double>() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    solidAngle += 2.0 * std::atan2(a.dot(b.cross(c)),
                                   la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb);
  }
  return solidAngle > 2.0 * M_PI;
}

// A marker's distance from the skin, negative when it is inside.
double markerToSkin(const Eigen::Vector3d& p, const Envelope& envelope) {
  const double d = pointMeshDistance(p, envelope.vertices, envelope.triangles);
  return insideMesh(p, envelope.vertices, envelope.triangles) ? -d : d;
}

// The fitted skeleton of a generated actor, and its envelope (built once per seed).
struct Actor {
  test::GymTruth truth;
  Envelope envelope;
  double buildSeconds = 0.0;
};

const Actor& actor(unsigned seed) {
  static std::map<unsigned, Actor> actors;
  auto it = actors.find(seed);
  if (it == actors.end()) {
    test::GymOptions options;
    options.seed = seed;
    options.durationSeconds = 2.0;
    options.rate = 30.0;
    Actor a;
    a.truth = test::generateGym(options).truth;
    const auto start = std::chrono::steady_clock::now();
    a.envelope = buildEnvelope(a.truth.skeleton);
    a.buildSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    it = actors.emplace(seed, std::move(a)).first;
  }
  return it->second;
}

class EnvelopeOfGymActor : public ::testing::TestWithParam<unsigned> {};

TEST_P(EnvelopeOfGymActor, IsOneClosedOutwardGenusZeroManifold) {
  const Envelope& envelope = actor(GetParam()).envelope;
  const MeshTopology topology = meshTopology(envelope.vertices, envelope.triangles);
  EXPECT_EQ(topology.boundaryEdges, 0);
  EXPECT_EQ(topology.nonManifoldEdges, 0);
  EXPECT_EQ(topology.inconsistentEdges, 0);
  EXPECT_EQ(topology.components, 1);
  EXPECT_EQ(topology.eulerCharacteristic, 2) << "genus " << (2 - topology.eulerCharacteristic) / 2;
  // Every edge has exactly two faces: 3F = 2E.
  EXPECT_EQ(3 * topology.faces, 2 * topology.edges);
  EXPECT_GT(topology.signedVolume, 0.0);
  // An adult's volume is some 60 to 100 litres.
  EXPECT_GT(topology.signedVolume, 40e6);
  EXPECT_LT(topology.signedVolume, 140e6);
  std::cout << "faces " << topology.faces << ", vertices " << topology.vertices << ", volume "
            << topology.signedVolume * 1e-6 << " l, built in " << actor(GetParam()).buildSeconds
            << " s (fit " << envelope.timings.fit << ", sample " << envelope.timings.sample
            << ", polygonise " << envelope.timings.polygonise << ", mesh "
            << envelope.timings.process << ", skinning " << envelope.timings.skinning << ")\n";
}

// Each fitted marker stands its standoff (the marker's radius and base) off the skin, outside.
// Measured on seeds 1 and 7: 1.3 and 1.7 mm mean from it, 5.5 and 5.8 mm worst (a wrist's and a
// finger's), the nearest 3.6 and 3.2 mm off the skin. With the skin through the markers' centres
// they were 0.9 and 1.0 mm from it, some 3 mm inside.
TEST_P(EnvelopeOfGymActor, FittedMarkersStandTheirStandoffOffTheSkin) {
  const Envelope& envelope = actor(GetParam()).envelope;
  ASSERT_EQ(envelope.markerPositions.size(), 41u);
  const double standoff = EnvelopeSettings().markerStandoffMm;
  double sum = 0.0, worst = 0.0, nearest = std::numeric_limits<double>::infinity();
  std::string worstLabel, nearestLabel;
  for (size_t j = 0; j < envelope.markerPositions.size(); ++j) {
    const double d = markerToSkin(envelope.markerPositions[j], envelope);
    const double off = std::abs(d - standoff);
    sum += off;
    if (off > worst) {
      worst = off;
      worstLabel = envelope.markerLabels[j];
    }
    if (d < nearest) {
      nearest = d;
      nearestLabel = envelope.markerLabels[j];
    }
  }
  const double mean = sum / static_cast<double>(envelope.markerPositions.size());
  std::cout << "marker to skin, from the " << standoff << " mm standoff: mean " << mean
            << " mm, worst " << worst << " mm (" << worstLabel << "); nearest marker " << nearest
            << " mm off the skin (" << nearestLabel << ")\n";
  EXPECT_LT(mean, 3.0);
  EXPECT_LT(worst, 10.0) << worstLabel;
  EXPECT_GT(nearest, 0.0) << nearestLabel << " is inside the skin";
}

INSTANTIATE_TEST_SUITE_P(Seeds, EnvelopeOfGymActor, ::testing::Values(1u, 7u));

TEST(Envelope, BareTemplateWithoutMarkersGetsItsShapeFromTheProportions) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  EnvelopeSettings settings;
  settings.faceBudget = 5000;
  const Envelope envelope = buildEnvelope(humanoid, settings);
  EXPECT_TRUE(envelope.markerPositions.empty());
  const MeshTopology topology = meshTopology(envelope.vertices, envelope.triangles);
  EXPECT_EQ(topology.boundaryEdges + topology.nonManifoldEdges + topology.inconsistentEdges, 0);
  EXPECT_EQ(topology.components, 1);
  EXPECT_EQ(topology.eulerCharacteristic, 2);
  EXPECT_GT(topology.signedVolume, 40e6);
  // Standing height: from the soles to the top of the head, about the template's 1.75 m.
  float lowest = 1e9f, highest = -1e9f;
  for (const Eigen::Vector3f& v : envelope.vertices) {
    lowest = std::min(lowest, v.y());
    highest = std::max(highest, v.y());
  }
  EXPECT_GT(highest - lowest, 1600.f);
  EXPECT_LT(highest - lowest, 1900.f);
}

// The body's breadth (lateral, x) and depth (forward, z) where the rest mesh crosses the height
// y: the extent of its triangles' edges cut by that plane, arms (beyond 260 mm of the midline)
// left out. (The decimated mesh has few vertices along a smooth stretch of body.)
Eigen::Vector2d breadthAndDepthAt(const Envelope& envelope, float y) {
  float xMin = 1e9f, xMax = -1e9f, zMin = 1e9f, zMax = -1e9f;
  for (const auto& triangle : envelope.triangles) {
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3f& a = envelope.vertices[triangle[e]];
      const Eigen::Vector3f& b = envelope.vertices[triangle[(e + 1) % 3]];
      if ((a.y() - y) * (b.y() - y) > 0.f || a.y() == b.y()) continue;
      const Eigen::Vector3f cut = a + (y - a.y()) / (b.y() - a.y()) * (b - a);
      if (std::abs(cut.x()) > 260.f) continue;
      xMin = std::min(xMin, cut.x());
      xMax = std::max(xMax, cut.x());
      zMin = std::min(zMin, cut.z());
      zMax = std::max(zMax, cut.z());
    }
  }
  return Eigen::Vector2d(xMax - xMin, zMax - zMin);
}

// The lumbar segment carries no marker and a fit places its length loosely (HDM05 actor bd's
// came out 255 mm against the template's 180 mm); the waist, where no marker decides, took its
// breadth from that length and grew into a 378 x 312 mm barrel. It scales with the pelvis now:
// the template with its lumbar bone 40 % longer keeps its waist (measured 281 x 198 mm against
// 281 x 201 mm; it was 393 x 277 mm).
TEST(Envelope, ALongerLumbarSegmentKeepsTheWaistOfItsPelvis) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  SkeletonTemplate longer = humanoid;
  const int lumbar = longer.find("Spine1");
  ASSERT_GE(lumbar, 0);
  longer.articulation(lumbar).restTranslation *= 1.4;
  const Envelope reference = buildEnvelope(humanoid);
  const Envelope stretched = buildEnvelope(longer);
  // Halfway up each abdomen, between the Spine and Spine1 joints of the rest pose.
  const auto midAbdomen = [&](const SkeletonTemplate& skeleton) {
    std::vector<Eigen::Isometry3d> world;
    forwardKinematics(skeleton, restPose(skeleton), &world);
    return static_cast<float>(
        0.5 * (world[skeleton.find("Spine")].translation().y() + world[lumbar].translation().y()));
  };
  const Eigen::Vector2d waist = breadthAndDepthAt(reference, midAbdomen(humanoid));
  const Eigen::Vector2d longWaist = breadthAndDepthAt(stretched, midAbdomen(longer));
  std::printf("waist %.0f x %.0f mm, with the lumbar bone 40 %% longer %.0f x %.0f mm\n",
              waist.x(), waist.y(), longWaist.x(), longWaist.y());
  ASSERT_GT(waist.x(), 200.0);
  ASSERT_GT(waist.y(), 120.0);
  EXPECT_NEAR(longWaist.x() / waist.x(), 1.0, 0.08);
  EXPECT_NEAR(longWaist.y() / waist.y(), 1.0, 0.08);
}

// A headband's four markers (as HDM05 actor bd's sit on its fitted head: ahead and behind, 60 to
// 75 mm to either side) are met as well by a narrow, deep ellipsoid as by a round one, and the
// fit took a narrow one and turned it with its axis' two offsets: 159 mm broad and 384 mm deep
// (markers up to 8.6 mm off the skin). The head's short axis keeps the bone's direction and its
// cross-section the prior's aspect within kAspectSigma: measured 177 x 262 mm (9.5 mm), and
// 160 x 238 mm with the markers standing their 9 mm off the skin (9.8 mm from that).
TEST(Envelope, AHeadbandsFourMarkersGiveAHeadNotAnElongatedEllipsoid) {
  SkeletonTemplate humanoid = loadTemplate("humanoid");
  const int head = humanoid.find("Head");
  ASSERT_GE(head, 0);
  const std::vector<std::pair<std::string, Eigen::Vector3d>> band = {
      {"LFHD", {63, 101, 73}}, {"RFHD", {-60, 104, 87}}, {"LBHD", {64, 85, -72}},
      {"RBHD", {-75, 90, -94}}};
  for (const auto& [label, local] : band) {
    MarkerAttachment marker;
    marker.label = label;
    marker.localPosition = local;
    humanoid.articulation(head).markers.push_back(marker);
  }
  const Envelope envelope = buildEnvelope(humanoid);
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(humanoid, restPose(humanoid), &world);
  const float joint = static_cast<float>(world[head].translation().y());
  float xMin = 1e9f, xMax = -1e9f, zMin = 1e9f, zMax = -1e9f, top = -1e9f;
  for (const Eigen::Vector3f& v : envelope.vertices) {
    if (v.y() < joint + 30.f) continue;  // the head above its joint and the neck's top
    xMin = std::min(xMin, v.x());
    xMax = std::max(xMax, v.x());
    zMin = std::min(zMin, v.z());
    zMax = std::max(zMax, v.z());
    top = std::max(top, v.y());
  }
  const double standoff = EnvelopeSettings().markerStandoffMm;
  double worst = 0.0;
  for (const Eigen::Vector3d& marker : envelope.markerPositions) {
    worst = std::max(worst, std::abs(markerToSkin(marker, envelope) - standoff));
  }
  std::printf(
      "head %.0f mm broad, %.0f mm deep, its top %.0f mm above its joint; markers up to "
      "%.1f mm off their standoff from the skin\n",
      xMax - xMin, zMax - zMin, top - joint, worst);
  EXPECT_GT(xMax - xMin, 140.f);
  EXPECT_LT(xMax - xMin, 220.f);
  EXPECT_GT(zMax - zMin, 170.f);
  EXPECT_LT(zMax - zMin, 300.f);
  EXPECT_LT((zMax - zMin) / (xMax - xMin), 1.7f);
  EXPECT_LT(top - joint, 230.f);
  EXPECT_LT(worst, 12.0);
}

TEST(Envelope, RespectsTheFaceBudget) {
  EXPECT_LE(actor(1).envelope.triangles.size(), 20000u);
  const test::GymTruth& truth = actor(1).truth;
  EnvelopeSettings settings;
  settings.faceBudget = 3000;
  settings.gridMm = 12.0;
  const Envelope small = buildEnvelope(truth.skeleton, settings);
  EXPECT_LE(small.triangles.size(), 3000u);
  EXPECT_GT(small.triangles.size(), 2500u);
  const MeshTopology topology = meshTopology(small.vertices, small.triangles);
  EXPECT_EQ(topology.boundaryEdges + topology.nonManifoldEdges + topology.inconsistentEdges, 0);
  EXPECT_EQ(topology.eulerCharacteristic, 2);
}

TEST(Envelope, SkinningWeightsSumToOneOverAtMostFourSegments) {
  const Envelope& envelope = actor(1).envelope;
  const int n = actor(1).truth.skeleton.articulationCount();
  ASSERT_EQ(envelope.influences.size(), envelope.vertices.size());
  std::vector<int> verticesPerSegment(n, 0);
  for (const VertexInfluences& influence : envelope.influences) {
    float sum = 0.f;
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(influence.weights[k], 0.f);
      ASSERT_GE(influence.joints[k], 0);
      ASSERT_LT(influence.joints[k], n);
      sum += influence.weights[k];
    }
    EXPECT_NEAR(sum, 1.f, 1e-6f);
    ++verticesPerSegment[influence.joints[0]];
  }
  // Every segment of the humanoid drives some skin.
  for (int s = 0; s < n; ++s) EXPECT_GT(verticesPerSegment[s], 0) << s;
}

TEST(Envelope, VerticesNearAHandFollowTheHand) {
  const test::GymTruth& truth = actor(1).truth;
  const Envelope& envelope = actor(1).envelope;
  const int hand = truth.skeleton.find("LeftHand");
  const Eigen::Vector3d wrist = envelope.bindTransforms[hand].translation();
  const Eigen::Vector3d fingers = envelope.bindTransforms[hand] * Eigen::Vector3d(120, 0, 0);
  for (size_t v = 0; v < envelope.vertices.size(); ++v) {
    if ((envelope.vertices[v].cast<double>() - fingers).norm() > 50.0) continue;
    EXPECT_EQ(envelope.influences[v].joints[0], hand);
    EXPECT_GT(envelope.influences[v].weights[0], 0.9f);
  }
  (void)wrist;
}

TEST(Envelope, DeformOfTheRestPoseIsTheRestMesh) {
  const test::GymTruth& truth = actor(1).truth;
  const Envelope& envelope = actor(1).envelope;
  const std::vector<Eigen::Vector3f> moved =
      deform(envelope, truth.skeleton, restPose(truth.skeleton));
  ASSERT_EQ(moved.size(), envelope.vertices.size());
  for (size_t v = 0; v < moved.size(); ++v) {
    ASSERT_LT((moved[v] - envelope.vertices[v]).norm(), 1e-3f) << v;
  }
}

TEST(Envelope, DeformRigidlyCarriesTheWholeBodyWithTheRoot) {
  const test::GymTruth& truth = actor(1).truth;
  const Envelope& envelope = actor(1).envelope;
  Pose pose = restPose(truth.skeleton);
  pose.rootPosition = Eigen::Vector3d(100, -200, 950);
  pose.rootOrientation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX());
  const std::vector<Eigen::Vector3f> moved = deform(envelope, truth.skeleton, pose);
  const Eigen::Isometry3f root =
      (Eigen::Translation3d(pose.rootPosition) * pose.rootOrientation).cast<float>();
  for (size_t v = 0; v < moved.size(); ++v) {
    ASSERT_LT((moved[v] - root * envelope.vertices[v]).norm(), 1e-2f) << v;
  }
}

TEST(Envelope, DeformFollowsAFlexedElbow) {
  const test::GymTruth& truth = actor(1).truth;
  const Envelope& envelope = actor(1).envelope;
  const int forearm = truth.skeleton.find("LeftForeArm");
  Pose pose = restPose(truth.skeleton);
  pose.dofValues[truth.skeleton.dofOffset(forearm)] = M_PI / 2;
  const std::vector<Eigen::Vector3f> moved = deform(envelope, truth.skeleton, pose);
  const std::vector<Eigen::Isometry3d> transforms =
      skinningTransforms(envelope, truth.skeleton, pose);
  int checked = 0;
  for (size_t v = 0; v < moved.size(); ++v) {
    const VertexInfluences& influence = envelope.influences[v];
    // Vertices (almost) only on the forearm move (almost) rigidly with it.
    if (influence.joints[0] == forearm && influence.weights[0] >= 0.999f) {
      ++checked;
      EXPECT_LT(
          (moved[v] - (transforms[forearm] * envelope.vertices[v].cast<double>()).cast<float>())
              .norm(),
          1.0f);
    }
  }
  EXPECT_GT(checked, 50);
  // The hand moved: its vertices are far from their rest places.
  const int hand = truth.skeleton.find("LeftHand");
  for (size_t v = 0; v < moved.size(); ++v) {
    if (envelope.influences[v].joints[0] == hand && envelope.influences[v].weights[0] > 0.9f) {
      EXPECT_GT((moved[v] - envelope.vertices[v]).norm(), 100.f);
    }
  }
}

TEST(Envelope, DeformRefusesAnotherSkeleton) {
  const Envelope& envelope = actor(1).envelope;
  const SkeletonTemplate other = loadTemplate("humanoid");
  SkeletonTemplate renamed = other;
  renamed.articulation(3).name = "Somewhere";
  EXPECT_THROW(deform(envelope, renamed, restPose(renamed)), InputError);
  Pose shortPose = restPose(other);
  shortPose.dofValues.pop_back();
  EXPECT_THROW(deform(envelope, other, shortPose), InputError);
}

TEST(EnvelopeSettings, IsValidSaysWhatIsWrong) {
  EnvelopeSettings settings;
  std::string why;
  EXPECT_TRUE(settings.isValid(&why));
  settings.gridMm = 0.0;
  EXPECT_FALSE(settings.isValid(&why));
  EXPECT_NE(why.find("gridMm"), std::string::npos);
  settings = {};
  settings.faceBudget = 10;
  EXPECT_FALSE(settings.isValid(&why));
  EXPECT_NE(why.find("faceBudget"), std::string::npos);
  EXPECT_THROW(buildEnvelope(actor(1).truth.skeleton, settings), InputError);
}

TEST(Envelope, RefusesAGridTooFineForTheBodyInsteadOfExhaustingMemory) {
  SkeletonTemplate giant = actor(1).truth.skeleton;
  for (int i = 0; i < giant.articulationCount(); ++i) giant.articulation(i).lengthScale *= 5.0;
  EnvelopeSettings settings;
  settings.gridMm = 1.0;
  try {
    buildEnvelope(giant, settings);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("gridMm"), std::string::npos) << error.what();
  }
}

class EnvelopeFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ =
        std::filesystem::temp_directory_path() / ("skelfit_envelope_" + std::to_string(::getpid()));
    std::filesystem::create_directories(directory_);
  }
  void TearDown() override { std::filesystem::remove_all(directory_); }
  std::filesystem::path directory_;
};

std::string readBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

TEST_F(EnvelopeFiles, WriteMeshByExtension) {
  const Envelope& envelope = actor(1).envelope;
  const size_t v = envelope.vertices.size(), f = envelope.triangles.size();
  writeMesh(envelope, directory_ / "skin.OBJ");
  const std::string obj = readBytes(directory_ / "skin.OBJ");
  size_t vertexLines = 0, faceLines = 0;
  std::istringstream lines(obj);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("v ", 0) == 0) ++vertexLines;
    if (line.rfind("f ", 0) == 0) ++faceLines;
  }
  EXPECT_EQ(vertexLines, v);
  EXPECT_EQ(faceLines, f);

  writeMesh(envelope, directory_ / "skin.stl");
  EXPECT_EQ(std::filesystem::file_size(directory_ / "skin.stl"), 84 + 50 * f);
  writeMesh(envelope, directory_ / "skin.ply");
  const std::string ply = readBytes(directory_ / "skin.ply");
  const size_t header = ply.find("end_header\n") + 11;
  ASSERT_NE(header, std::string::npos + 11);
  EXPECT_EQ(ply.size(), header + 12 * v + 13 * f);
  EXPECT_NE(ply.find("element face " + std::to_string(f)), std::string::npos);

  EXPECT_THROW(writeMesh(envelope, directory_ / "skin.fbx"), InputError);
  EXPECT_FALSE(std::filesystem::exists(directory_ / "skin.fbx"));
}

TEST_F(EnvelopeFiles, GlbLoadsBackWithSkeletonSkinAndAnimation) {
  const Actor& a = actor(1);
  const Envelope& envelope = a.envelope;
  const SkeletonTemplate& skeleton = a.truth.skeleton;
  const std::vector<Pose>& poses = a.truth.poses;
  ASSERT_EQ(poses.size(), 60u);
  const std::filesystem::path file = directory_ / "actor.glb";
  writeGlb(envelope, skeleton, poses, 30.0, file);

  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &error, &warning, file.string())) << error;
  const int n = skeleton.articulationCount();
  ASSERT_EQ(static_cast<int>(model.nodes.size()), n + 1);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(model.nodes[i].name, skeleton.articulation(i).name);
    EXPECT_EQ(model.nodes[i].children, skeleton.children(i));
  }
  ASSERT_EQ(model.skins.size(), 1u);
  EXPECT_EQ(static_cast<int>(model.skins[0].joints.size()), n);
  const tinygltf::Accessor& inverseBind = model.accessors[model.skins[0].inverseBindMatrices];
  EXPECT_EQ(static_cast<int>(inverseBind.count), n);
  EXPECT_EQ(inverseBind.type, TINYGLTF_TYPE_MAT4);
  ASSERT_EQ(model.meshes.size(), 1u);
  const tinygltf::Primitive& primitive = model.meshes[0].primitives.at(0);
  for (const char* attribute : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) {
    ASSERT_EQ(primitive.attributes.count(attribute), 1u) << attribute;
    EXPECT_EQ(model.accessors[primitive.attributes.at(attribute)].count, envelope.vertices.size())
        << attribute;
  }
  EXPECT_EQ(model.accessors[primitive.indices].count, 3 * envelope.triangles.size());
  // Positions in metres: an adult is 1.5 to 2 m tall.
  const tinygltf::Accessor& position = model.accessors[primitive.attributes.at("POSITION")];
  const double height = position.maxValues[1] - position.minValues[1];
  EXPECT_GT(height, 1.4);
  EXPECT_LT(height, 2.1);
  ASSERT_EQ(model.animations.size(), 1u);
  EXPECT_EQ(static_cast<int>(model.animations[0].samplers.size()), n + 1);
  EXPECT_EQ(static_cast<int>(model.animations[0].channels.size()), n + 1);
  const tinygltf::Accessor& times = model.accessors[model.animations[0].samplers[0].input];
  EXPECT_EQ(times.count, poses.size());
  EXPECT_NEAR(times.maxValues.at(0), 59.0 / 30.0, 1e-6);

  // The root's translation at frame 0: the lab root position (Z up) in glTF's Y up, metres.
  for (const tinygltf::AnimationChannel& channel : model.animations[0].channels) {
    if (channel.target_path != "translation") continue;
    EXPECT_EQ(channel.target_node, 0);
    const tinygltf::Accessor& output =
        model.accessors[model.animations[0].samplers[channel.sampler].output];
    const tinygltf::BufferView& view = model.bufferViews[output.bufferView];
    const float* values = reinterpret_cast<const float*>(model.buffers[view.buffer].data.data() +
                                                         view.byteOffset + output.byteOffset);
    EXPECT_NEAR(values[0], poses[0].rootPosition.x() * 1e-3, 1e-6);
    EXPECT_NEAR(values[1], poses[0].rootPosition.z() * 1e-3, 1e-6);
    EXPECT_NEAR(values[2], -poses[0].rootPosition.y() * 1e-3, 1e-6);
  }

  Pose shortPose = poses.front();
  shortPose.dofValues.resize(3);
  EXPECT_THROW(writeGlb(envelope, skeleton, {shortPose}, 30.0, file), InputError);
  EXPECT_THROW(writeGlb(envelope, skeleton, poses, 0.0, file), InputError);
  // The failed writes left the previous file.
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &error, &warning, file.string())) << error;
}

}  // namespace
}  // namespace skelfit::envelope
