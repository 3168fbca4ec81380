#include "GlobalModel.h"

#include <algorithm>
#include <cmath>

#include "skelfit/solver/PoseSolver.h"

namespace skelfit::global {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

namespace {

Eigen::Quaterniond quaternionAt(const double* q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }

void storeQuaternion(const Eigen::Quaterniond& q, double* out) {
  out[0] = q.w();
  out[1] = q.x();
  out[2] = q.y();
  out[3] = q.z();
}

// exp of a rotation vector as a quaternion.
Eigen::Quaterniond quaternionExp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

Eigen::Vector3d quaternionLog(Eigen::Quaterniond q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  return 2.0 * std::atan2(s, q.w()) * q.vec() / s;
}

// The mirror partner of the root's child `articulation` when both are the root's children (the
// hips, whose midpoint and axis are the pelvis frame's origin and lateral axis), else -1.
int rootSymmetricPartner(const SkeletonTemplate& skeleton, int articulation) {
  const Articulation& a = skeleton.articulation(articulation);
  if (a.parent < 0 || skeleton.articulation(a.parent).parent >= 0 || a.symmetricWith.empty()) {
    return -1;
  }
  const int m = skeleton.find(a.symmetricWith);
  return m >= 0 && skeleton.articulation(m).parent == a.parent ? m : -1;
}

}  // namespace

PoseLayout::PoseLayout(const SkeletonTemplate& skeleton) {
  articulationCount = skeleton.articulationCount();
  dofOffset.resize(articulationCount);
  ambient.assign(articulationCount, -1);
  tangent.assign(articulationCount, -1);
  ball.assign(articulationCount, 0);
  angles.assign(articulationCount, 0);
  chain.resize(articulationCount);
  int dofs = 0;
  for (int i = 0; i < articulationCount; ++i) {
    const Articulation& a = skeleton.articulation(i);
    dofOffset[i] = dofs;
    dofs += static_cast<int>(a.dofs.size());
    for (int j = i; j >= 0; j = skeleton.articulation(j).parent) chain[i].insert(chain[i].begin(), j);
    if (a.parent < 0 || a.dofs.empty()) continue;
    if (a.dofs.size() == 3) {
      Eigen::Matrix3d basis;
      basis << a.dofs[0].axis, a.dofs[1].axis, a.dofs[2].axis;
      ball[i] = std::abs(basis.determinant()) > 0.5 ? 1 : 0;
    }
    ambient[i] = ambientSize;
    tangent[i] = tangentSize;
    if (ball[i]) {
      ambientSize += 4;
      tangentSize += 3;
    } else {
      angles[i] = static_cast<int>(a.dofs.size());
      ambientSize += angles[i];
      tangentSize += angles[i];
      angleCount += angles[i];
    }
  }
}

void PoseLayout::encode(const SkeletonTemplate& skeleton, const Pose& pose, double* x) const {
  x[0] = pose.rootPosition.x();
  x[1] = pose.rootPosition.y();
  x[2] = pose.rootPosition.z();
  storeQuaternion(pose.rootOrientation.normalized(), x + 3);
  for (int i = 0; i < articulationCount; ++i) {
    if (ambient[i] < 0) continue;
    const Articulation& a = skeleton.articulation(i);
    const double* q = pose.dofValues.data() + dofOffset[i];
    if (ball[i]) {
      const Eigen::Quaterniond r = Eigen::AngleAxisd(q[0], a.dofs[0].axis) *
                                   Eigen::AngleAxisd(q[1], a.dofs[1].axis) *
                                   Eigen::AngleAxisd(q[2], a.dofs[2].axis);
      storeQuaternion(r, x + ambient[i]);
    } else {
      for (size_t k = 0; k < a.dofs.size(); ++k) x[ambient[i] + k] = q[k];
    }
  }
}

void PoseLayout::decode(const SkeletonTemplate& skeleton, const double* x, const Pose* hint,
                        Pose* pose) const {
  pose->rootPosition = Eigen::Vector3d(x[0], x[1], x[2]);
  pose->rootOrientation = quaternionAt(x + 3).normalized();
  pose->dofValues = hint ? hint->dofValues : skeleton.restDofValues();
  if (static_cast<int>(pose->dofValues.size()) != skeleton.dofCount()) {
    pose->dofValues = skeleton.restDofValues();
  }
  const Articulation& root = skeleton.articulation(0);
  for (size_t k = 0; k < root.dofs.size(); ++k) pose->dofValues[k] = root.dofs[k].restValue;
  for (int i = 0; i < articulationCount; ++i) {
    if (ambient[i] < 0) continue;
    const Articulation& a = skeleton.articulation(i);
    double* q = pose->dofValues.data() + dofOffset[i];
    if (ball[i]) {
      const Eigen::Vector3d near(q[0], q[1], q[2]);
      const Eigen::Vector3d angles =
          decomposeRotation(quaternionAt(x + ambient[i]).normalized().toRotationMatrix(),
                            a.dofs[0].axis, a.dofs[1].axis, a.dofs[2].axis, &near);
      q[0] = angles[0];
      q[1] = angles[1];
      q[2] = angles[2];
    } else {
      for (size_t k = 0; k < a.dofs.size(); ++k) q[k] = x[ambient[i] + k];
    }
  }
}

Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const double* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix<double, 4, 3> p;
  p << -x, -y, -z,  //
      w, -z, y,     //
      z, w, -x,     //
      -y, x, w;
  return 0.5 * p;
}

