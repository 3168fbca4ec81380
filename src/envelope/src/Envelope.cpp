// Building, rigging and deforming the envelope.

#include "skelfit/envelope/Envelope.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include "EnvelopeInternal.h"
#include "skelfit/core/Error.h"

namespace skelfit::envelope {
namespace {

// Skinning: distance added to every segment's distance so that a vertex inside two primitives
// gets comparable weights from both, mm.
constexpr double kSkinningDeltaMm = 8.0;

}  // namespace

bool EnvelopeSettings::isValid(std::string* why) const {
  const auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (faceBudget < 100) return fail("faceBudget must be at least 100");
  if (!(gridMm >= 1.0 && gridMm <= 100.0)) return fail("gridMm must be within [1, 100] mm");
  if (smoothingIterations < 0 || smoothingIterations > 1000) {
    return fail("smoothingIterations must be within [0, 1000]");
  }
  if (!(blendMm > 0.0 && blendMm <= 200.0)) return fail("blendMm must be within (0, 200] mm");
  if (!(markerSigmaMm > 0.0 && markerSigmaMm <= 1000.0)) {
    return fail("markerSigmaMm must be within (0, 1000] mm");
  }
  if (!(markerStandoffMm >= 0.0 && markerStandoffMm <= 50.0)) {
    return fail("markerStandoffMm must be within [0, 50] mm");
  }
  if (fitIterations < 0 || fitIterations > 1000) return fail("fitIterations must be in [0, 1000]");
  if (!(skinningFalloffMm > 0.0 && skinningFalloffMm <= 1000.0)) {
    return fail("skinningFalloffMm must be within (0, 1000] mm");
  }
  if (!(smallComponentFraction >= 0.0 && smallComponentFraction < 1.0)) {
    return fail("smallComponentFraction must be within [0, 1)");
  }
  return true;
}

Pose restPose(const SkeletonTemplate& skeleton) {
  Pose pose;
  pose.dofValues = skeleton.restDofValues();
  return pose;
}

Envelope buildEnvelope(const SkeletonTemplate& fitted, const EnvelopeSettings& settings) {
  std::string why;
  if (!settings.isValid(&why)) throw InputError(ErrorKind::kInvalid, "", "envelope: " + why);
  if (!fitted.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, "", "envelope: skeleton " + fitted.name() + ": " + why);
  }
  if (fitted.articulationCount() == 0) {
    throw InputError(ErrorKind::kInvalid, "", "envelope: the skeleton has no articulation");
  }
  Envelope envelope;
  forwardKinematics(fitted, restPose(fitted), &envelope.bindTransforms);
  for (const Articulation& a : fitted.articulations()) envelope.jointNames.push_back(a.name);

  // Markers in the rest frame.
  std::vector<double> weights;
  for (int i = 0; i < fitted.articulationCount(); ++i) {
    for (const MarkerAttachment& marker : fitted.articulation(i).markers) {
      if (!marker.localPosition) continue;
      envelope.markerPositions.push_back(envelope.bindTransforms[i] * *marker.localPosition);
      envelope.markerLabels.push_back(marker.label);
      weights.push_back(marker.weight);
    }
  }

  auto clock = std::chrono::steady_clock::now();
  const auto lap = [&clock]() {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - clock).count();
    clock = now;
    return seconds;
  };
  std::vector<detail::BodyPrimitive> primitives =
      detail::makeBodyPrimitives(fitted, envelope.bindTransforms);
  detail::fitBodyPrimitives(envelope.markerPositions, weights, settings, &primitives);
  envelope.timings.fit = lap();
  std::vector<detail::PrimitiveShape> shapes;
  for (const detail::BodyPrimitive& primitive : primitives) {
    const detail::PrimitiveShape s = primitive.shape();
    shapes.push_back(s);
    EnvelopePrimitive summary;
    summary.segment = primitive.segment;
    summary.start = s.start;
    summary.end = s.start + s.axis;
    summary.lateral = s.lateral;
    summary.radiiStart = Eigen::Vector2d(s.radiusUStart, s.radiusVStart);
    summary.radiiEnd = Eigen::Vector2d(s.radiusUEnd, s.radiusVEnd);
    envelope.primitives.push_back(summary);
  }

  const detail::FieldGrid grid =
      detail::sampleUnionField(shapes, settings.gridMm, settings.blendMm);
  envelope.timings.sample = lap();
  const detail::TriangleMesh soup = detail::polygonise(grid);
  envelope.timings.polygonise = lap();
  if (soup.triangles.empty()) throw std::runtime_error("envelope: the body field has no surface");
  const detail::TriangleMesh mesh = detail::processMesh(soup, settings);
  if (mesh.triangles.empty()) throw std::runtime_error("envelope: mesh processing left no faces");

  envelope.timings.process = lap();
  envelope.vertices = mesh.vertices;
  envelope.triangles = mesh.triangles;
  envelope.normals = detail::vertexNormals(mesh);
  envelope.influences = skinningWeights(envelope.vertices, envelope.primitives,
                                        fitted.articulationCount(), settings.skinningFalloffMm);
  envelope.timings.skinning = lap();
  return envelope;
}

