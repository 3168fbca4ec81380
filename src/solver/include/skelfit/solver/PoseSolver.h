#pragma once
// Per-frame pose of a skeleton with fixed dimensions, fitted to observed points.
//
// A target k is a point x_k fixed in the frame of segment s_k (a marker, or a joint centre with
// x_k = 0). For a pose P its lab position is p_k(P) = W_{s_k}(P) x_k, where W_s is the forward
// kinematics of SkeletonTemplate. Given observations o_k the solver minimises
//
//   E(P) = sum_k rho(w_k^2 |o_k - p_k(P)|^2)                     (data, Huber rho, mm)
//        + lambda_prior sum_j |P_j (-) Prior_j|^2                (smoothness to a prior pose)
//        + lambda_rest sum_j |q_j - rest_j|^2                    (keeps unobservable DOFs at rest)
//
// by damped Gauss-Newton (Levenberg-Marquardt) with analytic Jacobians: a rotation about a world
// axis u through a joint o moves a point p by u x (p - o). Articulations with three DOFs are
// parameterised by a rotation matrix updated multiplicatively (R <- R exp([d]x)), so the solve has
// no Euler singularity; their DOF values are recovered at the end by decomposing R along the
// template's axes. Articulations with one or two DOFs use their angles directly, clamped to their
// limits. The root carries a free position and orientation; the root articulation's own DOFs are
// held at their rest values (the root orientation subsumes them).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// How a target sits on its segment (paper section 4.1). A sliding marker's per-frame position
/// on its circle or sphere is not a parameter of the solve: for a pose it is the point of the
/// circle or sphere nearest the observation (the per-frame angle eliminated in closed form), so
/// the data term is the distance from the observation to the circle or sphere.
enum class TargetModel {
  kFixed,   ///< a point fixed in the segment frame (`local`)
  kCircle,  ///< on the circle of centre `local`, normal `axis`, radius `radius` (bone twist)
  kSphere,  ///< on the sphere of centre `local` and radius `radius` (skin around a joint)
};

/// A point on a segment whose lab position is observed.
struct PointTarget {
  int segment = -1;                                ///< articulation index
  Eigen::Vector3d local = Eigen::Vector3d::Zero();  ///< position (or centre) in the segment frame, mm
  double weight = 1.0;                             ///< multiplies the residual
  TargetModel model = TargetModel::kFixed;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< kCircle: unit normal, segment frame
  double radius = 0.0;                              ///< kCircle, kSphere: mm
  /// kCircle, kSphere: unit direction from the centre (segment frame) used where no observation
  /// says where the marker is (predict()): the marker's mean placement.
  Eigen::Vector3d reference = Eigen::Vector3d::UnitY();

  /// The point of the target's model nearest `observedLocal` (both in the segment frame); for a
  /// fixed target, `local`.
  Eigen::Vector3d nearestPoint(const Eigen::Vector3d& observedLocal) const;
  /// Where the target is when nothing is observed (`local`, or the centre plus `radius` along
  /// `reference`).
  Eigen::Vector3d restPoint() const;
};

/// The target of a marker attached to `segment`: on its circle when the attachment carries one
/// (kCircle), else fixed at its localPosition (which must be set).
PointTarget attachmentTarget(int segment, const MarkerAttachment& attachment);

/// The circle of a kCircle target, as a fitted skeleton's attachment stores it; none for other
/// models.
std::optional<SlidingCircle> slidingCircle(const PointTarget& target);

struct PoseSolverSettings {
  int maxIterations = 20;
  /// Huber threshold in mm on a target's distance (0 disables the robust loss).
  double huberMm = 15.0;
  /// Weight of the prior pose, in mm of residual per radian (per mm for the root position).
  double priorWeight = 0.0;
  /// Weight pulling each DOF toward its rest value, mm per radian: small, it only decides DOFs
  /// the observations cannot.
  double restWeight = 1.0;
  /// Stop when the step is below this (radians / mm).
  double stepTolerance = 1e-6;
  /// Stop when an iteration lowers the cost by less than this fraction.
  double costTolerance = 1e-4;
  /// Clamp one- and two-DOF articulations to their limits.
  bool respectLimits = true;

  bool isValid(std::string* why) const;
};

/// What one frame's solve found.
struct PoseFitReport {
  int iterations = 0;
  int seenTargets = 0;
  /// RMS distance between observed and predicted targets (mm), unweighted, over seen targets.
  double rmsMm = 0.0;
  bool converged = false;
};

/// Iteratively-reweighted least-squares weight of Huber's loss for a residual of this length:
/// 1 up to the threshold, threshold / distance beyond (threshold 0: no robust loss).
inline double huberWeight(double distance, double threshold) {
  return (threshold > 0.0 && distance > threshold) ? threshold / distance : 1.0;
}

/// Decomposes a rotation into angles about three axes: R = Rot(a0,q0) Rot(a1,q1) Rot(a2,q2).
/// Exact for mutually orthogonal axes; otherwise refined numerically from the nearest solution.
/// Of the two solutions, the one nearest `hint` (if given) is returned, each angle unwrapped to
/// within pi of the hint's.
Eigen::Vector3d decomposeRotation(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& a0,
                                  const Eigen::Vector3d& a1, const Eigen::Vector3d& a2,
                                  const Eigen::Vector3d* hint = nullptr);

/// Solves frame poses of one skeleton for one list of targets. Thread-compatible: use one
/// instance per thread.
class PoseSolver {
 public:
  PoseSolver(const SkeletonTemplate& skeleton, std::vector<PointTarget> targets,
             PoseSolverSettings settings = {});

  int targetCount() const { return static_cast<int>(targets_.size()); }
  const PoseSolverSettings& settings() const { return settings_; }
  void setSettings(const PoseSolverSettings& settings) { settings_ = settings; }

  /// Refines `pose` (the start, e.g. the previous frame's) to fit the observations. observed has
  /// targetCount() entries; seen[k] == 0 marks target k missing. prior (may be null) is the pose
  /// the smoothness term pulls toward (one or the mean of two neighbours).
  PoseFitReport solve(const Eigen::Vector3d* observed, const std::uint8_t* seen, Pose* pose,
                      const Pose* prior = nullptr) const;

  /// Lab positions of all targets for a pose (sliding targets at their restPoint()).
  void predict(const Pose& pose, std::vector<Eigen::Vector3d>* positions) const;

 private:
  class Solve;  // one frame's solve (PoseSolver.cpp)

  const SkeletonTemplate& skeleton_;
  std::vector<PointTarget> targets_;
  PoseSolverSettings settings_;
  std::vector<int> dofOffset_;       // per articulation, into Pose::dofValues
  std::vector<int> tangentOffset_;   // per articulation, into the solve's step vector (-1: fixed)
  std::vector<int> ballJoint_;       // per articulation: 1 if parameterised by a rotation matrix
  std::vector<std::vector<int>> ancestors_;  // per articulation: itself and its ancestors
  int tangentSize_ = 0;              // 6 (root) + sum of free parameters
};

}  // namespace skelfit