bool PoseManifold::Plus(const double* x, const double* delta, double* out) const {
  for (int c = 0; c < 3; ++c) out[c] = x[c] + delta[c];
  storeQuaternion((quaternionAt(x + 3) * quaternionExp(Eigen::Vector3d(delta[3], delta[4], delta[5])))
                      .normalized(),
                  out + 3);
  for (int i = 0; i < layout_.articulationCount; ++i) {
    const int a = layout_.ambient[i];
    if (a < 0) continue;
    const int t = layout_.tangent[i];
    if (layout_.ball[i]) {
      storeQuaternion(
          (quaternionAt(x + a) * quaternionExp(Eigen::Vector3d(delta[t], delta[t + 1], delta[t + 2])))
              .normalized(),
          out + a);
    } else {
      for (int k = 0; k < layout_.angles[i]; ++k) out[a + k] = x[a + k] + delta[t + k];
    }
  }
  return true;
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
      jacobian, layout_.ambientSize, layout_.tangentSize);
  j.setZero();
  j.block<3, 3>(0, 0).setIdentity();
  j.block<4, 3>(3, 3) = quaternionPlusJacobian(x + 3);
  for (int i = 0; i < layout_.articulationCount; ++i) {
    const int a = layout_.ambient[i];
    if (a < 0) continue;
    const int t = layout_.tangent[i];
    if (layout_.ball[i]) {
      j.block<4, 3>(a, t) = quaternionPlusJacobian(x + a);
    } else {
      const int width = layout_.angles[i];
      for (int k = 0; k < width; ++k) j(a + k, t + k) = 1.0;
    }
  }
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* out) const {
  for (int c = 0; c < 3; ++c) out[c] = y[c] - x[c];
  const Eigen::Vector3d root =
      quaternionLog(quaternionAt(x + 3).conjugate() * quaternionAt(y + 3));
  out[3] = root.x();
  out[4] = root.y();
  out[5] = root.z();
  for (int i = 0; i < layout_.articulationCount; ++i) {
    const int a = layout_.ambient[i];
    if (a < 0) continue;
    const int t = layout_.tangent[i];
    if (layout_.ball[i]) {
      const Eigen::Vector3d d = quaternionLog(quaternionAt(x + a).conjugate() * quaternionAt(y + a));
      out[t] = d.x();
      out[t + 1] = d.y();
      out[t + 2] = d.z();
    } else {
      const int width = layout_.angles[i];
      for (int k = 0; k < width; ++k) out[t + k] = y[a + k] - x[a + k];
    }
  }
  return true;
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
      jacobian, layout_.tangentSize, layout_.ambientSize);
  j.setZero();
  j.block<3, 3>(0, 0).setIdentity();
  j.block<3, 4>(3, 3) = 4.0 * quaternionPlusJacobian(x + 3).transpose();
  for (int i = 0; i < layout_.articulationCount; ++i) {
    const int a = layout_.ambient[i];
    if (a < 0) continue;
    const int t = layout_.tangent[i];
    if (layout_.ball[i]) {
      j.block<3, 4>(t, a) = 4.0 * quaternionPlusJacobian(x + a).transpose();
    } else {
      const int width = layout_.angles[i];
      for (int k = 0; k < width; ++k) j(t + k, a + k) = 1.0;
    }
  }
  return true;
}

Eigen::Vector3d OffsetModel::offset(const SkeletonTemplate& skeleton, int articulation,
                                    const double* theta) const {
  const std::vector<Term>& own = terms[articulation];
  if (own.empty()) {
    const Articulation& a = skeleton.articulation(articulation);
    return a.lengthScale * a.restTranslation;
  }
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const Term& term : own) t += theta[term.parameter] * term.basis;
  return t;
}

std::vector<double> OffsetModel::parametersOf(const SkeletonTemplate& skeleton) const {
  std::vector<double> theta(count, 0.0);
  std::vector<int> uses(count, 0);
  for (int j = 0; j < skeleton.articulationCount(); ++j) {
    if (terms[j].empty()) continue;
    const Articulation& a = skeleton.articulation(j);
    const Eigen::Vector3d t = a.lengthScale * a.restTranslation;
    for (const Term& term : terms[j]) {
      // Each basis is either the rest offset itself or an axis of the parent's frame scaled by its
      // length: the projection recovers the parameter.
      theta[term.parameter] += t.dot(term.basis) / term.basis.squaredNorm();
      ++uses[term.parameter];
    }
  }
  for (int i = 0; i < count; ++i) {
    if (uses[i] > 0) theta[i] /= uses[i];
  }
  return theta;
}