std::vector<VertexInfluences> skinningWeights(const std::vector<Eigen::Vector3f>& vertices,
                                              const std::vector<EnvelopePrimitive>& primitives,
                                              int articulationCount, double falloffMm) {
  // The primitives again as shapes, to measure how far a vertex is outside each segment.
  std::vector<detail::PrimitiveShape> shapes;
  std::vector<int> segments;
  for (const EnvelopePrimitive& p : primitives) {
    if (p.segment < 0 || p.segment >= articulationCount) continue;
    detail::PrimitiveShape s;
    s.start = p.start;
    s.axis = p.end - p.start;
    const double lengthSquared = s.axis.squaredNorm();
    s.inverseLengthSquared = lengthSquared > 1e-9 ? 1.0 / lengthSquared : 0.0;
    s.direction = lengthSquared > 1e-9 ? Eigen::Vector3d(s.axis / std::sqrt(lengthSquared))
                                       : Eigen::Vector3d::UnitY();
    s.lateral = (p.lateral - p.lateral.dot(s.direction) * s.direction).normalized();
    s.other = s.direction.cross(s.lateral);
    s.radiusUStart = p.radiiStart[0];
    s.radiusVStart = p.radiiStart[1];
    s.radiusUEnd = p.radiiEnd[0];
    s.radiusVEnd = p.radiiEnd[1];
    shapes.push_back(s);
    segments.push_back(p.segment);
  }
  std::vector<VertexInfluences> influences(vertices.size());
  std::vector<double> distance(articulationCount);
  std::vector<std::pair<double, int>> candidates;
  for (size_t v = 0; v < vertices.size(); ++v) {
    const Eigen::Vector3d x = vertices[v].cast<double>();
    std::fill(distance.begin(), distance.end(), std::numeric_limits<double>::infinity());
    for (size_t k = 0; k < shapes.size(); ++k) {
      const double outside = std::max(shapes[k].field(x), 0.0);
      distance[segments[k]] = std::min(distance[segments[k]], outside);
    }
    const double nearest = *std::min_element(distance.begin(), distance.end());
    candidates.clear();
    for (int s = 0; s < articulationCount; ++s) {
      if (std::isinf(distance[s])) continue;
      const double fall = 1.0 - (distance[s] - nearest) / falloffMm;
      if (fall <= 0.0) continue;
      const double w = fall * fall / std::pow(kSkinningDeltaMm + distance[s], 2);
      candidates.emplace_back(w, s);
    }
    VertexInfluences& influence = influences[v];
    if (candidates.empty()) {
      influence.weights[0] = 1.f;
      continue;
    }
    const size_t kept = std::min<size_t>(4, candidates.size());
    std::partial_sort(candidates.begin(), candidates.begin() + kept, candidates.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first; });
    double sum = 0.0;
    for (size_t k = 0; k < kept; ++k) sum += candidates[k].first;
    float floatSum = 0.f;
    for (size_t k = 0; k < kept; ++k) {
      influence.joints[k] = candidates[k].second;
      influence.weights[k] = static_cast<float>(candidates[k].first / sum);
      floatSum += influence.weights[k];
    }
    // Exact unit sum in single precision: the rounding goes to the largest weight.
    influence.weights[0] += 1.f - floatSum;
  }
  return influences;
}

