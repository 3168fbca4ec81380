#pragma once
// The envelope: a closed skin mesh over a fitted skeleton, rigged for linear-blend skinning
// (the paper's Fig. 17, "body obtained by covering the obtained skeleton").
//
// Shape. Every segment s of the skeleton in its rest pose carries one volume primitive P_s: a
// tapered capsule with an elliptic cross-section around an axis A_s B_s that follows the bone
// (from the joint to its child joint or end site; for a segment with several children, to the
// child that continues the chain). With c(t) = A + t (B - A) the axis point nearest to x
// (t clamped to [0, 1]) and (x_u, x_v, x_d) the coordinates of x - c(t) in the primitive's frame
// (u lateral, v the other cross-section axis, d along the axis), the primitive's field is the
// ellipsoid distance estimate
//
//   k0 = |(x_u / r_u, x_v / r_v, x_d / r_d)|,  k1 = |(x_u / r_u^2, x_v / r_v^2, x_d / r_d^2)|,
//   f_s(x) = k0 (k0 - 1) / k1,
//
// with radii r_u(t), r_v(t) interpolated linearly between the two ends and r_d = (r_u + r_v)/2
// (the end caps). f_s < 0 inside, and |f_s| is close to the euclidean distance near the surface.
// The body is the smooth union
//
//   F = smin_k(f_1, ..., f_n),  smin_k(a, b) = min(a, b) - h^2 k / 4,  h = max(k - |a - b|, 0) / k
//
// (a blend of radius k), and the skin is the zero level set of F.
//
// Fit. Each primitive has 8 parameters: log radii at both ends (4), axis offsets along v at both
// ends (2) and extensions of the axis beyond A and B (2). Their priors are anthropometric
// proportions of the bone length (BodyPrimitives.cpp documents them). A marker's centre stands
// s_m off the skin (EnvelopeSettings::markerStandoffMm, its radius and base), so with m_j the
// rest-pose position of marker j and w_j its attachment weight, the parameters minimise
//
//   sum_j w_j ((F(m_j) - s_m) / sigma_m)^2 + sum_p ((theta_p - prior_p) / sigma_p)^2
//
// by Levenberg-Marquardt: markers decide where they are, the proportions everywhere else.
//
// Mesh. F is sampled on a grid, polygonised (flying edges), kept as its largest component,
// smoothed (Taubin lambda/mu, which does not shrink), decimated with quadric error metrics to the
// face budget and oriented outward. The result is a closed, oriented 2-manifold.
//
// Skinning. A vertex x is bound to segment s with the weight
//
//   w_s ~ (1 / (delta + max(f_s(x), 0)))^2 * max(0, 1 - (max(f_s(x), 0) - d_min) / falloff)^2
//
// (d_min: the smallest max(f_s, 0) over segments), the 4 largest kept and normalised to sum 1.
// A pose moves it as v' = sum_s w_s T_s(pose) T_s(rest)^-1 v (forwardKinematics).

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::envelope {

/// How buildEnvelope makes the envelope.
struct EnvelopeSettings {
  /// Largest number of triangles of the final mesh.
  int faceBudget = 20000;
  /// Edge of the sampling grid cells, mm.
  double gridMm = 10.0;
  /// Taubin smoothing iterations (each a lambda and a mu step); 0 disables smoothing.
  int smoothingIterations = 5;
  /// Blend radius k of the smooth union of the primitives, mm.
  double blendMm = 25.0;
  /// Distance scale sigma_m of a marker off the skin in the fit, mm.
  double markerSigmaMm = 3.0;
  /// How far a marker's centre stands off the skin under it, mm: a 14 mm marker on a 2 mm base
  /// (0: the skin through the markers' centres).
  double markerStandoffMm = 9.0;
  /// Levenberg-Marquardt iterations of the primitive fit; 0 keeps the anthropometric priors.
  int fitIterations = 30;
  /// Skinning: beyond this distance (mm) past the nearest segment a segment has no influence.
  double skinningFalloffMm = 60.0;
  /// Components of the polygonised surface smaller than this share of the faces are dropped.
  double smallComponentFraction = 0.01;

  /// True when every setting is usable; otherwise false and, when why is set, the reason.
  bool isValid(std::string* why) const;
};

/// Up to 4 segment influences of one vertex: articulation indices and weights summing to 1.
/// Unused slots have weight 0 (and joint 0).
struct VertexInfluences {
  std::array<int, 4> joints{0, 0, 0, 0};
  std::array<float, 4> weights{0.f, 0.f, 0.f, 0.f};
};

/// One fitted primitive, in the skeleton's rest frame (mm); for inspection and drawing.
struct EnvelopePrimitive {
  int segment = -1;            ///< articulation index
  Eigen::Vector3d start;       ///< axis end A
  Eigen::Vector3d end;         ///< axis end B
  Eigen::Vector3d lateral;     ///< unit u, perpendicular to the axis
  Eigen::Vector2d radiiStart;  ///< (r_u, r_v) at A
  Eigen::Vector2d radiiEnd;    ///< (r_u, r_v) at B
};

/// A rigged skin mesh in the rest pose of the skeleton it was built on. Coordinates are those of
/// forwardKinematics for the rest pose (root at the origin, identity root orientation): the
/// template's frame (humanoid: Y up, Z forward, X to the actor's left), mm.
struct Envelope {
  std::vector<Eigen::Vector3f> vertices;      ///< rest positions, mm
  std::vector<Eigen::Vector3f> normals;       ///< unit outward vertex normals
  std::vector<std::array<int, 3>> triangles;  ///< counter-clockwise seen from outside
  std::vector<VertexInfluences> influences;   ///< per vertex
  /// Rest (bind) transforms T_s(rest) of every articulation, segment frame to rest frame, mm.
  std::vector<Eigen::Isometry3d> bindTransforms;
  /// Articulation names, to check that a skeleton given later is the one bound.
  std::vector<std::string> jointNames;
  std::vector<EnvelopePrimitive> primitives;
  /// Rest-pose marker positions the primitives were fitted to, mm, and their labels.
  std::vector<Eigen::Vector3d> markerPositions;
  std::vector<std::string> markerLabels;
  /// Wall-clock seconds spent in each stage of buildEnvelope.
  struct Timings {
    double fit = 0, sample = 0, polygonise = 0, process = 0, skinning = 0;
  } timings;
};

/// The rest pose of a skeleton: root at the origin, identity orientation, rest DOF values.
Pose restPose(const SkeletonTemplate& skeleton);

/// Builds the envelope of a fitted skeleton (length scales and marker local positions set) in
/// its rest pose. Markers without a local position are ignored. Throws InputError (kInvalid)
/// for invalid settings, an invalid skeleton or a sampling grid beyond 120 M samples (too fine
/// for the body's size), and std::runtime_error when no surface results.
Envelope buildEnvelope(const SkeletonTemplate& fitted, const EnvelopeSettings& settings = {});

/// Computes the skinning weights of vertices in the rest frame (used by buildEnvelope).
std::vector<VertexInfluences> skinningWeights(const std::vector<Eigen::Vector3f>& vertices,
                                              const std::vector<EnvelopePrimitive>& primitives,
                                              int articulationCount, double falloffMm);

/// Segment transforms of a pose relative to the bind pose: T_s(pose) T_s(rest)^-1.
/// Throws InputError (kInvalid) when the skeleton is not the one the envelope was built on or
/// the pose has the wrong number of DOFs.
std::vector<Eigen::Isometry3d> skinningTransforms(const Envelope& envelope,
                                                  const SkeletonTemplate& skeleton,
                                                  const Pose& pose);

/// The envelope's vertices moved by linear-blend skinning to a pose (lab coordinates of the
/// pose, mm). deform(envelope, skeleton, restPose(skeleton)) returns the rest vertices.
std::vector<Eigen::Vector3f> deform(const Envelope& envelope, const SkeletonTemplate& skeleton,
                                    const Pose& pose);

/// Topology summary of a triangle mesh.
struct MeshTopology {
  int vertices = 0;
  int edges = 0;
  int faces = 0;
  int boundaryEdges = 0;        ///< edges with one face
  int nonManifoldEdges = 0;     ///< edges with more than two faces
  int inconsistentEdges = 0;    ///< interior edges traversed the same way by both faces
  int components = 0;           ///< face-connected components
  int eulerCharacteristic = 0;  ///< V - E + F
  double signedVolume = 0.0;    ///< mm^3, > 0 for outward orientation
};

/// Counts the topology of a triangle mesh.
MeshTopology meshTopology(const std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<std::array<int, 3>>& triangles);

}  // namespace skelfit::envelope