void OffsetModel::apply(const double* theta, SkeletonTemplate* skeleton) const {
  for (int j = 0; j < skeleton->articulationCount(); ++j) {
    if (terms[j].empty()) continue;
    Articulation& a = skeleton->articulation(j);
    const Eigen::Vector3d t = offset(*skeleton, j, theta);
    const double rest = a.restTranslation.norm();
    const double length = t.norm();
    if (!(length > 1e-9) || !(rest > 1e-9)) continue;
    a.lengthScale = length / rest;
    a.restTranslation = t / a.lengthScale;
  }
}

std::vector<std::uint8_t> freeOffsetJoints(const SkeletonTemplate& skeleton,
                                           const std::vector<int>& markersOnSegment) {
  const int n = skeleton.articulationCount();
  std::vector<std::uint8_t> free(n, 0);
  auto boneCount = [&](int segment) {
    int count = 0;
    for (int child : skeleton.children(segment)) {
      count += skeleton.articulation(child).restTranslation.norm() > 1e-9;
    }
    return count;
  };
  auto isBall = [&](const Articulation& a) { return a.parent >= 0 && a.dofs.size() == 3; };
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    if (a.parent < 0 || a.restTranslation.norm() < 1e-9) continue;
    const Articulation& parent = skeleton.articulation(a.parent);
    // A segment with neither markers nor children (the toes): only its length is asked of it.
    if (markersOnSegment[i] == 0 && skeleton.children(i).empty()) continue;
    // The root's symmetric children fix the pelvis frame: origin between them, axis through them.
    if (rootSymmetricPartner(skeleton, i) >= 0) continue;
    if (a.dofs.size() == 1) {
      free[i] = kPlaneOffset;  // a hinge: its joint is the axis' point nearest the parent joint
      continue;
    }
    // A ball joint below a ball joint with this single bone: the bone's direction is the parent
    // frame's gauge (the child's rotation takes any turn of the parent's frame).
    if (isBall(a) && isBall(parent) && boneCount(a.parent) == 1) continue;
    free[i] = kFreeOffset;
  }
  return free;
}

std::optional<Eigen::Vector3d> parentGaugeAxis(const SkeletonTemplate& skeleton, int articulation) {
  const Articulation& a = skeleton.articulation(articulation);
  if (a.parent < 0 || a.dofs.empty() || a.dofs.size() > 2) return std::nullopt;
  const Articulation& parent = skeleton.articulation(a.parent);
  if (parent.parent < 0 || parent.dofs.empty()) return std::nullopt;
  for (int child : skeleton.children(a.parent)) {
    if (child != articulation && skeleton.articulation(child).restTranslation.norm() > 1e-9) {
      return std::nullopt;  // another bone of the parent's segment sees the parent frame's turn
    }
  }
  const Eigen::Vector3d axis = a.restRotation * a.dofs[0].axis;
  if (!(axis.norm() > 1e-9)) return std::nullopt;
  // The parent's joint takes a turn of its segment's frame about the axis when it is a ball
  // joint, or when its last DOF (the one next to the segment's frame) turns about the same axis:
  // the knee's flexion before the ankle's dorsiflexion.
  const Eigen::Vector3d last = parent.dofs.back().axis;
  if (parent.dofs.size() != 3 &&
      !(last.norm() > 1e-9 && last.normalized().cross(axis.normalized()).norm() < 1e-6)) {
    return std::nullopt;
  }
  // A turn about the bone itself moves no offset (a twist hinge along its bone): nothing to fix.
  if (axis.normalized().cross(a.restTranslation).norm() < 1e-6 * a.restTranslation.norm()) {
    return std::nullopt;
  }
  return Eigen::Vector3d(axis.normalized());
}