std::vector<Eigen::Isometry3d> skinningTransforms(const Envelope& envelope,
                                                  const SkeletonTemplate& skeleton,
                                                  const Pose& pose) {
  const int n = skeleton.articulationCount();
  if (n != static_cast<int>(envelope.jointNames.size()) ||
      n != static_cast<int>(envelope.bindTransforms.size())) {
    throw InputError(ErrorKind::kInvalid, "",
                     "envelope: built on " + std::to_string(envelope.jointNames.size()) +
                         " articulations, the skeleton has " + std::to_string(n));
  }
  for (int i = 0; i < n; ++i) {
    if (skeleton.articulation(i).name != envelope.jointNames[i]) {
      throw InputError(ErrorKind::kInvalid, "",
                       "envelope: articulation " + std::to_string(i) + " is " +
                           skeleton.articulation(i).name + ", the envelope's is " +
                           envelope.jointNames[i]);
    }
  }
  if (static_cast<int>(pose.dofValues.size()) != skeleton.dofCount()) {
    throw InputError(ErrorKind::kInvalid, "",
                     "envelope: the pose has " + std::to_string(pose.dofValues.size()) +
                         " DOF values, the skeleton " + std::to_string(skeleton.dofCount()));
  }
  std::vector<Eigen::Isometry3d> transforms;
  forwardKinematics(skeleton, pose, &transforms);
  for (int i = 0; i < n; ++i) transforms[i] = transforms[i] * envelope.bindTransforms[i].inverse();
  return transforms;
}

std::vector<Eigen::Vector3f> deform(const Envelope& envelope, const SkeletonTemplate& skeleton,
                                    const Pose& pose) {
  const std::vector<Eigen::Isometry3d> transforms = skinningTransforms(envelope, skeleton, pose);
  std::vector<Eigen::Matrix<float, 3, 4>> matrices(transforms.size());
  for (size_t i = 0; i < transforms.size(); ++i) {
    matrices[i] = transforms[i].matrix().topRows<3>().cast<float>();
  }
  std::vector<Eigen::Vector3f> moved(envelope.vertices.size());
  for (size_t v = 0; v < envelope.vertices.size(); ++v) {
    const VertexInfluences& influence = envelope.influences[v];
    Eigen::Matrix<float, 3, 4> blend = Eigen::Matrix<float, 3, 4>::Zero();
    for (int k = 0; k < 4; ++k) {
      if (influence.weights[k] != 0.f)
        blend += influence.weights[k] * matrices[influence.joints[k]];
    }
    moved[v] = blend.leftCols<3>() * envelope.vertices[v] + blend.col(3);
  }
  return moved;
}

MeshTopology meshTopology(const std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<std::array<int, 3>>& triangles) {
  MeshTopology topology;
  topology.vertices = static_cast<int>(vertices.size());
  topology.faces = static_cast<int>(triangles.size());
  // Undirected edge -> (faces using it, how many traverse it low-to-high).
  std::map<std::pair<int, int>, std::pair<int, int>> edges;
  std::vector<int> parent(triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&parent](int f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  std::map<std::pair<int, int>, int> firstFace;
  for (size_t f = 0; f < triangles.size(); ++f) {
    const auto& t = triangles[f];
    const Eigen::Vector3d a = vertices[t[0]].cast<double>(), b = vertices[t[1]].cast<double>(),
                          c = vertices[t[2]].cast<double>();
    topology.signedVolume += a.dot(b.cross(c)) / 6.0;
    for (int k = 0; k < 3; ++k) {
      const int i = t[k], j = t[(k + 1) % 3];
      const std::pair<int, int> key(std::min(i, j), std::max(i, j));
      auto& entry = edges[key];
      ++entry.first;
      if (i < j) ++entry.second;
      const auto [it, inserted] = firstFace.emplace(key, static_cast<int>(f));
      if (!inserted) parent[root(static_cast<int>(f))] = root(it->second);
    }
  }
  topology.edges = static_cast<int>(edges.size());
  for (const auto& [key, entry] : edges) {
    if (entry.first == 1) ++topology.boundaryEdges;
    if (entry.first > 2) ++topology.nonManifoldEdges;
    if (entry.first == 2 && entry.second != 1) ++topology.inconsistentEdges;
  }
  for (size_t f = 0; f < triangles.size(); ++f) {
    if (root(static_cast<int>(f)) == static_cast<int>(f)) ++topology.components;
  }
  topology.eulerCharacteristic = topology.vertices - topology.edges + topology.faces;
  return topology;
}

}  // namespace skelfit::envelope
