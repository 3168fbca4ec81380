#pragma once
// A captured marker trial: labelled 3D marker trajectories in millimetres.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace skelfit {

/// Labelled marker trajectories, frames x markers, in millimetres (lab coordinates of the file).
///
/// A sample is either seen (a finite position) or missing; missing samples hold NaN positions so
/// that code which forgets the mask cannot silently use a stale value.
class MarkerTrial {
 public:
  MarkerTrial() = default;
  /// An all-missing trial of the given size.
  MarkerTrial(std::vector<std::string> labels, int frameCount, double rate);

  int markerCount() const { return static_cast<int>(labels_.size()); }
  int frameCount() const { return frameCount_; }

  const std::vector<std::string>& labels() const { return labels_; }
  void setLabel(int marker, std::string label) { labels_.at(marker) = std::move(label); }
  /// Index of the marker with exactly this label, or -1.
  int markerIndex(const std::string& label) const;

  /// Frames per second (> 0).
  double rate() const { return rate_; }
  void setRate(double rate) { rate_ = rate; }
  /// Number of the first frame in the source file (C3D: 1-based, TRC: as written).
  int firstFrame() const { return firstFrame_; }
  void setFirstFrame(int first) { firstFrame_ = first; }
  /// Time in seconds of frame index f (0-based) from the start of the trial.
  double time(int frame) const { return frame / rate_; }

  /// File the trial was read from (empty when generated in memory).
  const std::string& sourceFile() const { return sourceFile_; }
  void setSourceFile(std::string file) { sourceFile_ = std::move(file); }
  /// Units the file stored positions in ("mm", "cm", "m"); positions here are always mm.
  const std::string& sourceUnits() const { return sourceUnits_; }
  void setSourceUnits(std::string units) { sourceUnits_ = std::move(units); }

  bool isMissing(int frame, int marker) const { return missing_[index(frame, marker)] != 0; }
  /// Position in mm; NaN components when missing.
  const Eigen::Vector3d& position(int frame, int marker) const {
    return positions_[index(frame, marker)];
  }
  /// Sets a seen sample (the position must be finite).
  void setPosition(int frame, int marker, const Eigen::Vector3d& position);
  /// Marks a sample missing.
  void setMissing(int frame, int marker);

  /// Share of missing samples over all frames and markers (0 when the trial is empty).
  double missingFraction() const;
  /// Number of frames in which this marker is seen.
  int seenCount(int marker) const;

  /// What the reader repaired or could not read as announced (a data section shorter than its
  /// header says, renamed duplicate labels, labels read as Latin-1), one sentence each.
  const std::vector<std::string>& warnings() const { return warnings_; }
  void addWarning(std::string warning) { warnings_.push_back(std::move(warning)); }

  /// The C3D point group a point is listed in when it is a program's model output, not a marker
  /// ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS", "MODELED_MARKERS" or a
  /// group POINT:TYPE_GROUPS names: Plug-in Gait's LKneeAngles, CentreOfMass); empty for markers.
  /// The fit leaves model outputs out.
  const std::string& pointGroup(int marker) const;
  bool isModelOutput(int marker) const { return !pointGroup(marker).empty(); }
  void setPointGroup(int marker, std::string group);
  /// Number of points that are model outputs.
  int modelOutputCount() const;

  /// Appends a marker (all samples missing) and returns its index.
  int addMarker(std::string label);
  /// Keeps frames [begin, end).
  MarkerTrial sliceFrames(int begin, int end) const;

 private:
  size_t index(int frame, int marker) const {
    return static_cast<size_t>(frame) * labels_.size() + static_cast<size_t>(marker);
  }

  std::vector<std::string> labels_;
  int frameCount_ = 0;
  double rate_ = 0.0;
  int firstFrame_ = 1;
  std::string sourceFile_;
  std::string sourceUnits_ = "mm";
  std::vector<Eigen::Vector3d> positions_;  // frame-major: [frame * markers + marker]
  std::vector<std::uint8_t> missing_;
  std::vector<std::string> warnings_;
  std::vector<std::string> pointGroups_;  // per marker, or empty: all markers
};

}  // namespace skelfit