OffsetModel offsetModel(const SkeletonTemplate& skeleton, bool symmetric, bool freeOffsets,
                        const std::vector<int>& markersOnSegment, const AxisModel* axes) {
  const int n = skeleton.articulationCount();
  OffsetModel model;
  model.terms.resize(n);
  model.free = freeOffsets ? freeOffsetJoints(skeleton, markersOnSegment)
                           : std::vector<std::uint8_t>(n, 0);
  if (freeOffsets && axes) {
    for (const AxisModel::Axis& axis : axes->axes) {
      if (axis.hinge) model.free[axis.articulation] = kFreeOffset;
    }
  }
  // The mirror of a symmetric pair negates the lateral (x) axis of the parent's frame.
  const Eigen::Vector3d mirror(-1.0, 1.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    const Eigen::Vector3d rest = a.restTranslation;
    if (rest.norm() < 1e-9) continue;
    int shared = -1;
    if (!a.symmetricWith.empty()) {
      const int m = skeleton.find(a.symmetricWith);
      const bool mirrored =
          m >= 0 && (rest - mirror.cwiseProduct(skeleton.articulation(m).restTranslation)).norm() <
                        1e-6 * rest.norm();
      // The root's mirrored length-only pair (the hips) always shares its coefficient, so that
      // the pelvis origin stays midway between the hip centres: sliding it along their axis,
      // one hip's offset lengthened as much as the other's shortened and the pelvis's content
      // moved back, changes no marker, and was left to the priors (a zoo actor's hips came out
      // 115 and 65 mm from the origin, the truth's both 90).
      const bool rootPair = m >= 0 && rootSymmetricPartner(skeleton, i) == m &&
                            !model.free[i] && !model.free[m] && mirrored;
      if ((symmetric || rootPair) && m >= 0 && m < i && !model.terms[m].empty() &&
          model.free[m] == model.free[i] && (!model.free[i] || mirrored)) {
        shared = m;
      }
    }
    if (shared >= 0) {
      for (const OffsetModel::Term& term : model.terms[shared]) {
        OffsetModel::Term copy = term;
        copy.basis = model.free[i] ? Eigen::Vector3d(mirror.cwiseProduct(term.basis)) : rest;
        model.terms[i].push_back(copy);
      }
      continue;
    }
    const double length = rest.norm();
    // The parent frame's turn about this joint's first axis, when it is a gauge (the parent's
    // joint and this joint's first DOF take it; parentGaugeAxis): the offset keeps no component
    // across the plane of the rest direction and that axis, so that the knee lies straight below
    // the hip in the thigh's frame as in the template and the rest pose and the angles are the
    // template's kind. `along` is the rest direction normal to the axis (never zero there).
    const std::optional<Eigen::Vector3d> gauge = parentGaugeAxis(skeleton, i);
    const Eigen::Vector3d along =
        gauge ? Eigen::Vector3d((rest - *gauge * gauge->dot(rest)).normalized()) : rest;
    if (model.free[i] == kFreeOffset && gauge) {
      // Free along the bone and along the axis.
      model.terms[i].push_back({model.count++, length * along});
      model.terms[i].push_back({model.count++, length * *gauge});
    } else if (model.free[i] == kFreeOffset) {
      for (int c = 0; c < 3; ++c) {
        model.terms[i].push_back({model.count++, length * Eigen::Vector3d::Unit(c)});
      }
    } else if (model.free[i] == kPlaneOffset && gauge) {
      // In the plane normal to the hinge's axis, without the gauge: the hinge's joint on the rest
      // direction's line in that plane, at any distance.
      model.terms[i].push_back({model.count++, length * along});
    } else if (model.free[i] == kPlaneOffset) {
      // The plane through the parent joint normal to the hinge's axis (in the parent's frame):
      // the rest direction and the direction normal to it and to the axis.
      const Eigen::Vector3d axis = (a.restRotation * a.dofs[0].axis).normalized();
      Eigen::Vector3d inPlane = rest - axis * axis.dot(rest);
      if (inPlane.norm() < 1e-6 * length) inPlane = axis.unitOrthogonal();
      inPlane.normalize();
      const Eigen::Vector3d across = axis.cross(inPlane).normalized();
      model.terms[i].push_back({model.count++, length * inPlane});
      model.terms[i].push_back({model.count++, length * across});
    } else {
      model.terms[i].push_back({model.count++, rest});
    }
  }
  return model;
}

Eigen::Vector3d AxisModel::axis(int index, const double* phi) const {
  const Axis& a = axes[index];
  const double second = a.parameters > 1 ? phi[a.parameter + 1] : 0.0;
  return (a.rest + phi[a.parameter] * a.e0 + second * a.e1).normalized();
}

Eigen::Matrix<double, 3, 2> AxisModel::axisJacobian(int index, const double* phi) const {
  const Axis& a = axes[index];
  const double second = a.parameters > 1 ? phi[a.parameter + 1] : 0.0;
  const Eigen::Vector3d u = a.rest + phi[a.parameter] * a.e0 + second * a.e1;
  const double norm = u.norm();
  const Eigen::Vector3d n = u / norm;
  const Eigen::Matrix3d projector = (Eigen::Matrix3d::Identity() - n * n.transpose()) / norm;
  Eigen::Matrix<double, 3, 2> j;
  j.col(0) = projector * a.e0;
  j.col(1) = a.parameters > 1 ? Eigen::Vector3d(projector * a.e1) : Eigen::Vector3d::Zero();
  return j;
}

Eigen::Matrix<double, 3, 2> AxisModel::pointJacobian(int index, const double* phi,
                                                     const Eigen::Matrix3d& before, double angle,
                                                     const Eigen::Vector3d& w) const {
  // d(R w)/da = sin(angle) (-[w]x) + (1 - cos(angle)) (a w^T + (a . w) I).
  const Eigen::Vector3d a = axis(index, phi);
  const Eigen::Matrix3d dRotated =
      std::sin(angle) * -skew(w) +
      (1.0 - std::cos(angle)) * (a * w.transpose() + a.dot(w) * Eigen::Matrix3d::Identity());
  return before * dRotated * axisJacobian(index, phi);
}

