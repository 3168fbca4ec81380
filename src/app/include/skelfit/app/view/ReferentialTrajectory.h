#pragma once
// A marker's trajectory expressed in a segment's referential (paper section 3.3, Fig. 6 and 11),
// with the centre-of-rotation fit the last local fit made of it there. No widgets here.

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/solver/Referential.h"
#include "skelfit/solver/SphereFit.h"

namespace skelfit::app {

class Document;

/// The trajectory of one trial marker in the referential of one segment.
///
/// The referential is the local stage's (SegmentReferential, calibrated on the first frame where
/// all its points are seen): the segment's markers (those the last fit assigned to it, else the
/// document's assignment), weighted by their attachment weight (times the noisy factor for
/// noisy-class markers) as the local stage weights them; a segment with fewer than three markers
/// adds the last fit's estimated centres of its own joint and its children's joints as virtual
/// markers.
struct ReferentialTrajectory {
  int marker = -1;
  int segment = -1;
  SegmentReferential referential;
  /// Per frame, the marker in the referential, labFromSegment(f)^-1 x(f); NaN where the marker
  /// is missing or the referential cannot be had.
  std::vector<Eigen::Vector3d> local;
  /// The sphere or circle the last local fit fitted to this trajectory in this referential.
  std::optional<RotationFit> fit;
  /// The joint that fit belongs to (articulation) and its centre in the referential.
  int joint = -1;
  std::optional<Eigen::Vector3d> jointLocal;

  /// The trajectory carried by the segment as it stands in `frame`: labFromSegment(frame) * p
  /// for every known local point p (NaN kept). Empty when the referential is not had there.
  std::vector<Eigen::Vector3d> placedAt(int frame) const;
  /// labFromSegment(frame), when the referential is had there.
  std::optional<Eigen::Isometry3d> poseAt(int frame) const;
};

/// The trajectory of `marker` in `segment`'s referential (an articulation of the document's
/// template). Nothing, and why, when the document has no trial or template, the indices are out
/// of range, or the segment has too few points for a referential.
std::optional<ReferentialTrajectory> referentialTrajectory(const Document& document, int marker,
                                                           int segment, std::string* why);

}  // namespace skelfit::app
