#include "skelfit/solver/Referential.h"

#include <Eigen/SVD>
#include <limits>

namespace skelfit {

Eigen::Vector3d unknownPosition() {
  return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

bool fitRigidTransform(const std::vector<Eigen::Vector3d>& from,
                       const std::vector<Eigen::Vector3d>& to, const std::vector<double>& weights,
                       Eigen::Isometry3d* transform) {
  double total = 0.0;
  Eigen::Vector3d meanFrom = Eigen::Vector3d::Zero(), meanTo = Eigen::Vector3d::Zero();
  int used = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    if (!(weights[i] > 0.0)) continue;
    total += weights[i];
    meanFrom += weights[i] * from[i];
    meanTo += weights[i] * to[i];
    ++used;
  }
  if (used < 3) return false;
  meanFrom /= total;
  meanTo /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    if (!(weights[i] > 0.0)) continue;
    covariance += weights[i] * (to[i] - meanTo) * (from[i] - meanFrom).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  if (!(singular[1] > 1e-9 * std::max(singular[0], 1e-300))) return false;
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) correction(2, 2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * correction * svd.matrixV().transpose();
  transform->setIdentity();
  transform->linear() = rotation;
  transform->translation() = meanTo - rotation * meanFrom;
  return true;
}

namespace {

// The paper's construction from all points of a frame; false when degenerate.
bool constructFrame(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights,
                    int axisPoint, int planePoint, Eigen::Isometry3d* transform) {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    origin += weights[i] * points[i];
    total += weights[i];
  }
  if (!(total > 0.0)) return false;
  origin /= total;
  const Eigen::Vector3d toAxis = points[axisPoint] - origin;
  if (toAxis.norm() < 1e-6) return false;
  const Eigen::Vector3d x = toAxis.normalized();
  Eigen::Vector3d toPlane = points[planePoint] - origin;
  toPlane -= toPlane.dot(x) * x;
  if (toPlane.norm() < 1e-6) return false;
  const Eigen::Vector3d y = toPlane.normalized();
  transform->setIdentity();
  transform->linear().col(0) = x;
  transform->linear().col(1) = y;
  transform->linear().col(2) = x.cross(y);
  transform->translation() = origin;
  return true;
}

}  // namespace

bool SegmentReferential::calibrate(const std::vector<const Track*>& tracks,
                                   const std::vector<double>& weights, std::string* why) {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    calibrated_ = false;
    return false;
  };
  calibrated_ = false;
  const size_t n = tracks.size();
  if (n < 3) return fail("fewer than three points");
  std::vector<double> w(weights);
  for (double& value : w) value = std::max(value, 1e-6);
  const int frames = static_cast<int>(tracks[0]->size());
  auto allSeen = [&](int f) {
    for (const Track* track : tracks) {
      if (!isKnown((*track)[f])) return false;
    }
    return true;
  };
  calibrationFrame_ = -1;
  for (int f = 0; f < frames && calibrationFrame_ < 0; ++f) {
    if (allSeen(f)) calibrationFrame_ = f;
  }
  if (calibrationFrame_ < 0) return fail("no frame sees all of the segment's points");
  // Choose the axis and plane points on the calibration frame.
  std::vector<Eigen::Vector3d> points(n);
  for (size_t i = 0; i < n; ++i) points[i] = (*tracks[i])[calibrationFrame_];
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (size_t i = 0; i < n; ++i) {
    origin += w[i] * points[i];
    total += w[i];
  }
  origin /= total;
  double best = -1.0;
  for (size_t i = 0; i < n; ++i) {
    const double d = w[i] * (points[i] - origin).norm();
    if (d > best) {
      best = d;
      axisPoint_ = static_cast<int>(i);
    }
  }
  const Eigen::Vector3d x = (points[axisPoint_] - origin).normalized();
  best = -1.0;
  for (size_t i = 0; i < n; ++i) {
    if (static_cast<int>(i) == axisPoint_) continue;
    Eigen::Vector3d d = points[i] - origin;
    d -= d.dot(x) * x;
    if (w[i] * d.norm() > best) {
      best = w[i] * d.norm();
      planePoint_ = static_cast<int>(i);
    }
  }
  if (best < 1e-3) return fail("the segment's points are collinear");
  transforms_.assign(frames, Eigen::Isometry3d::Identity());
  valid_.assign(frames, 0);
  // Pass 1: frames where all points are seen.
  local_.assign(n, Eigen::Vector3d::Zero());
  int full = 0;
  for (int f = 0; f < frames; ++f) {
    if (!allSeen(f)) continue;
    for (size_t i = 0; i < n; ++i) points[i] = (*tracks[i])[f];
    if (!constructFrame(points, w, axisPoint_, planePoint_, &transforms_[f])) continue;
    valid_[f] = 1;
    ++full;
    const Eigen::Isometry3d inverse = transforms_[f].inverse();
    for (size_t i = 0; i < n; ++i) local_[i] += inverse * points[i];
  }
  if (full == 0) return fail("the segment's points are degenerate in every frame");
  for (auto& p : local_) p /= full;
  // Pass 2: frames with missing points, by rigid fit of the local model.
  std::vector<double> seenWeights(n);
  for (int f = 0; f < frames; ++f) {
    if (valid_[f]) continue;
    int seen = 0;
    for (size_t i = 0; i < n; ++i) {
      points[i] = (*tracks[i])[f];
      seenWeights[i] = isKnown(points[i]) ? w[i] : 0.0;
      if (!isKnown(points[i])) points[i].setZero();
      seen += seenWeights[i] > 0.0;
    }
    if (seen >= 3 && fitRigidTransform(local_, points, seenWeights, &transforms_[f])) valid_[f] = 1;
  }
  deformation_.assign(n, 0.0);
  std::vector<int> counts(n, 0);
  for (int f = 0; f < frames; ++f) {
    if (!valid_[f]) continue;
    const Eigen::Isometry3d inverse = transforms_[f].inverse();
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = (*tracks[i])[f];
      if (!isKnown(p)) continue;
      deformation_[i] += (inverse * p - local_[i]).squaredNorm();
      ++counts[i];
    }
  }
  for (size_t i = 0; i < n; ++i)
    deformation_[i] = counts[i] ? std::sqrt(deformation_[i] / counts[i]) : 0.0;
  calibrated_ = true;
  return true;
}

double SegmentReferential::coverage() const {
  if (valid_.empty()) return 0.0;
  int count = 0;
  for (auto v : valid_) count += v;
  return static_cast<double>(count) / valid_.size();
}

}  // namespace skelfit