void AxisModel::apply(const double* phi, SkeletonTemplate* skeleton) const {
  for (size_t i = 0; i < axes.size(); ++i) {
    skeleton->articulation(axes[i].articulation).dofs[axes[i].dof].axis =
        axis(static_cast<int>(i), phi);
  }
}

namespace {
/// |cos| of the angle between a two-DOF articulation's second axis and its bone above which that
/// axis is a twist about the bone (the forearm's pronation, the foot's inversion).
constexpr double kTwistAlongBone = 0.8;
}  // namespace

AxisModel axisModel(const SkeletonTemplate& skeleton, const std::vector<int>& markersOnSegment,
                    bool hinges, bool twists) {
  AxisModel model;
  model.of.assign(skeleton.articulationCount(), -1);
  for (int i = 0; hinges && i < skeleton.articulationCount(); ++i) {
    const Articulation& a = skeleton.articulation(i);
    if (a.parent < 0 || a.dofs.size() != 1 || markersOnSegment[i] == 0 ||
        markersOnSegment[a.parent] == 0 || a.restTranslation.norm() < 1e-9) {
      continue;
    }
    AxisModel::Axis axis;
    axis.articulation = i;
    axis.parameter = model.count;
    axis.rest = a.dofs[0].axis.normalized();
    axis.e0 = axis.rest.unitOrthogonal();
    axis.e1 = axis.rest.cross(axis.e0).normalized();
    model.of[i] = static_cast<int>(model.axes.size());
    model.axes.push_back(axis);
    model.count += 2;
  }
  for (int i = 0; twists && i < skeleton.articulationCount(); ++i) {
    const Articulation& a = skeleton.articulation(i);
    if (a.parent < 0 || a.dofs.size() != 2 || markersOnSegment[i] < 2 ||
        markersOnSegment[a.parent] < 2) {
      continue;
    }
    const std::vector<int> children = skeleton.children(i);
    if (children.size() != 1) continue;
    const Eigen::Vector3d bone = skeleton.articulation(children[0]).restTranslation;
    const Eigen::Vector3d twist = a.dofs[1].axis.normalized();
    if (bone.norm() < 1e-9 || std::abs(twist.dot(bone.normalized())) < kTwistAlongBone) continue;
    AxisModel::Axis axis;
    axis.articulation = i;
    axis.dof = 1;
    axis.parameter = model.count;
    axis.parameters = 1;
    axis.hinge = false;
    axis.rest = twist;
    // The twist's axis tilts toward the first DOF's: a tilt about the first axis only shifts the
    // first angle's zero (a gauge).
    const Eigen::Vector3d first = a.dofs[0].axis.normalized();
    const Eigen::Vector3d toward = first - twist * twist.dot(first);
    if (toward.norm() < 1e-6) continue;
    axis.e0 = toward.normalized();
    axis.e1 = twist.cross(axis.e0).normalized();
    model.of[i] = static_cast<int>(model.axes.size());
    model.axes.push_back(axis);
    model.count += 1;
  }
  return model;
}

