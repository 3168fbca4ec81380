#pragma once
// Internal: a parsed Vicon subject document with the XML nodes that hold each value, shared by
// the reader and the writer.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <pugixml.hpp>
#include <string>
#include <vector>

#include "skelfit/core/Vicon.h"

namespace skelfit::vicon {

std::string inQuotes(const std::string& text);
Eigen::Quaterniond helicalRotation(const Eigen::Vector3d& helical);
Eigen::Vector3d helicalVector(const Eigen::Quaterniond& rotation);

/// Line numbers of byte offsets.
class LineIndex {
 public:
  explicit LineIndex(const std::string& text);
  int line(ptrdiff_t offset) const;

 private:
  std::vector<size_t> starts_;
};

/// Where a segment's values sit in the document.
struct SegmentNodes {
  pugi::xml_node segment, joint, jointTemplate;
  pugi::xml_node positionOwner;     ///< the element holding the position expression
  std::string positionAttribute;    ///< POSITION or PRE-POSITION
  pugi::xml_node orientationOwner;
};

/// Where a marker's position sits (the Marker, or its target in the TargetSet).
struct MarkerNodes {
  pugi::xml_node positionOwner;
};

class Document {
 public:
  Document(const std::string& xml, const std::string& source);
  Document(const Document&) = delete;
  Document& operator=(const Document&) = delete;

  ViconSubject subject() const;
  int line(const pugi::xml_node& node) const;
  int findSegment(const std::string& name) const;

  pugi::xml_document& xml() { return document_; }
  pugi::xml_node model() const { return model_; }
  const std::vector<ViconSegment>& segments() const { return segments_; }
  const std::vector<SegmentNodes>& segmentNodes() const { return segmentNodes_; }
  const std::vector<ViconMarker>& markers() const { return markers_; }
  const std::vector<MarkerNodes>& markerNodes() const { return markerNodes_; }
  const ViconParameters& parameters() const { return parameters_; }
  const std::map<std::string, pugi::xml_node>& parameterNodes() const { return parameterNodes_; }
  const std::string& source() const { return source_; }

 private:
  void readParameters();
  void readSkeleton();
  void readMarkers();
  Eigen::Vector3d vector(const std::string& text, const std::string& where) const;

  std::string source_;
  std::string text_;
  LineIndex lines_;
  pugi::xml_document document_;
  pugi::xml_node model_;
  ViconParameters parameters_;
  std::map<std::string, pugi::xml_node> parameterNodes_;
  std::vector<ViconSegment> segments_;
  std::map<std::string, int> segmentIndex_;
  std::vector<SegmentNodes> segmentNodes_;
  std::vector<ViconMarker> markers_;
  std::vector<MarkerNodes> markerNodes_;
  std::vector<ViconStick> sticks_;
};

/// matchViconSegment over one template, with its names indexed once.
class SegmentMatcher {
 public:
  explicit SegmentMatcher(const SkeletonTemplate& skeleton);
  int match(const std::string& name) const;

 private:
  std::map<std::string, int> exact_, canonical_;
};

/// Children of every segment of a subject.
std::vector<std::vector<int>> subjectChildren(const ViconSubject& subject);

/// Rest frames of a skeleton in its model frame (the root's): joint origins and rotations.
struct RestFrames {
  std::vector<Eigen::Vector3d> origin;
  std::vector<Eigen::Matrix3d> rotation;
};

RestFrames subjectRest(const ViconSubject& subject);
RestFrames templateRest(const SkeletonTemplate& skeleton);

/// The rotation from the subject's model axes to the target's: the signed permutation nearest to
/// the one that aligns up (root to head) and left (right to left hip); identity when either lacks
/// those segments.
Eigen::Matrix3d modelAlignment(const ViconSubject& subject, const RestFrames& subjectFrames,
                               const SkeletonTemplate& target, const RestFrames& targetFrames);

}  // namespace skelfit::vicon
