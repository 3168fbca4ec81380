#pragma once
// Internal pieces of the global stage: the layout of a frame's pose parameter block, its Ceres
// manifold, the analytic kinematics of one marker and the cost functions.
//
// A frame block x (ambient) is [root position (3), root quaternion (w, x, y, z), then per free
// articulation a quaternion (three-DOF articulations) or its angles]. Its tangent is
// [dp (3), droot (3, in the root frame), per articulation a local rotation (3) or the angle
// steps]. A quaternion q moves by q <- q (x) exp(d / 2), whose Jacobian at d = 0 is
//
//   P(q) = 1/2 [ -v^T ; w I + [v]x ]   (4 x 3), with P^T P = I / 4,
//
// so a Jacobian J_t with respect to the tangent is handed to Ceres as J_a = 4 J_t P^T, which
// gives back J_a P = J_t.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::global {

/// The matrix of the cross product: skew(v) * u = v x u.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

struct PoseLayout {
  explicit PoseLayout(const SkeletonTemplate& skeleton);

  int articulationCount = 0;
  std::vector<int> dofOffset;  ///< into Pose::dofValues
  std::vector<int> ambient;    ///< offset in the block, -1 when held (root DOFs, no DOF)
  std::vector<int> tangent;    ///< offset in the tangent, -1 when held
  std::vector<std::uint8_t> ball;
  std::vector<int> angles;     ///< angle parameters of an articulation (0 for ball joints)
  std::vector<std::vector<int>> chain;  ///< per articulation: root first, itself last
  int ambientSize = 7;
  int tangentSize = 6;
  int angleCount = 0;  ///< DOFs parameterised as angles

  void encode(const SkeletonTemplate& skeleton, const Pose& pose, double* x) const;
  /// `hint` (may be null) keeps decomposed angles continuous with a previous pose.
  void decode(const SkeletonTemplate& skeleton, const double* x, const Pose* hint, Pose* pose) const;
};

/// Product manifold of R^3 x S^3 x (S^3 or R^n per articulation).
class PoseManifold : public ceres::Manifold {
 public:
  explicit PoseManifold(const PoseLayout& layout) : layout_(layout) {}
  int AmbientSize() const override { return layout_.ambientSize; }
  int TangentSize() const override { return layout_.tangentSize; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  const PoseLayout& layout_;
};

/// P(q) of the header comment.
Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const double* q);

/// Fitted axes (the knee's flexion axis, the forearm's twist axis): a DOF's axis, in its
/// articulation's frame (after the DOFs before it) as Dof::axis, is
///
///   a(phi) = (a0 + phi_0 e_0 + phi_1 e_1) / |a0 + phi_0 e_0 + phi_1 e_1|,
///
/// a0 the skeleton's axis when the model was made and e_0, e_1 unit vectors normal to it, so the
/// two parameters tilt the axis (radians, to first order) while the child segment's frame at a
/// zero angle stays where it is: the axis moves relative to both segments, as a real knee's does
/// relative to the template's. A twist has phi_0 alone (e_0 toward the first DOF's axis). Only
/// the angle's axis moves; a ball joint needs no such model (its rotation takes any axis).
struct AxisModel {
  struct Axis {
    int articulation = -1;
    /// The articulation's DOF whose axis this is: its last one (a hinge's only DOF, a two-DOF
    /// joint's twist), so the segment's frame is the one right after that angle.
    int dof = 0;
    int parameter = -1;  ///< first of its parameters
    int parameters = 2;  ///< two for a hinge's axis, one for a twist's (toward the first axis)
    /// A hinge (a one-DOF articulation), whose joint HingePlaneCost places along its axis.
    bool hinge = true;
    Eigen::Vector3d rest = Eigen::Vector3d::UnitX();
    Eigen::Vector3d e0 = Eigen::Vector3d::UnitY(), e1 = Eigen::Vector3d::UnitZ();
  };
  std::vector<Axis> axes;
  std::vector<int> of;  ///< per articulation: index into `axes`, or -1
  int count = 0;        ///< parameters (two per hinge, one per twist)