void evaluatePoint(const SkeletonTemplate& skeleton, const PoseLayout& layout,
                   const OffsetModel& model, const double* x, const double* theta, int segment,
                   const Eigen::Vector3d& local, bool withJacobians, MarkerKinematics* out,
                   const AxisModel* axes, const double* phi) {
  const std::vector<int>& chain = layout.chain[segment];
  // Forward pass along the chain: joint origins, frame rotations, parent rotations.
  constexpr int kMaxDepth = 64;
  Eigen::Vector3d origin[kMaxDepth];
  Eigen::Matrix3d rotation[kMaxDepth];
  Eigen::Matrix3d parentRotation[kMaxDepth];
  // Per angle DOF of the chain: world axis (stored in order of the tangent).
  Eigen::Vector3d angleAxis[kMaxDepth * 3];
  const int depth = static_cast<int>(chain.size());
  const Eigen::Vector3d rootPosition(x[0], x[1], x[2]);
  const Eigen::Matrix3d rootRotation = quaternionAt(x + 3).normalized().toRotationMatrix();
  int axisCount = 0;
  // Per level with a fitted axis: the rotation before its angle, the angle and the axis.
  Eigen::Matrix3d fittedBefore[kMaxDepth];
  double fittedAngle[kMaxDepth];
  Eigen::Vector3d fittedAxis[kMaxDepth];
  int fittedIndex[kMaxDepth];
  for (int level = 0; level < depth; ++level) {
    const int j = chain[level];
    const Articulation& a = skeleton.articulation(j);
    const Eigen::Matrix3d parentR = level == 0 ? rootRotation : rotation[level - 1];
    const Eigen::Vector3d parentO = level == 0 ? rootPosition : origin[level - 1];
    parentRotation[level] = parentR;
    origin[level] = parentO + parentR * model.offset(skeleton, j, theta);
    Eigen::Matrix3d r = parentR * a.restRotation.toRotationMatrix();
    fittedIndex[level] = axes && phi ? axes->of[j] : -1;
    if (layout.ambient[j] >= 0 && layout.ball[j]) {
      r = r * quaternionAt(x + layout.ambient[j]).normalized().toRotationMatrix();
    } else {
      for (size_t k = 0; k < a.dofs.size(); ++k) {
        const double angle = layout.ambient[j] >= 0 ? x[layout.ambient[j] + k]
                                                    : a.dofs[k].restValue;
        Eigen::Vector3d dofAxis = a.dofs[k].axis;
        if (fittedIndex[level] >= 0 && static_cast<int>(k) == axes->axes[fittedIndex[level]].dof) {
          dofAxis = axes->axis(fittedIndex[level], phi);
          fittedBefore[level] = r;
          fittedAngle[level] = angle;
          fittedAxis[level] = dofAxis;
        }
        if (layout.ambient[j] >= 0) angleAxis[axisCount++] = r * dofAxis;
        r = r * Eigen::AngleAxisd(angle, dofAxis).toRotationMatrix();
      }
    }
    rotation[level] = r;
  }
  const Eigen::Matrix3d& segmentRotation = rotation[depth - 1];
  const Eigen::Vector3d p = origin[depth - 1] + segmentRotation * local;
  out->position = p;
  if (!withJacobians) return;

  out->dTangent.setZero(3, layout.tangentSize);
  out->dGroups.setZero(3, model.count);
  out->dAxes.setZero(3, axes ? axes->count : 0);
  out->dLocal = segmentRotation;
  out->dTangent.block<3, 3>(0, 0).setIdentity();
  const Eigen::Vector3d fromRoot = p - rootPosition;
  for (int c = 0; c < 3; ++c) out->dTangent.col(3 + c) = rootRotation.col(c).cross(fromRoot);
  int axisIndex = 0;
  for (int level = 0; level < depth; ++level) {
    const int j = chain[level];
    const Articulation& a = skeleton.articulation(j);
    for (const OffsetModel::Term& term : model.terms[j]) {
      out->dGroups.col(term.parameter) += parentRotation[level] * term.basis;
    }
    if (fittedIndex[level] >= 0) {
      // p = o + B R(angle, a) w, w the point behind the angle.
      const Eigen::Matrix3d& before = fittedBefore[level];
      const double angle = fittedAngle[level];
      const Eigen::Vector3d w =
          (before * Eigen::AngleAxisd(angle, fittedAxis[level]).toRotationMatrix()).transpose() *
          (p - origin[level]);
      const AxisModel::Axis& fitted = axes->axes[fittedIndex[level]];
      const Eigen::Matrix<double, 3, 2> block =
          axes->pointJacobian(fittedIndex[level], phi, before, angle, w);
      for (int c = 0; c < fitted.parameters; ++c) {
        out->dAxes.col(fitted.parameter + c) += block.col(c);
      }
    }
    const int t = layout.tangent[j];
    if (t < 0) continue;
    const Eigen::Vector3d arm = p - origin[level];
    if (layout.ball[j]) {
      for (int c = 0; c < 3; ++c) out->dTangent.col(t + c) = rotation[level].col(c).cross(arm);
    } else {
      for (size_t k = 0; k < a.dofs.size(); ++k) {
        out->dTangent.col(t + static_cast<int>(k)) = angleAxis[axisIndex++].cross(arm);
      }
    }
  }
}

void tangentToAmbient(const PoseLayout& layout, const double* x,
                      const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>& tangentJacobian,
                      double* ambientRowMajor) {
  const int rows = static_cast<int>(tangentJacobian.rows());
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
      ambientRowMajor, rows, layout.ambientSize);
  j.setZero();
  j.leftCols<3>() = tangentJacobian.leftCols<3>();
  j.block(0, 3, rows, 4) =
      4.0 * tangentJacobian.block(0, 3, rows, 3) * quaternionPlusJacobian(x + 3).transpose();
  for (int i = 0; i < layout.articulationCount; ++i) {
    const int a = layout.ambient[i];
    if (a < 0) continue;
    const int t = layout.tangent[i];
    if (layout.ball[i]) {
      j.block(0, a, rows, 4) =
          4.0 * tangentJacobian.block(0, t, rows, 3) * quaternionPlusJacobian(x + a).transpose();
    } else {
      const int width = layout.angles[i];
      j.block(0, a, rows, width) = tangentJacobian.block(0, t, rows, width);
    }
  }
}

MarkerCost::MarkerCost(const SkeletonTemplate& skeleton, const PoseLayout& layout,
                       const OffsetModel& model, int segment, const Eigen::Vector3d& observed,
                       double weight, const AxisModel* axes)
    : skeleton_(skeleton),
      layout_(layout),
      model_(model),
      axes_(axes && axes->count > 0 ? axes : nullptr),
      segment_(segment),
      observed_(observed),
      weight_(weight) {
  set_num_residuals(3);
  mutable_parameter_block_sizes()->push_back(layout.ambientSize);
  mutable_parameter_block_sizes()->push_back(model.count);
  mutable_parameter_block_sizes()->push_back(3);
  if (axes_) mutable_parameter_block_sizes()->push_back(axes_->count);
}

