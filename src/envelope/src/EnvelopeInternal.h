#pragma once
// Internals of the envelope: body primitives and their fit, field sampling, polygonisation and
// mesh processing. The math is stated in skelfit/envelope/Envelope.h.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/envelope/Envelope.h"

namespace skelfit::envelope::detail {

/// Number of fitted parameters of a primitive.
constexpr int kPrimitiveParameters = 8;

/// Indices into a primitive's parameter vector.
enum PrimitiveParameter {
  kLogRadiusUStart,
  kLogRadiusVStart,
  kLogRadiusUEnd,
  kLogRadiusVEnd,
  kOffsetVStart,
  kOffsetVEnd,
  kExtensionStart,
  kExtensionEnd,
};

using PrimitiveParameters = Eigen::Matrix<double, kPrimitiveParameters, 1>;

/// A primitive's geometry, evaluated from its parameters.
struct PrimitiveShape {
  Eigen::Vector3d start, axis;                ///< A and B - A
  double inverseLengthSquared = 0.0;          ///< 1 / |B - A|^2, 0 for a point
  Eigen::Vector3d direction, lateral, other;  ///< d, u, v (orthonormal)
  double radiusUStart = 1, radiusVStart = 1, radiusUEnd = 1, radiusVEnd = 1;
  Eigen::Vector3d boxMin = Eigen::Vector3d::Zero();  ///< axis-aligned box holding the primitive
  Eigen::Vector3d boxMax = Eigen::Vector3d::Zero();

  /// f(x) of Envelope.h: negative inside, close to the signed distance near the surface (mm).
  double field(const Eigen::Vector3d& x) const;
};

/// A segment's primitive: its bone, frame, parameters and priors.
struct BodyPrimitive {
  int segment = -1;
  Eigen::Vector3d boneStart, boneEnd;         ///< a, b in the rest frame, mm
  Eigen::Vector3d direction, lateral, other;  ///< d, u, v of the bone
  PrimitiveParameters parameters, prior, priorSigma;
  /// An ellipsoid around mid-bone (the head's): its axis keeps the bone's direction and its
  /// cross-section the prior's aspect within a spread (a ring of markers around it fits a narrow
  /// and deep one as well as a round one).
  bool ellipsoid = false;

  PrimitiveShape shape() const { return shapeFor(parameters); }
  PrimitiveShape shapeFor(const PrimitiveParameters& theta) const;
};

/// One primitive per segment of the skeleton in the rest pose (segmentToRest from
/// forwardKinematics of restPose), with anthropometric priors; parameters start at the priors.
std::vector<BodyPrimitive> makeBodyPrimitives(const SkeletonTemplate& skeleton,
                                              const std::vector<Eigen::Isometry3d>& segmentToRest);

/// Smooth minimum of two field values with blend radius k.
inline double smoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

/// F(x): the smooth union of the shapes.
double unionField(const std::vector<PrimitiveShape>& shapes, const Eigen::Vector3d& x,
                  double blend);

/// Fits the primitives' parameters to markers lying on the skin (Envelope.h: Fit).
void fitBodyPrimitives(const std::vector<Eigen::Vector3d>& markers,
                       const std::vector<double>& weights, const EnvelopeSettings& settings,
                       std::vector<BodyPrimitive>* primitives);

/// A scalar field sampled on a regular grid, x fastest.
struct FieldGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double spacing = 1.0;
  std::array<int, 3> size{0, 0, 0};
  std::vector<float> values;
};

/// Samples the smooth union of the shapes over a grid covering them with a margin; no sample is
/// exactly 0.
FieldGrid sampleUnionField(const std::vector<PrimitiveShape>& shapes, double spacing, double blend);

/// A triangle soup or mesh.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<int, 3>> triangles;
};

/// Zero level set of the grid as triangles with shared vertices (VTK flying edges).
TriangleMesh polygonise(const FieldGrid& grid);

/// Orients outward, keeps components of at least minFraction of the faces, removes degenerate
/// faces, smooths and decimates to the face budget (OpenMesh).
TriangleMesh processMesh(const TriangleMesh& soup, const EnvelopeSettings& settings);

/// Area-weighted unit vertex normals.
std::vector<Eigen::Vector3f> vertexNormals(const TriangleMesh& mesh);

}  // namespace skelfit::envelope::detail
