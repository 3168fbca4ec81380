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
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::global {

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

/// Lab position of a point on a segment and its Jacobians (with respect to the tangent of the
/// frame block, the group coefficients and the local point).
struct MarkerKinematics {
  Eigen::Vector3d position;
  Eigen::Matrix<double, 3, Eigen::Dynamic> dTangent;  ///< 3 x tangentSize
  Eigen::Matrix<double, 3, Eigen::Dynamic> dGroups;   ///< 3 x groupCount
  Eigen::Matrix3d dLocal;
};

/// Evaluates the model of a point `local` on `segment`. scales[group[j]] replaces articulation
/// j's lengthScale where group[j] >= 0.
void evaluatePoint(const SkeletonTemplate& skeleton, const PoseLayout& layout,
                   const std::vector<int>& group, int groupCount, const double* x,
                   const double* scales, int segment, const Eigen::Vector3d& local,
                   bool withJacobians, MarkerKinematics* out);

/// Converts a tangent Jacobian (rows x tangentSize) into the ambient one Ceres expects.
void tangentToAmbient(const PoseLayout& layout, const double* x,
                      const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>& tangentJacobian,
                      double* ambientRowMajor);

/// Residual w (o - W_s(x) m), blocks {frame (ambient), coefficients (groupCount), m (3)}.
class MarkerCost : public ceres::CostFunction {
 public:
  MarkerCost(const SkeletonTemplate& skeleton, const PoseLayout& layout,
             const std::vector<int>& group, int groupCount, int segment,
             const Eigen::Vector3d& observed, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const SkeletonTemplate& skeleton_;
  const PoseLayout& layout_;
  const std::vector<int>& group_;
  int groupCount_;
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

/// lambda (p - p0) per coefficient (lambda already includes sqrt(F) |t_g|). Block {groups}.
class ScalePriorCost : public ceres::CostFunction {
 public:
  ScalePriorCost(std::vector<double> lambda, std::vector<double> start);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::vector<double> lambda_, start_;
};

/// Placement prior of one marker along its segment's bone: the single residual
/// lambda (a^T m - p_g a^T n), with m the marker's position (parameter block 1, size 3), p_g the
/// coefficient `group` of the scales (parameter block 0), a the bone's unit direction and n the
/// marker's nominal placement at unit coefficient.
class PlacementPriorCost : public ceres::CostFunction {
 public:
  PlacementPriorCost(int groupCount, int group, const Eigen::Vector3d& axis, double nominalAlong,
                     double lambda);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  int groupCount_, group_;
  Eigen::Vector3d axis_;
  double nominalAlong_, lambda_;
};

}  // namespace skelfit::global