bool MarkerCost::Evaluate(double const* const* parameters, double* residuals,
                          double** jacobians) const {
  MarkerKinematics k;
  const Eigen::Vector3d local(parameters[2][0], parameters[2][1], parameters[2][2]);
  evaluatePoint(skeleton_, layout_, model_, parameters[0], parameters[1], segment_, local,
                jacobians != nullptr, &k, axes_, axes_ ? parameters[3] : nullptr);
  Eigen::Map<Eigen::Vector3d> residual(residuals);
  residual = weight_ * (observed_ - k.position);
  if (!jacobians) return true;
  if (jacobians[0]) {
    const Eigen::MatrixXd tangent = -weight_ * k.dTangent;
    tangentToAmbient(layout_, parameters[0], tangent, jacobians[0]);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> groups(jacobians[1], 3,
                                                                                 model_.count);
    groups = -weight_ * k.dGroups;
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> local(jacobians[2]);
    local = -weight_ * k.dLocal;
  }
  if (axes_ && jacobians[3]) {
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> dAxes(jacobians[3], 3,
                                                                                axes_->count);
    dAxes = -weight_ * k.dAxes;
  }
  return true;
}

int hingeChild(const SkeletonTemplate& skeleton, const OffsetModel& model, int articulation) {
  int found = -1;
  for (int child : skeleton.children(articulation)) {
    if (model.terms[child].empty()) continue;
    if (found >= 0) return -1;
    found = child;
  }
  return found;
}

HingePlaneCost::HingePlaneCost(const SkeletonTemplate& skeleton, const OffsetModel& model,
                               const AxisModel& axes, int axisIndex, double lambda,
                               bool midway)
    : skeleton_(skeleton),
      model_(model),
      axes_(axes),
      index_(axisIndex),
      child_(midway ? hingeChild(skeleton, model, axes.axes[axisIndex].articulation) : -1),
      lambda_(lambda) {
  set_num_residuals(1);
  mutable_parameter_block_sizes()->push_back(model.count);
  mutable_parameter_block_sizes()->push_back(axes.count);
}

bool HingePlaneCost::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const int j = axes_.axes[index_].articulation;
  const Eigen::Matrix3d rest = skeleton_.articulation(j).restRotation.toRotationMatrix();
  const Eigen::Vector3d t = model_.offset(skeleton_, j, parameters[0]);
  const Eigen::Vector3d own = axes_.axis(index_, parameters[1]);  // the hinge segment's frame
  const Eigen::Vector3d axis = rest * own;                         // the parent's frame
  const Eigen::Vector3d c =
      child_ >= 0 ? model_.offset(skeleton_, child_, parameters[0]) : Eigen::Vector3d::Zero();
  residuals[0] = lambda_ * (t.dot(axis) - c.dot(own));
  if (!jacobians) return true;
  if (jacobians[0]) {
    std::fill(jacobians[0], jacobians[0] + model_.count, 0.0);
    for (const OffsetModel::Term& term : model_.terms[j]) {
      jacobians[0][term.parameter] += lambda_ * term.basis.dot(axis);
    }
    if (child_ >= 0) {
      for (const OffsetModel::Term& term : model_.terms[child_]) {
        jacobians[0][term.parameter] -= lambda_ * term.basis.dot(own);
      }
    }
  }
  if (jacobians[1]) {
    std::fill(jacobians[1], jacobians[1] + axes_.count, 0.0);
    const Eigen::Matrix<double, 1, 2> d = lambda_ * (t.transpose() * rest - c.transpose()) *
                                          axes_.axisJacobian(index_, parameters[1]);
    const int parameter = axes_.axes[index_].parameter;
    jacobians[1][parameter] = d(0);
    jacobians[1][parameter + 1] = d(1);
  }
  return true;
}

FramePriorCost::FramePriorCost(const SkeletonTemplate& skeleton, const PoseLayout& layout,
                               double restWeight, bool limits, double limitWeight)
    : skeleton_(skeleton),
      layout_(layout),
      restWeight_(restWeight),
      limits_(limits),
      limitWeight_(limitWeight) {
  restBall_.resize(layout.articulationCount, Eigen::Quaterniond::Identity());
  for (int i = 0; i < layout.articulationCount; ++i) {
    if (!layout.ball[i]) continue;
    const auto& d = skeleton.articulation(i).dofs;
    restBall_[i] = Eigen::AngleAxisd(d[0].restValue, d[0].axis) *
                   Eigen::AngleAxisd(d[1].restValue, d[1].axis) *
                   Eigen::AngleAxisd(d[2].restValue, d[2].axis);
  }
  set_num_residuals(layout.tangentSize - 6 + (limits ? layout.angleCount : 0));
  mutable_parameter_block_sizes()->push_back(layout.ambientSize);
}

