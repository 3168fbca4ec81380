#pragma once
// Centre-of-rotation fits of one marker trajectory expressed in a segment referential
// (paper sections 3.4 and 3.6).
//
// Sphere (eq. 5-7): with trajectory points x_i and weights w_i,
//
//   (c, r) = argmin sum_i (w_i * (|x_i - c| - r))^2
//
// solved by Levenberg-Marquardt on the 4 unknowns, started from the closed-form algebraic fit
//   |x|^2 = 2 c.x + (r^2 - |c|^2)   (linear least squares in c and k = r^2 - |c|^2).
//
// Circle: when the trajectory is nearly planar (a hinge), the points are projected on their best
// plane (weighted centroid o, normal n = eigenvector of the smallest eigenvalue of the weighted
// scatter) and the same fit is made in 2D; the circle's centre lies on the hinge axis, whose
// direction is n. Planarity is sqrt(lambda_min / lambda_mid) of the scatter.
//
// Density weights (section 3.6): the bounding box of the trajectory is divided into k x k x k
// cells; a point in a cell holding n points weighs 1/n (normalised to mean 1), so that poorly
// populated regions (the extremes of the motion) count as much as the dwelt-in ones. A weight is
// capped at 5 times the mean so that a few isolated points cannot dominate the fit.
//
// Information: the inverse covariance of the centre, sigma^-2 (H_cc - H_cr H_rr^-1 H_rc) with
// H = J^T J of the weighted residuals at the solution and sigma^2 their variance (sum r^2 /
// (n - p)); for a circle it is the in-plane 2x2 information embedded in 3D (nothing along the
// axis). It lets centres of differently conditioned trajectories be combined (a marker lying
// near the joint, which barely moves, tells little).
//
// Precision (eq. 10-11): with alpha the arc angle the trajectory covers around the centre and
// epsilon the largest deviation of the distance to the centre, the centre is known to about
//
//   x = epsilon / (1 - cos(alpha / 2))     (valid when epsilon << r).

#include <Eigen/Core>
#include <vector>

namespace skelfit {

/// Inverse-density weights of points (mean 1) over a cellsPerAxis^3 grid on their bounding box.
std::vector<double> densityWeights(const std::vector<Eigen::Vector3d>& points, int cellsPerAxis);

/// Weighted best plane: centroid and unit normal, and the planarity sqrt(l_min / l_mid).
struct PlaneFit {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double planarity = 1.0;
  /// Square roots of the scatter eigenvalues, ascending (weighted RMS extents), mm.
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();
};
PlaneFit fitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights);

/// Result of a sphere or circle fit.
struct RotationFit {
  bool valid = false;
  bool circle = false;  ///< a circle in its plane (hinge)
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  ///< circle normal (zero for a sphere)
  double radius = 0.0;
  double rmsResidual = 0.0;   ///< weighted RMS of |x - c| - r (for a circle: in 3D), mm
  double maxDeviation = 0.0;  ///< epsilon of eq. 10: 99th percentile of ||x - c| - r|, mm
  double arcDegrees = 0.0;    ///< alpha of eq. 11: the arc the trajectory covers, degrees
  double precision = 0.0;     ///< x of eq. 11, mm (infinity when alpha is zero)
  double planarity = 1.0;     ///< of the trajectory, see fitPlane
  /// Inverse covariance of the centre (see the header comment), 1/mm^2.
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  int iterations = 0;
};

/// Closed-form algebraic sphere (weighted); invalid when the points are degenerate.
RotationFit algebraicSphere(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<double>& weights);

/// Geometric sphere fit of eq. 5-7 by Levenberg-Marquardt from the algebraic fit.
RotationFit fitSphere(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<double>& weights, int maxIterations = 50);

/// Circle fit in the best plane of the points (see the header comment).
RotationFit fitCircle(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<double>& weights, int maxIterations = 50);

/// Fills arcDegrees, maxDeviation and precision of a fit from its trajectory.
void measurePrecision(const std::vector<Eigen::Vector3d>& points, RotationFit* fit);

}  // namespace skelfit
