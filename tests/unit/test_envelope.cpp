// Envelope: a closed, outward skin over a fitted skeleton, its skinning and its exports.

#include <gtest/gtest.h>
#include <tiny_gltf.h>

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
            << " s\n";
}

TEST_P(EnvelopeOfGymActor, FittedMarkersLieOnTheSkin) {
  const Envelope& envelope = actor(GetParam()).envelope;
  ASSERT_EQ(envelope.markerPositions.size(), 41u);
  double sum = 0.0, worst = 0.0;
  std::string worstLabel;
  for (size_t j = 0; j < envelope.markerPositions.size(); ++j) {
    const double d =
        pointMeshDistance(envelope.markerPositions[j], envelope.vertices, envelope.triangles);
    sum += d;
    if (d > worst) {
      worst = d;
      worstLabel = envelope.markerLabels[j];
    }
  }
  const double mean = sum / static_cast<double>(envelope.markerPositions.size());
  std::cout << "marker to skin: mean " << mean << " mm, worst " << worst << " mm (" << worstLabel
            << ")\n";
  EXPECT_LT(mean, 10.0);
  EXPECT_LT(worst, 40.0) << worstLabel;
}

INSTANTIATE_TEST_SUITE_P(Seeds, EnvelopeOfGymActor, ::testing::Values(1u, 7u));

}  // namespace
}  // namespace skelfit::envelope
