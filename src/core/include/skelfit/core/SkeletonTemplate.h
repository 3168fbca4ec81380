#pragma once
// A skeleton template: a tree of articulations (paper section 4.1).
//
// Each articulation i has a rest transform to its parent and rotational DOFs. The transform from
// the articulation's segment frame to its parent's segment frame is
//
//   D_i = T(p_i * t_i) * R_i * Rot(a_0, q_0) * Rot(a_1, q_1) * ... * Rot(a_k, q_k)
//
// where t_i is the rest translation (mm, in the parent's frame), p_i the bone-length scale
// coefficient, R_i the rest rotation, a_j the unit DOF axes (in the articulation's frame) and q_j
// the DOF values (radians). The root articulation additionally carries the root position. The
// origin of an articulation's segment frame is its joint: the centre of rotation between the
// parent segment and this segment. The bone from joint i to child joint c is p_c * t_c.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace skelfit {

/// One rotational degree of freedom of an articulation.
struct Dof {
  std::string name;                               ///< flex, abduct, twist, ...
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit axis in the articulation's frame
  double lowerLimit = -std::numeric_limits<double>::infinity();  ///< radians
  double upperLimit = std::numeric_limits<double>::infinity();   ///< radians
  double restValue = 0.0;                                         ///< radians
};

/// How a sliding marker sits on its segment (paper section 4.1): on the circle of centre `centre`
/// and radius `radius` in the plane normal to `axis` (a bone's twist axis), at a per-frame angle
/// that the data decide. `reference` is the radial direction of its mean placement, so the
/// marker's rest point is centre + radius * reference. All in the segment frame, mm.
struct SlidingCircle {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();       ///< unit normal of the circle's plane
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();      ///< mm
  double radius = 0.0;                                   ///< mm, > 0
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();  ///< unit, perpendicular to `axis`

  /// Where the marker is when nothing says otherwise: centre + radius * reference.
  Eigen::Vector3d restPoint() const { return centre + radius * reference; }
};

/// A marker riding on a segment.
struct MarkerAttachment {
  std::string label;
  /// Nominal position in the segment frame (mm), when known.
  std::optional<Eigen::Vector3d> localPosition;
  /// Attachment weight (paper section 3.1): a normalised rigidity of the attachment, 1 by default.
  double weight = 1.0;
  /// Marker known to slide on its bone (skin, muscle, joint proximity).
  bool noisy = false;
  /// The circle the marker slides on, when the fit modelled it so (then `localPosition` is the
  /// circle's rest point); none for a marker fixed at `localPosition`.
  std::optional<SlidingCircle> circle = std::nullopt;
};

/// A node of the template tree: a joint and the segment it moves.
struct Articulation {
  std::string name;
  int parent = -1;  ///< index into SkeletonTemplate::articulations(), -1 for the root
  Eigen::Vector3d restTranslation = Eigen::Vector3d::Zero();  ///< mm, in the parent's frame
  Eigen::Quaterniond restRotation = Eigen::Quaterniond::Identity();
  std::vector<Dof> dofs;
  double lengthScale = 1.0;       ///< bone-length scale coefficient p
  std::string symmetricWith;      ///< name of the mirror articulation, if any
  std::vector<MarkerAttachment> markers;  ///< markers riding on this articulation's segment
  /// Where a leaf segment ends (BVH "End Site"), in this articulation's frame, mm; scaled too.
  std::optional<Eigen::Vector3d> endSite;
  std::string description;
};

/// A tree of articulations stored parents-first (every parent index is below its children's).
class SkeletonTemplate {
 public:
  SkeletonTemplate() = default;

  const std::string& name() const { return name_; }
  void setName(std::string name) { name_ = std::move(name); }

  const std::vector<Articulation>& articulations() const { return articulations_; }
  const Articulation& articulation(int index) const { return articulations_.at(index); }
  Articulation& articulation(int index) { return articulations_.at(index); }
  int articulationCount() const { return static_cast<int>(articulations_.size()); }

  /// Index of the articulation with this name, or -1.
  int find(const std::string& name) const;
  /// Children of an articulation, in storage order.
  std::vector<int> children(int index) const;

  /// Total number of rotational DOFs; DOFs are numbered articulation by articulation.
  int dofCount() const;
  /// Index of the first DOF of an articulation in a flat DOF vector.
  int dofOffset(int index) const;

  /// Appends an articulation. Its parent must already be present (or -1 for the first one).
  /// Throws InputError (kInvalid) on duplicate names, a bad parent or a bad DOF axis.
  int addArticulation(Articulation articulation);

  /// Checks the whole template: one root, parents before children, unique names, unit axes,
  /// limits ordered, symmetric pairs mutual, marker labels unique. Returns false and says why.
  bool isValid(std::string* why) const;

  /// Segment (articulation index) carrying the marker with this label, or -1.
  int segmentOfMarker(const std::string& label) const;

  /// Rest (all DOFs at their rest value) pose is given by restDofValues().
  std::vector<double> restDofValues() const;

 private:
  std::string name_;
  std::vector<Articulation> articulations_;
};

/// The pose of a skeleton in one frame: the root position (mm, lab) and every DOF value.
struct Pose {
  Eigen::Vector3d rootPosition = Eigen::Vector3d::Zero();
  /// Rotation applied at the root before its rest rotation and DOFs (lab from root rest frame).
  Eigen::Quaterniond rootOrientation = Eigen::Quaterniond::Identity();
  std::vector<double> dofValues;  ///< size SkeletonTemplate::dofCount(), radians
};

/// Local transform D_i of an articulation for the given DOF values (first dofs().size() entries).
Eigen::Isometry3d localTransform(const Articulation& articulation, const double* dofValues);

/// Lab transforms of every articulation's segment frame (joint at the origin) for a pose.
void forwardKinematics(const SkeletonTemplate& skeleton, const Pose& pose,
                       std::vector<Eigen::Isometry3d>* segmentToLab);

/// Lab positions of every joint for a pose.
std::vector<Eigen::Vector3d> jointPositions(const SkeletonTemplate& skeleton, const Pose& pose);

}  // namespace skelfit