  /// a(phi) of axes[index].
  Eigen::Vector3d axis(int index, const double* phi) const;
  /// d a / d phi of axes[index] (3 x 2; the second column zero for a one-parameter axis).
  Eigen::Matrix<double, 3, 2> axisJacobian(int index, const double* phi) const;
  /// Writes a(phi) into the skeleton's DOF axes.
  void apply(const double* phi, SkeletonTemplate* skeleton) const;
  /// d p / d phi (3 x 2) of a point p = o + B R(angle, a(phi)) w moved by axes[index]'s angle:
  /// B the rotation before the angle, `w` the point behind it (in the frame after the angle).
  Eigen::Matrix<double, 3, 2> pointJacobian(int index, const double* phi,
                                            const Eigen::Matrix3d& before, double angle,
                                            const Eigen::Vector3d& w) const;
};

/// The axes the data place. `hinges`: one-DOF articulations with markers on the segment they
/// move and on its parent (the knees; not the marker-free toes), two parameters each. `twists`:
/// two-DOF articulations whose second axis lies along the segment's bone (within 37 deg), with
/// at least two markers on the segment and on its parent (the forearms' pronation, the feet's
/// inversion; not a hand with its one marker), one parameter each: the tilt toward the first
/// DOF's axis, the carrying angle of an elbow. A tilt about the first axis is a gauge: R_1(a)
/// R_u'(b) with u' = R_1(c) u equals R_1(a + c) R_u(b) R_1(-c), the first angle's zero shifted
/// and the segment's content turned, so it is not a parameter.
AxisModel axisModel(const SkeletonTemplate& skeleton, const std::vector<int>& markersOnSegment,
                    bool hinges = true, bool twists = true);

/// The skeleton's shape parameters theta (P_skel of section 4.1): each articulation's rest offset
/// in its parent's frame is linear in them,
///
///   t_j(theta) = sum_i theta[parameter_i] b_i       over the articulation's terms,
///
/// or lengthScale_j t_j^rest when it has no term (a zero-length bone). A length-only offset has
/// one term, b = t_j^rest, so theta is the bone-length coefficient of the paper's Fig. 10; a free
/// offset has three, b = |t_j^rest| e_x, e_y, e_z, so theta is the offset in units of the
/// template's bone length; a hinge's offset has two, the plane normal to its axis. Symmetric
/// articulations share parameters, the mirror's lateral basis negated.
struct OffsetModel {
  struct Term {
    int parameter = -1;
    Eigen::Vector3d basis = Eigen::Vector3d::Zero();  ///< mm per unit of the parameter
  };
  std::vector<std::vector<Term>> terms;  ///< per articulation
  std::vector<std::uint8_t> free;        ///< per articulation: kLengthOffset, kPlaneOffset, ...
  int count = 0;                         ///< parameters

  /// t_j(theta), mm in the parent's frame.
  Eigen::Vector3d offset(const SkeletonTemplate& skeleton, int articulation,
                         const double* theta) const;
  /// The parameters that reproduce the skeleton's current offsets (lengthScale * restTranslation);
  /// shared parameters take the mean of their articulations.
  std::vector<double> parametersOf(const SkeletonTemplate& skeleton) const;
  /// Writes t_j(theta) into the skeleton: lengthScale = |t_j| / |t_j^rest| and restTranslation
  /// = t_j / lengthScale (the template's length, the fitted direction).
  void apply(const double* theta, SkeletonTemplate* skeleton) const;
};

/// How an articulation's offset is parameterised (OffsetModel::free).
inline constexpr std::uint8_t kLengthOffset = 0;  ///< its length only, the template's direction
inline constexpr std::uint8_t kPlaneOffset = 2;   ///< in the plane normal to its hinge's axis
inline constexpr std::uint8_t kFreeOffset = 3;    ///< free in 3-D

/// For a joint with one or two DOFs whose parent segment has this single bone and whose parent
/// joint is a ball joint or ends with a DOF about the same axis: its first DOF's axis in the
/// parent's frame (unit), about which a turn of the parent's frame is a gauge;
/// the offset model leaves out the offset's component normal to that axis and the rest offset.
/// Nullopt for other joints.
std::optional<Eigen::Vector3d> parentGaugeAxis(const SkeletonTemplate& skeleton, int articulation);

/// The offset model of a template. With `freeOffsets`, the articulations get the
/// parameterisation freeOffsetJoints() gives them, else all are length-only; `symmetric` shares
/// the parameters of Articulation::symmetricWith pairs. The root's length-only mirrored pair
/// (the hips) shares its coefficient always: the pelvis origin midway between the hip centres
/// is the pelvis frame's gauge. A hinge whose axis `axes` fits is free in 3-D but for the parent
/// frame's gauge (parentGaugeAxis): along the bone and along the axis, which HingePlaneCost holds
/// on the plane normal to the fitted axis.
OffsetModel offsetModel(const SkeletonTemplate& skeleton, bool symmetric, bool freeOffsets,
                        const std::vector<int>& markersOnSegment,
                        const AxisModel* axes = nullptr);