bool FramePriorCost::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const double* x = parameters[0];
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
      jacobians ? jacobians[0] : nullptr, num_residuals(), layout_.ambientSize);
  const bool withJacobian = jacobians && jacobians[0];
  if (withJacobian) j.setZero();
  int row = 0;
  int limitRow = layout_.tangentSize - 6;
  for (int i = 0; i < layout_.articulationCount; ++i) {
    const int a = layout_.ambient[i];
    if (a < 0) continue;
    const auto& dofs = skeleton_.articulation(i).dofs;
    if (layout_.ball[i]) {
      // 2 lambda vec(conj(q_rest) (x) q): linear in q; sign chosen for the nearest representation.
      const Eigen::Quaterniond rest = restBall_[i].conjugate();
      const Eigen::Quaterniond q(x[a], x[a + 1], x[a + 2], x[a + 3]);
      const Eigen::Quaterniond product = rest * q;
      const double sign = product.w() < 0 ? -1.0 : 1.0;
      const Eigen::Vector3d value = 2.0 * restWeight_ * sign * product.vec();
      residuals[row] = value.x();
      residuals[row + 1] = value.y();
      residuals[row + 2] = value.z();
      if (withJacobian) {
        const Eigen::Vector3d av = rest.vec();
        j.block<3, 1>(row, a) = 2.0 * restWeight_ * sign * av;
        j.block<3, 3>(row, a + 1) =
            2.0 * restWeight_ * sign * (rest.w() * Eigen::Matrix3d::Identity() + skew(av));
      }
      row += 3;
    } else {
      for (size_t k = 0; k < dofs.size(); ++k) {
        const double q = x[a + k];
        residuals[row] = restWeight_ * (q - dofs[k].restValue);
        if (withJacobian) j(row, a + static_cast<int>(k)) = restWeight_;
        ++row;
        if (limits_) {
          double excess = 0.0;
          if (q > dofs[k].upperLimit) excess = q - dofs[k].upperLimit;
          if (q < dofs[k].lowerLimit) excess = q - dofs[k].lowerLimit;
          residuals[limitRow] = limitWeight_ * excess;
          if (withJacobian && excess != 0.0) j(limitRow, a + static_cast<int>(k)) = limitWeight_;
          ++limitRow;
        }
      }
    }
  }
  return true;
}

ScalePriorCost::ScalePriorCost(std::vector<double> lambda, std::vector<double> start)
    : lambda_(std::move(lambda)), start_(std::move(start)) {
  set_num_residuals(static_cast<int>(lambda_.size()));
  mutable_parameter_block_sizes()->push_back(static_cast<int>(lambda_.size()));
}

bool ScalePriorCost::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const int n = static_cast<int>(lambda_.size());
  for (int g = 0; g < n; ++g) residuals[g] = lambda_[g] * (parameters[0][g] - start_[g]);
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
        jacobians[0], n, n);
    j.setZero();
    for (int g = 0; g < n; ++g) j(g, g) = lambda_[g];
  }
  return true;
}

LandmarkPriorCost::LandmarkPriorCost(int parameterCount,
                                     std::vector<OffsetModel::Term> jointTerms,
                                     const Eigen::Vector3d& nominal, double tolerance,
                                     double lambda)
    : parameterCount_(parameterCount),
      jointTerms_(std::move(jointTerms)),
      nominal_(nominal),
      tolerance_(tolerance),
      lambda_(lambda) {
  set_num_residuals(3);
  mutable_parameter_block_sizes()->push_back(parameterCount);
  mutable_parameter_block_sizes()->push_back(3);
}

Eigen::Vector3d LandmarkPriorCost::excess(const double* theta, const double* m) const {
  Eigen::Vector3d v = Eigen::Map<const Eigen::Vector3d>(m) - nominal_;
  for (const OffsetModel::Term& term : jointTerms_) v -= theta[term.parameter] * term.basis;
  return v;
}

bool LandmarkPriorCost::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const Eigen::Vector3d v = excess(parameters[0], parameters[1]);
  const double distance = v.norm();
  const bool outside = distance > tolerance_;
  // r = lambda (1 - tolerance / |v|) v: the vector from the tolerance sphere's nearest point to
  // v, so |r| = lambda (|v| - tolerance). dr/dv = lambda ((1 - t/|v|) I + (t/|v|) u u^T).
  Eigen::Matrix3d slope = Eigen::Matrix3d::Zero();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  if (outside) {
    const double share = tolerance_ / distance;
    const Eigen::Vector3d u = v / distance;
    r = lambda_ * (1.0 - share) * v;
    slope = lambda_ * ((1.0 - share) * Eigen::Matrix3d::Identity() + share * u * u.transpose());
  }
  for (int c = 0; c < 3; ++c) residuals[c] = r[c];
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> j(jacobians[0], 3,
                                                                           parameterCount_);
    j.setZero();
    for (const OffsetModel::Term& term : jointTerms_) j.col(term.parameter) -= slope * term.basis;
  }
  if (jacobians && jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[1]);
    j = slope;
  }
  return true;
}

}  // namespace skelfit::global
