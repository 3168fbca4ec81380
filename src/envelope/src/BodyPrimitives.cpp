// Body primitives: where they go, their anthropometric priors and their fit to the markers.

#include <Eigen/Cholesky>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include "EnvelopeInternal.h"

namespace skelfit::envelope::detail {
namespace {

// The template's conventions (humanoid.json): Y up, Z forward, X to the actor's left.
// (Functions, not globals: usable from any static initialiser.)
Eigen::Vector3d left() { return Eigen::Vector3d::UnitX(); }
Eigen::Vector3d up() { return Eigen::Vector3d::UnitY(); }
Eigen::Vector3d forward() { return Eigen::Vector3d::UnitZ(); }

// Body parts, recognised from BVH-style articulation names, each with its proportions.
enum class BodyPart {
  kPelvis,
  kAbdomen,
  kThorax,
  kNeck,
  kHead,
  kClavicle,
  kUpperArm,
  kForearm,
  kHand,
  kThigh,
  kShank,
  kFoot,
  kToes,
  kGeneric,
};

bool contains(const std::string& text, const char* word) {
  return text.find(word) != std::string::npos;
}

BodyPart classify(const std::string& name, bool isRoot, bool isHub) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (isRoot || contains(n, "hip") || contains(n, "pelvis")) return BodyPart::kPelvis;
  if (contains(n, "spine") || contains(n, "chest") || contains(n, "thorax")) {
    return isHub ? BodyPart::kThorax : BodyPart::kAbdomen;
  }
  if (contains(n, "neck")) return BodyPart::kNeck;
  if (contains(n, "head")) return BodyPart::kHead;
  if (contains(n, "shoulder") || contains(n, "clavicle") || contains(n, "collar")) {
    return BodyPart::kClavicle;
  }
  if (contains(n, "forearm") || contains(n, "lowerarm")) return BodyPart::kForearm;
  if (contains(n, "arm")) return BodyPart::kUpperArm;
  if (contains(n, "hand") || contains(n, "wrist")) return BodyPart::kHand;
  if (contains(n, "upleg") || contains(n, "thigh")) return BodyPart::kThigh;
  if (contains(n, "toe")) return BodyPart::kToes;
  if (contains(n, "foot") || contains(n, "ankle")) return BodyPart::kFoot;
  if (contains(n, "leg") || contains(n, "shin") || contains(n, "calf")) return BodyPart::kShank;
  return BodyPart::kGeneric;
}

// Proportions of a part relative to its reference length L (the bone length; for the pelvis the
// largest distance of a hip joint from the axis; for the abdomen's cross-section, the pelvis's
// times kAbdomenPerHipSpread). Radii (u lateral or, for arms, vertical; v the other cross-section
// axis, forward or up), axis offsets along v and axis extensions, start then end. Values for an
// adult from standard anthropometric tables (segment breadths, depths and circumferences over
// segment lengths), rounded; they only matter where no marker decides.
struct Proportions {
  double radiusUStart, radiusVStart, radiusUEnd, radiusVEnd;
  double offsetVStart, offsetVEnd;
  double extensionStart, extensionEnd;
};

Proportions proportionsOf(BodyPart part) {
  switch (part) {
    case BodyPart::kPelvis:  // hip breadth ~1.6 x hip-joint half spread, depth ~1.15 x
      return {1.6, 1.15, 1.6, 1.15, 0.2, 0.2, -0.6, 0.0};
    case BodyPart::kAbdomen:  // waist: half breadth 0.78 L, half depth 0.55 L, spine at the back
      return {0.78, 0.55, 0.78, 0.55, 0.1, 0.1, -0.4, -0.4};
    case BodyPart::kThorax:  // chest half breadth 0.5 L, depth 0.4 to 0.33 L; top ends at C7
      return {0.5, 0.4, 0.5, 0.33, 0.1, 0.1, -0.2, -0.35};
    case BodyPart::kNeck:  // neck circumference ~ 3.5 x bone length
      return {0.55, 0.55, 0.55, 0.55, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kHead:  // an ellipsoid around mid-bone: breadth ~1.0 L, length ~1.3 L
      return {0.5, 0.65, 0.5, 0.65, 0.1, 0.1, -0.45, -0.45};
    case BodyPart::kClavicle:  // shoulder girdle, thickening toward the acromion
      return {0.25, 0.25, 0.33, 0.33, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kUpperArm:  // arm circumference ~ 1.1 L at the top, 0.8 L at the elbow
      return {0.17, 0.17, 0.13, 0.13, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kForearm:  // wrist: thickness 0.09 L (u, vertical in T-pose), breadth 0.14 L
      return {0.16, 0.16, 0.09, 0.14, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kHand:  // palm thickness 0.12 L, breadth 0.25 L, fingers thinner
      return {0.12, 0.25, 0.08, 0.2, 0.0, 0.0, 0.0, -0.15};
    case BodyPart::kThigh:  // thigh circumference ~ 1.25 L at the top, 0.75 L at the knee
      return {0.2, 0.2, 0.12, 0.12, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kShank:  // calf ~ 0.8 L circumference, ankle ~ 0.55 L
      return {0.13, 0.13, 0.085, 0.085, 0.0, 0.0, 0.0, 0.0};
    case BodyPart::kFoot:  // heel behind and below the ankle, forefoot broad and flat
      return {0.22, 0.33, 0.3, 0.17, -0.2, 0.0, 0.45, 0.0};
    case BodyPart::kToes:  // toes: breadth 0.9 L, thickness 0.4 L
      return {0.9, 0.4, 0.9, 0.4, 0.0, 0.0, 0.0, -0.2};
    case BodyPart::kGeneric:
      break;
  }
  return {0.15, 0.15, 0.15, 0.15, 0.0, 0.0, 0.0, 0.0};
}

// Prior spreads: radii within ~35 % (log scale), offsets and extensions ~10 % of L.
constexpr double kLogRadiusSigma = 0.35;
constexpr double kOffsetSigma = 0.08;
constexpr double kExtensionSigma = 0.1;
// Spread of the taper (log of the end radius over the start radius) around the prior's: the
// fit does not trade a short primitive's shape for a cone.
constexpr double kTaperSigma = 0.15;
// Spread of an ellipsoid's cross-section aspect (log of its V radius over its U radius) around
// the prior's, and of its axis' offset (a share of the bone).
constexpr double kAspectSigma = 0.15;
constexpr double kEllipsoidOffsetSigma = 0.25;
// A segment without a bone (a leaf without end site) is a ball of this radius, mm.
constexpr double kPointRadiusMm = 30.0;
// The abdomen's cross-section scales with the pelvis, not with its own bone: the lumbar segment
// carries no marker, and a fit places its length loosely between two ball joints (HDM05 actor
// bd's came out 255 mm against the template's 180 mm, and its waist, from 0.78 of that, 378 mm
// broad and 312 mm deep; 296 x 227 mm this way). Its reference length for the cross-section is
// the hip joints' spread around the pelvis's axis times this, the humanoid template's ratio
// (lumbar bone 180 mm over a spread of 88 mm), so that the template's abdomen is as before.
constexpr double kAbdomenPerHipSpread = 180.0 / 88.0;

Eigen::Vector3d perpendicularTo(const Eigen::Vector3d& direction, const Eigen::Vector3d& axis) {
  return (axis - axis.dot(direction) * direction).normalized();
}

}  // namespace

double PrimitiveShape::field(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d fromStart = x - start;
  double t = fromStart.dot(axis) * inverseLengthSquared;
  t = std::clamp(t, 0.0, 1.0);
  const Eigen::Vector3d q = fromStart - t * axis;
  const double ru = radiusUStart + t * (radiusUEnd - radiusUStart);
  const double rv = radiusVStart + t * (radiusVEnd - radiusVStart);
  const double rd = 0.5 * (ru + rv);
  const double xu = q.dot(lateral) / ru, xv = q.dot(other) / rv, xd = q.dot(direction) / rd;
  const double k0 = std::sqrt(xu * xu + xv * xv + xd * xd);
  const double k1 = std::sqrt(xu * xu / (ru * ru) + xv * xv / (rv * rv) + xd * xd / (rd * rd));
  if (k1 < 1e-12) return -std::min(ru, rv);
  return k0 * (k0 - 1.0) / k1;
}

PrimitiveShape BodyPrimitive::shapeFor(const PrimitiveParameters& theta) const {
  PrimitiveShape s;
  const double boneLength = (boneEnd - boneStart).norm();
  // Extensions may shorten the axis, but never past its midpoint.
  const double extensionStart = std::max(theta[kExtensionStart], -0.45 * boneLength);
  const double extensionEnd = std::max(theta[kExtensionEnd], -0.45 * boneLength);
  double offsetStart = theta[kOffsetVStart], offsetEnd = theta[kOffsetVEnd];
  // An ellipsoid's short axis would turn with any difference of its two offsets, its
  // cross-section and caps with it: it moves by their mean and keeps the bone's direction.
  if (ellipsoid) offsetStart = offsetEnd = 0.5 * (offsetStart + offsetEnd);
  s.start = boneStart - extensionStart * direction + offsetStart * other;
  const Eigen::Vector3d end = boneEnd + extensionEnd * direction + offsetEnd * other;
  s.axis = end - s.start;
  const double lengthSquared = s.axis.squaredNorm();
  s.inverseLengthSquared = lengthSquared > 1e-9 ? 1.0 / lengthSquared : 0.0;
  s.direction =
      lengthSquared > 1e-9 ? Eigen::Vector3d(s.axis / std::sqrt(lengthSquared)) : direction;
  s.lateral = perpendicularTo(s.direction, lateral);
  s.other = s.direction.cross(s.lateral);
  if (s.other.dot(other) < 0) s.other = -s.other;
  s.radiusUStart = std::exp(theta[kLogRadiusUStart]);
  s.radiusVStart = std::exp(theta[kLogRadiusVStart]);
  s.radiusUEnd = std::exp(theta[kLogRadiusUEnd]);
  s.radiusVEnd = std::exp(theta[kLogRadiusVEnd]);
  const double reach = std::max({s.radiusUStart, s.radiusVStart, s.radiusUEnd, s.radiusVEnd});
  s.boxMin = s.start.cwiseMin(end).array() - reach;
  s.boxMax = s.start.cwiseMax(end).array() + reach;
  return s;
}

std::vector<BodyPrimitive> makeBodyPrimitives(const SkeletonTemplate& skeleton,
                                              const std::vector<Eigen::Isometry3d>& segmentToRest) {
  std::vector<BodyPrimitive> primitives;
  const int n = skeleton.articulationCount();
  double hipSpread = 0.0;  // the pelvis's reference length
  for (int i = 0; i < n; ++i) {
    const Articulation& articulation = skeleton.articulation(i);
    const Eigen::Vector3d joint = segmentToRest[i].translation();
    const std::vector<int> children = skeleton.children(i);
    BodyPrimitive primitive;
    primitive.segment = i;
    primitive.boneStart = joint;
    // The axis: the only child, else the child continuing the chain (most aligned with the bone
    // coming into this joint; for the root, with the template's up axis), else the end site.
    double referenceLength = 0.0;
    if (!children.empty()) {
      Eigen::Vector3d incoming = up();
      if (articulation.parent >= 0) {
        const Eigen::Vector3d bone = joint - segmentToRest[articulation.parent].translation();
        if (bone.norm() > 1e-6) incoming = bone.normalized();
      }
      int best = children.front();
      double bestCosine = -2.0;
      for (int c : children) {
        const Eigen::Vector3d bone = segmentToRest[c].translation() - joint;
        const double cosine = bone.norm() > 1e-6 ? bone.normalized().dot(incoming) : -1.0;
        if (cosine > bestCosine) {
          bestCosine = cosine;
          best = c;
        }
      }
      primitive.boneEnd = segmentToRest[best].translation();
    } else if (articulation.endSite) {
      primitive.boneEnd = segmentToRest[i] * (articulation.lengthScale * *articulation.endSite);
    } else {
      primitive.boneEnd = joint;
    }
    const Eigen::Vector3d bone = primitive.boneEnd - primitive.boneStart;
    const double boneLength = bone.norm();
    primitive.direction = boneLength > 1e-6 ? Eigen::Vector3d(bone / boneLength) : up();
    const Eigen::Vector3d& d = primitive.direction;
    primitive.lateral =
        std::abs(d.dot(left())) < 0.8 ? perpendicularTo(d, left()) : perpendicularTo(d, up());
    primitive.other = d.cross(primitive.lateral);
    if (primitive.other.dot(up() + forward()) < 0) primitive.other = -primitive.other;

    const BodyPart part = classify(articulation.name, articulation.parent<0, children.size()> 1);
    referenceLength = boneLength;
    if (part == BodyPart::kPelvis) {
      // The pelvis scales with the spread of the joints it carries around its axis.
      double spread = 0.0;
      for (int c : children) {
        const Eigen::Vector3d r = segmentToRest[c].translation() - joint;
        spread = std::max(spread, (r - r.dot(d) * d).norm());
      }
      if (spread > 1e-6) referenceLength = spread;
      if (hipSpread == 0.0) hipSpread = spread;
    }
    // Radii and the axis' offset scale with `cross`, the extensions along the bone with the bone.
    double cross = referenceLength;
    if (part == BodyPart::kAbdomen && hipSpread > 1e-6) cross = kAbdomenPerHipSpread * hipSpread;
    const Proportions p = proportionsOf(part);
    PrimitiveParameters& prior = primitive.prior;
    PrimitiveParameters& sigma = primitive.priorSigma;
    if (referenceLength < 1e-6) {
      prior.setZero();
      prior.head<4>().setConstant(std::log(kPointRadiusMm));
      sigma.head<4>().setConstant(kLogRadiusSigma);
      sigma.tail<4>().setConstant(0.1 * kPointRadiusMm);
    } else {
      const double l = referenceLength, c = cross;
      prior << std::log(p.radiusUStart * c), std::log(p.radiusVStart * c),
          std::log(p.radiusUEnd * c), std::log(p.radiusVEnd * c), p.offsetVStart * c,
          p.offsetVEnd * c, p.extensionStart * l, p.extensionEnd * l;
      // The head is an ellipsoid. The abdomen's axis is short too, but its two offsets may lean
      // it and its cross-section is the pelvis's, not held to an aspect.
      primitive.ellipsoid = part == BodyPart::kHead;
      const double offsetSigma = primitive.ellipsoid ? kEllipsoidOffsetSigma : kOffsetSigma;
      sigma << kLogRadiusSigma, kLogRadiusSigma, kLogRadiusSigma, kLogRadiusSigma, offsetSigma * c,
          offsetSigma * c, kExtensionSigma * l, kExtensionSigma * l;
    }
    primitive.parameters = prior;
    primitives.push_back(primitive);
  }
  return primitives;
}

double unionField(const std::vector<PrimitiveShape>& shapes, const Eigen::Vector3d& x,
                  double blend) {
  double value = std::numeric_limits<double>::infinity();
  for (const PrimitiveShape& s : shapes) {
    const double f = s.field(x);
    value = std::isinf(value) ? f : smoothMin(value, f, blend);
  }
  return value;
}

namespace {

// Residuals on the difference of two log radii against the prior's: the taper (each radius at
// the end against the same at the start, kTaperSigma) and, for an ellipsoid (the head's), the
// cross-section's aspect (V against U at either end, kAspectSigma).
struct RadiusPair {
  int a, b;
  double sigma;
  bool aspect;  // an ellipsoid's only
};
constexpr std::array<RadiusPair, 4> kRadiusPairs{
    {{kLogRadiusUEnd, kLogRadiusUStart, kTaperSigma, false},
     {kLogRadiusVEnd, kLogRadiusVStart, kTaperSigma, false},
     {kLogRadiusVStart, kLogRadiusUStart, kAspectSigma, true},
     {kLogRadiusVEnd, kLogRadiusUEnd, kAspectSigma, true}}};

// Whether the pair's residual holds the primitive (an aspect pair holds an ellipsoid only).
bool holds(const RadiusPair& pair, const BodyPrimitive& primitive) {
  return !pair.aspect || primitive.ellipsoid;
}

double pairResidual(const BodyPrimitive& primitive, const RadiusPair& pair) {
  const double difference = primitive.parameters[pair.a] - primitive.parameters[pair.b];
  const double priorDifference = primitive.prior[pair.a] - primitive.prior[pair.b];
  return (difference - priorDifference) / pair.sigma;
}

}  // namespace

void fitBodyPrimitives(const std::vector<Eigen::Vector3d>& markers,
                       const std::vector<double>& weights, const EnvelopeSettings& settings,
                       std::vector<BodyPrimitive>* primitives) {
  const int primitiveCount = static_cast<int>(primitives->size());
  const int parameterCount = primitiveCount * kPrimitiveParameters;
  const int markerCount = static_cast<int>(markers.size());
  if (markerCount == 0 || settings.fitIterations <= 0 || parameterCount == 0) return;

  std::vector<PrimitiveShape> shapes(primitiveCount);
  for (int p = 0; p < primitiveCount; ++p) shapes[p] = (*primitives)[p].shape();
  std::vector<double> markerScale(markerCount);
  for (int j = 0; j < markerCount; ++j) {
    markerScale[j] = std::sqrt(std::max(weights[j], 0.0)) / settings.markerSigmaMm;
  }

  // Residuals: markers first (scaled field values), then the priors.
  // Marker j's: its distance off the skin beyond its standoff, scaled.
  const auto markerResidual = [&](int j) {
    return markerScale[j] *
           (unionField(shapes, markers[j], settings.blendMm) - settings.markerStandoffMm);
  };
  const auto markerResiduals = [&](Eigen::VectorXd* r) {
    r->resize(markerCount);
    for (int j = 0; j < markerCount; ++j) (*r)[j] = markerResidual(j);
  };
  const auto cost = [&]() {
    Eigen::VectorXd r;
    markerResiduals(&r);
    double c = r.squaredNorm();
    for (const BodyPrimitive& primitive : *primitives) {
      c += ((primitive.parameters - primitive.prior).cwiseQuotient(primitive.priorSigma))
               .squaredNorm();
      for (const RadiusPair& pair : kRadiusPairs) {
        if (holds(pair, primitive)) c += std::pow(pairResidual(primitive, pair), 2);
      }
    }
    return c;
  };

  double lambda = 1e-3;
  double currentCost = cost();
  Eigen::MatrixXd jacobian(markerCount, parameterCount);
  for (int iteration = 0; iteration < settings.fitIterations; ++iteration) {
    // Forward-difference Jacobian of the marker residuals, one primitive at a time (a parameter
    // only moves its own primitive's shape).
    Eigen::VectorXd r0;
    markerResiduals(&r0);
    for (int p = 0; p < primitiveCount; ++p) {
      BodyPrimitive& primitive = (*primitives)[p];
      const PrimitiveShape saved = shapes[p];
      for (int k = 0; k < kPrimitiveParameters; ++k) {
        const double step = k < 4 ? 1e-4 : 1e-3;
        PrimitiveParameters theta = primitive.parameters;
        theta[k] += step;
        shapes[p] = primitive.shapeFor(theta);
        for (int j = 0; j < markerCount; ++j) {
          jacobian(j, p * kPrimitiveParameters + k) = (markerResidual(j) - r0[j]) / step;
        }
      }
      shapes[p] = saved;
    }
    // Normal equations with the (diagonal) prior terms.
    Eigen::MatrixXd normal = jacobian.transpose() * jacobian;
    Eigen::VectorXd gradient = jacobian.transpose() * r0;
    for (int p = 0; p < primitiveCount; ++p) {
      const BodyPrimitive& primitive = (*primitives)[p];
      for (int k = 0; k < kPrimitiveParameters; ++k) {
        const int index = p * kPrimitiveParameters + k;
        const double s = 1.0 / primitive.priorSigma[k];
        normal(index, index) += s * s;
        gradient[index] += s * s * (primitive.parameters[k] - primitive.prior[k]);
      }
    }
    for (int p = 0; p < primitiveCount; ++p) {
      const BodyPrimitive& primitive = (*primitives)[p];
      for (const RadiusPair& pair : kRadiusPairs) {
        if (!holds(pair, primitive)) continue;
        const int a = p * kPrimitiveParameters + pair.a, b = p * kPrimitiveParameters + pair.b;
        const double r = pairResidual(primitive, pair), s = 1.0 / pair.sigma;
        normal(a, a) += s * s;
        normal(b, b) += s * s;
        normal(a, b) -= s * s;
        normal(b, a) -= s * s;
        gradient[a] += s * r;
        gradient[b] -= s * r;
      }
    }
    bool improved = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      Eigen::MatrixXd damped = normal;
      damped.diagonal() += lambda * normal.diagonal();
      const Eigen::VectorXd delta = damped.ldlt().solve(-gradient);
      std::vector<PrimitiveParameters> saved(primitiveCount);
      for (int p = 0; p < primitiveCount; ++p) {
        BodyPrimitive& primitive = (*primitives)[p];
        saved[p] = primitive.parameters;
        primitive.parameters += delta.segment<kPrimitiveParameters>(p * kPrimitiveParameters);
        shapes[p] = primitive.shape();
      }
      const double newCost = cost();
      if (newCost < currentCost) {
        improved = true;
        const double relative = (currentCost - newCost) / std::max(currentCost, 1e-12);
        currentCost = newCost;
        lambda = std::max(lambda * 0.3, 1e-7);
        if (relative < 1e-6) iteration = settings.fitIterations;
      } else {
        for (int p = 0; p < primitiveCount; ++p) {
          (*primitives)[p].parameters = saved[p];
          shapes[p] = (*primitives)[p].shape();
        }
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
}

}  // namespace skelfit::envelope::detail