/// How the data can place each joint in its parent's frame (kLengthOffset, kPlaneOffset or
/// kFreeOffset). A rotation of a segment's frame that moves its markers, its child offsets and
/// its children's axes together is unobservable:
///  - the root's symmetric children (the hips) stay length-only: their midpoint and axis are the
///    pelvis frame's origin and lateral axis, its gauge;
///  - a ball joint below a ball joint with that single bone (a thoracic vertebra, the head) stays
///    length-only: its direction is the parent frame's gauge, which the child's rotation absorbs;
///  - a hinge (the knee) moves in the plane through the parent joint normal to its axis, which
///    keeps the convention that a hinge's joint is the point of its axis nearest the parent
///    joint (its place along the axis is a gauge); the axis itself stays where the template
///    puts it in the parent's frame, and the parent frame turns to meet the actor's axis (with
///    a fitted axis, AxisModel, offsetModel() frees the offset along the axis too and
///    HingePlaneCost holds it midway along the fitted axis between the parent and the child
///    joint, or on the plane through the parent joint normal to it);
///  - a bone to a segment with neither markers nor children (the toes) keeps its length only;
///  - every other joint is free in 3-D: the lumbar pivot, the neck and the sternoclavicular
///    joints, each gleno-humeral joint from its clavicle, the elbow in the upper arm (a carrying
///    angle), the wrist in the forearm, the ankle in the shank.
/// The parent frame's turn about the first axis of a hinge or two-DOF joint whose parent segment
/// has that single bone is a gauge too when the parent's joint can take it (a ball joint, or one
/// whose last DOF has that axis) and the joint's first DOF the reverse: the thigh's about the
/// knee's axis, the upper arm's about the elbow's flexion axis, the shank's about the ankle's
/// dorsiflexion axis (the knee's). offsetModel() fixes it explicitly (parentGaugeAxis); what
/// gauge remains (the thorax's rotation) is held by the offsets' prior toward the template.
std::vector<std::uint8_t> freeOffsetJoints(const SkeletonTemplate& skeleton,
                                           const std::vector<int>& markersOnSegment);

/// Lab position of a point on a segment and its Jacobians (with respect to the tangent of the
/// frame block, the shape parameters, the local point and the fitted axes).
struct MarkerKinematics {
  Eigen::Vector3d position;
  Eigen::Matrix<double, 3, Eigen::Dynamic> dTangent;  ///< 3 x tangentSize
  Eigen::Matrix<double, 3, Eigen::Dynamic> dGroups;   ///< 3 x OffsetModel::count
  Eigen::Matrix3d dLocal;
  Eigen::Matrix<double, 3, Eigen::Dynamic> dAxes;     ///< 3 x AxisModel::count (with axes)
};

/// Evaluates the model of a point `local` on `segment`, with the offsets t_j(theta) of `model`
/// and, when `axes` is given, the hinge axes a(phi) in place of the skeleton's.
void evaluatePoint(const SkeletonTemplate& skeleton, const PoseLayout& layout,
                   const OffsetModel& model, const double* x, const double* theta, int segment,
                   const Eigen::Vector3d& local, bool withJacobians, MarkerKinematics* out,
                   const AxisModel* axes = nullptr, const double* phi = nullptr);

/// Converts a tangent Jacobian (rows x tangentSize) into the ambient one Ceres expects.
void tangentToAmbient(const PoseLayout& layout, const double* x,
                      const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>& tangentJacobian,
                      double* ambientRowMajor);

/// Residual w (o - W_s(x) m), blocks {frame (ambient), shape parameters (model.count), m (3)},
/// and with fitted axes (`axes` with parameters) a fourth, phi (axes->count).
class MarkerCost : public ceres::CostFunction {
 public:
  MarkerCost(const SkeletonTemplate& skeleton, const PoseLayout& layout, const OffsetModel& model,
             int segment, const Eigen::Vector3d& observed, double weight,
             const AxisModel* axes = nullptr);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const SkeletonTemplate& skeleton_;
  const PoseLayout& layout_;
  const OffsetModel& model_;
  const AxisModel* axes_;
  int segment_;
  Eigen::Vector3d observed_;
  double weight_;
};

