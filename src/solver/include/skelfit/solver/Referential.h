#pragma once
// Segment referential (paper section 3.3).
//
// Given the points riding on a segment (its markers and, when it has fewer than three, virtual
// markers: already estimated joint centres of the segment) with weights w_i, the frame of the
// segment in frame f is
//
//   o   = sum_i w_i x_i / sum_i w_i                       (weighted centre of mass)
//   x   = (x_a - o) / |x_a - o|                           a = argmax_i w_i |x_i - o|
//   y   = unit part of (x_b - o) orthogonal to x          b = argmax_{i != a} w_i dist(x_i, Ox)
//   z   = x cross y
//
// where the axis point a and the plane point b are chosen once, on the calibration frame (the
// first frame where all points are seen), and kept for the whole trial. In frames where some
// points are missing but at least three non-collinear ones are seen, the frame is the weighted
// rigid fit (Kabsch) of the points' mean local positions onto the seen points.

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace skelfit {

/// A point's positions over the frames of a trial, lab mm; NaN where unknown.
using Track = std::vector<Eigen::Vector3d>;

/// True when a track sample is known.
inline bool isKnown(const Eigen::Vector3d& p) { return std::isfinite(p.x()); }

/// An NaN position, the unknown sample of a Track.
Eigen::Vector3d unknownPosition();

class SegmentReferential {
 public:
  /// Builds the referential from the points' tracks (all of the same length) and weights.
  /// Returns false and says why when fewer than three points are given, no frame sees them all,
  /// or they are collinear on the calibration frame.
  bool calibrate(const std::vector<const Track*>& tracks, const std::vector<double>& weights,
                 std::string* why);

  bool isCalibrated() const { return calibrated_; }
  int calibrationFrame() const { return calibrationFrame_; }
  /// Index (into the tracks given to calibrate) of the point the x axis aims at.
  int axisPoint() const { return axisPoint_; }
  /// Index of the point the xOy plane passes through.
  int planePoint() const { return planePoint_; }
  int frameCount() const { return static_cast<int>(valid_.size()); }

  /// Whether the frame can be had in frame f.
  bool has(int frame) const { return valid_[frame] != 0; }
  /// Lab-from-segment transform in frame f (only meaningful when has(f)).
  const Eigen::Isometry3d& labFromSegment(int frame) const { return transforms_[frame]; }
  /// Mean position of each point in the referential over the frames where all are seen.
  const std::vector<Eigen::Vector3d>& localPositions() const { return local_; }
  /// RMS distance of each point from its mean local position (how rigid the set is), mm.
  const std::vector<double>& rmsDeformation() const { return deformation_; }
  /// Share of frames where the referential can be had.
  double coverage() const;

 private:
  bool calibrated_ = false;
  int calibrationFrame_ = -1;
  int axisPoint_ = -1;
  int planePoint_ = -1;
  std::vector<Eigen::Isometry3d> transforms_;
  std::vector<std::uint8_t> valid_;
  std::vector<Eigen::Vector3d> local_;
  std::vector<double> deformation_;
};

/// Weighted rigid fit: the transform T minimising sum_i w_i |T a_i - b_i|^2. Needs three
/// non-collinear points with positive weight; returns false otherwise.
bool fitRigidTransform(const std::vector<Eigen::Vector3d>& from,
                       const std::vector<Eigen::Vector3d>& to, const std::vector<double>& weights,
                       Eigen::Isometry3d* transform);

}  // namespace skelfit
