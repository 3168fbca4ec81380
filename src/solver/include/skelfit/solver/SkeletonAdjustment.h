#pragma once
// The skeleton adjustment of Fig. 10 (paper section 3.5): the template's bone-length coefficients
// p (Articulation::lengthScale) and its per-frame DOFs and root pose are fitted to the estimated
// joints y_{f,j} over the frames,
//
//   min_{p, P_f}  sum_f sum_j (w_j |x_j(p, P_f) - y_{f,j}|)^2
//               + sum_a (lambda_p |t_a| sqrt(F) (p_a - p0_a))^2         (bone-length prior)
//               + sum_f sum_a (lambda_q |G_a(P_f) - G_a(rest)|)^2       (DOF prior, small)
//               + sum_f (lambda_r angle(Q_root,f, Q0_f))^2              (root orientation prior)
//
// with x_j of eq. 12 (see CostFunctors.h), F the number of calibration frames, p0 the initial
// coefficients (bone means over template lengths; lambda_p is unobservedPriorFactor times larger
// for bones without a length estimate, whose p0 is the median) and Q0_f the root orientation of a
// rigid fit of the root segment's nominal markers. The priors resolve what the joints cannot see (a
// spine with no estimated joint inside it, a root tilt traded against spine flexion); they are
// small next to the joint terms. With the symmetric constraint, an articulation and its
// Articulation::symmetricWith mirror share one coefficient.
//
// The coefficients are solved on a subsample of the frames (calibrationFrames, evenly spaced),
// then every frame's pose is solved with the coefficients fixed, warm-started from its neighbour.
// Coefficients of bones that no estimated joint constrains are set to the median of the
// constrained ones.

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/Referential.h"

namespace skelfit {

/// Settings of the adjustment.
struct AdjustmentSettings {
  bool enabled = true;
  /// Share coefficients between symmetric articulations.
  bool symmetric = false;
  /// Frames used to solve the coefficients (evenly spaced among frames with joint estimates).
  int calibrationFrames = 60;
  /// lambda_p of the bone-length prior (per unit of coefficient, relative to the rest length).
  double lengthPriorWeight = 0.02;
  /// Factor on lambda_p for bones whose two joints are not both estimated (inside the spine):
  /// the joints only constrain their chain as a whole.
  double unobservedPriorFactor = 10.0;
  /// lambda_q of the DOF prior, mm per radian.
  double dofPriorWeight = 2.0;
  /// lambda_r of the root orientation prior, mm per radian.
  double rootOrientationWeight = 20.0;
  /// Bounds of the coefficients, applied once the coefficients are solved (a bounded solve
  /// takes twice as long through its projected line searches, and the length prior keeps the
  /// coefficients far inside these bounds on any plausible gym).
  double minScale = 0.5;
  double maxScale = 2.0;
  int maxIterations = 30;   ///< of the coefficient solve
  int poseIterations = 10;  ///< of each per-frame pose solve
  /// Per-frame pose solves run in this many threads; the result is the same for any count.
  int threads = 1;

  bool isValid(std::string* why) const;
};

/// The result of the adjustment.
struct AdjustmentResult {
  bool done = false;
  SkeletonTemplate skeleton;        ///< the template with its fitted lengthScale coefficients
  std::vector<Pose> poses;          ///< per frame (a frame without estimates repeats its neighbour)
  std::vector<std::uint8_t> posed;  ///< per frame: the pose was solved on estimates
  /// RMS over solved frames of |x_j - y_j| per articulation (0 when it has no estimate), mm.
  std::vector<double> jointRms;
  double rmsResidual = 0.0;  ///< over all joints and solved frames, mm
  int calibrationFrameCount = 0;
  /// Seconds spent: calibration-frame poses, the coefficient solve, every frame's pose.
  double calibrationPoseSeconds = 0.0, coefficientSeconds = 0.0, poseSeconds = 0.0;
  /// Articulations whose coefficient no estimate constrains (set to the median).
  std::vector<int> unconstrained;
  /// Articulations whose solved coefficient fell outside [minScale, maxScale] and was clamped.
  std::vector<int> clamped;
};

/// Fits the template to per-frame joint estimates. targets[a] is the track of articulation a's
/// joint (empty or all unknown when not estimated) and targetWeights[a] its weight. rootGuess
/// (may be empty) gives per frame a lab-from-root-segment transform to start from, valid where
/// rootGuessValid is set. The template's own lengthScale values are the starting coefficients
/// of unconstrained bones only; constrained ones start from the bone means.
AdjustmentResult adjustSkeleton(const SkeletonTemplate& skeleton, const std::vector<Track>& targets,
                                const std::vector<double>& targetWeights,
                                const std::vector<Eigen::Isometry3d>& rootGuess,
                                const std::vector<std::uint8_t>& rootGuessValid,
                                const AdjustmentSettings& settings,
                                const std::function<bool(double)>& progress = {});

}  // namespace skelfit
