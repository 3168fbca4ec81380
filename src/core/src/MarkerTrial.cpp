#include "skelfit/core/MarkerTrial.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace skelfit {

namespace {
const Eigen::Vector3d kMissingPosition = Eigen::Vector3d::Constant(
    std::numeric_limits<double>::quiet_NaN());
}

MarkerTrial::MarkerTrial(std::vector<std::string> labels, int frameCount, double rate)
    : labels_(std::move(labels)), frameCount_(frameCount), rate_(rate) {
  if (frameCount < 0) throw std::invalid_argument("MarkerTrial: negative frame count");
  const size_t samples = static_cast<size_t>(frameCount) * labels_.size();
  positions_.assign(samples, kMissingPosition);
  missing_.assign(samples, 1);
}

int MarkerTrial::markerIndex(const std::string& label) const {
  for (size_t i = 0; i < labels_.size(); ++i) {
    if (labels_[i] == label) return static_cast<int>(i);
  }
  return -1;
}

void MarkerTrial::setPosition(int frame, int marker, const Eigen::Vector3d& position) {
  if (!position.allFinite()) {
    setMissing(frame, marker);
    return;
  }
  const size_t i = index(frame, marker);
  positions_[i] = position;
  missing_[i] = 0;
}

void MarkerTrial::setMissing(int frame, int marker) {
  const size_t i = index(frame, marker);
  positions_[i] = kMissingPosition;
  missing_[i] = 1;
}

double MarkerTrial::missingFraction() const {
  if (missing_.empty()) return 0.0;
  size_t count = 0;
  for (auto m : missing_) count += m;
  return static_cast<double>(count) / static_cast<double>(missing_.size());
}

int MarkerTrial::seenCount(int marker) const {
  int count = 0;
  for (int f = 0; f < frameCount_; ++f) count += isMissing(f, marker) ? 0 : 1;
  return count;
}

int MarkerTrial::addMarker(std::string label) {
  const size_t oldMarkers = labels_.size();
  std::vector<Eigen::Vector3d> positions(static_cast<size_t>(frameCount_) * (oldMarkers + 1),
                                         kMissingPosition);
  std::vector<std::uint8_t> missing(positions.size(), 1);
  for (int f = 0; f < frameCount_; ++f) {
    for (size_t m = 0; m < oldMarkers; ++m) {
      positions[f * (oldMarkers + 1) + m] = positions_[f * oldMarkers + m];
      missing[f * (oldMarkers + 1) + m] = missing_[f * oldMarkers + m];
    }
  }
  labels_.push_back(std::move(label));
  positions_ = std::move(positions);
  missing_ = std::move(missing);
  return static_cast<int>(oldMarkers);
}

const std::string& MarkerTrial::pointGroup(int marker) const {
  static const std::string kMarker;
  return marker >= 0 && static_cast<size_t>(marker) < pointGroups_.size() ? pointGroups_[marker]
                                                                          : kMarker;
}

void MarkerTrial::setPointGroup(int marker, std::string group) {
  if (marker < 0 || marker >= markerCount()) {
    throw std::out_of_range("MarkerTrial::setPointGroup: bad marker");
  }
  if (pointGroups_.size() < labels_.size()) pointGroups_.resize(labels_.size());
  pointGroups_[marker] = std::move(group);
}

int MarkerTrial::modelOutputCount() const {
  int count = 0;
  for (const std::string& group : pointGroups_) count += group.empty() ? 0 : 1;
  return count;
}

MarkerTrial MarkerTrial::sliceFrames(int begin, int end) const {
  if (begin < 0 || end > frameCount_ || begin > end) {
    throw std::out_of_range("MarkerTrial::sliceFrames: bad range");
  }
  MarkerTrial out(labels_, end - begin, rate_);
  out.firstFrame_ = firstFrame_ + begin;
  out.sourceFile_ = sourceFile_;
  out.sourceUnits_ = sourceUnits_;
  out.warnings_ = warnings_;
  out.pointGroups_ = pointGroups_;
  const size_t m = labels_.size();
  std::copy(positions_.begin() + begin * m, positions_.begin() + end * m, out.positions_.begin());
  std::copy(missing_.begin() + begin * m, missing_.begin() + end * m, out.missing_.begin());
  return out;
}

}  // namespace skelfit