/// Per frame: lambda_rest (q (-) q_rest) for every free articulation, then, with limits, the
/// excess of each angle beyond its limits times lambda_limit. Block {frame}.
class FramePriorCost : public ceres::CostFunction {
 public:
  FramePriorCost(const SkeletonTemplate& skeleton, const PoseLayout& layout, double restWeight,
                 bool limits, double limitWeight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  int residualCount() const { return num_residuals(); }

 private:
  const SkeletonTemplate& skeleton_;
  const PoseLayout& layout_;
  double restWeight_;
  bool limits_;
  double limitWeight_;
  std::vector<Eigen::Quaterniond> restBall_;
};

/// The child joint that places a hinge's joint along its fitted axis: the hinge segment's one
/// child whose offset the model fits (the knee's ankle), or -1 when it has none or several.
int hingeChild(const SkeletonTemplate& skeleton, const OffsetModel& model, int articulation);

/// Where a hinge's joint lies along its fitted axis (a gauge: moving it along the axis with the
/// child segment's content moved back changes no marker). With a child joint c (hingeChild),
/// the joint is midway along the axis between the parent joint and the child joint (the knee
/// between the hip and the ankle), the residual
///
///   lambda (t_j(theta) . R_j a(phi) - t_c(theta) . a(phi)),
///
/// t_j the hinge's offset in the parent's frame, R_j its rest rotation, t_c the child's offset
/// in the hinge segment's frame (where a(phi) is): the point where the axis meets the line from
/// hip to ankle of the extended leg, so an error of the fitted axis's direction hardly moves it
/// (the levers of the thigh and the shank cancel). Without a child joint the joint is the point
/// of the axis nearest the parent joint, lambda (t_j . R_j a); so too with `midway` false.
/// Blocks {theta (model.count), phi (axes.count)}.
class HingePlaneCost : public ceres::CostFunction {
 public:
  HingePlaneCost(const SkeletonTemplate& skeleton, const OffsetModel& model,
                 const AxisModel& axes, int axisIndex, double lambda, bool midway = true);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const SkeletonTemplate& skeleton_;
  const OffsetModel& model_;
  const AxisModel& axes_;
  int index_;
  int child_;
  double lambda_;
};

/// lambda_i (theta_i - theta0_i) per shape parameter (lambda_i already includes sqrt(F) and the
/// parameter's length). Block {theta}.
class ScalePriorCost : public ceres::CostFunction {
 public:
  ScalePriorCost(std::vector<double> lambda, std::vector<double> start);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::vector<double> lambda_, start_;
};

/// Where an anatomical landmark sits relative to its nearest joint. With m the marker's position
/// in its segment frame, J(theta) the joint (the segment's origin, or a child's offset
/// t_c(theta)), d0 the marker set's nominal position relative to that joint and
/// v = m - J(theta) - d0, the residual is the 3-vector
///
///   lambda max(0, 1 - tolerance / |v|) v,
///
/// whose length is lambda max(0, |v| - tolerance): the vector from the tolerance sphere's nearest
/// point to v. A vector rather than its length, so that the Gauss-Newton model sees that moving v
/// sideways also lengthens it (with the length alone, every sideways step was predicted free and
/// the calibration's steps achieved a fifth of the decrease predicted). It is zero while the landmark stays within the tolerance of where the marker set puts it relative to
/// the joint: a lateral epicondyle is at the knee's level and a hand's breadth from the hip centre
/// an anterior iliac spine, however long the femur. It does not scale with the bone, so a marker
/// placed off its nominal spot cannot drag a joint by the bone's length. Blocks {theta
/// (model.count), m (3)}.
class LandmarkPriorCost : public ceres::CostFunction {
 public:
  /// `jointTerms`: the terms of J(theta) (empty for the segment's origin).
  LandmarkPriorCost(int parameterCount, std::vector<OffsetModel::Term> jointTerms,
                    const Eigen::Vector3d& nominal, double tolerance, double lambda);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// m - J(theta) - d0.
  Eigen::Vector3d excess(const double* theta, const double* m) const;

 private:
  int parameterCount_;
  std::vector<OffsetModel::Term> jointTerms_;
  Eigen::Vector3d nominal_;
  double tolerance_, lambda_;
};

}  // namespace skelfit::global
