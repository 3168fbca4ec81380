#pragma once
// Vicon subjects: Vicon Skeleton Templates (.vst) and calibrated Vicon Skeletons (.vsk).
//
// A subject file is XML: a KinematicModel with Parameters (named values, some defined by an
// expression), a Skeleton of nested Segments (rest position and orientation written as parameter
// expressions, one joint element each: JointFree, JointBall, JointHinge, JointUniversal,
// JointHardySpicer, JointDummy) and a MarkerSet of Markers (segment and position, in older files
// on the marker, in newer ones in a TargetSet) and Sticks. Orientations are helical vectors
// (axis times angle, radians); lengths are millimetres.
//
// Reading gives a ViconSubject. From it, viconTemplate() builds a SkeletonTemplate (segments
// renamed to the humanoid template's names where the table of docs/file-formats.md knows them)
// and viconMarkerSet() a MarkerSet converted into the segment frames of any template. Writing
// puts a fitted skeleton and its marker placement back into a subject's structure.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Subject files larger than this are refused (bytes).
constexpr size_t kMaxViconFileBytes = 16u << 20;
/// Elements nested deeper than this are refused.
constexpr int kMaxViconNesting = 128;
/// Subjects with more segments or markers than this are refused (real ones have tens).
constexpr size_t kMaxViconSegments = 10000;
constexpr size_t kMaxViconMarkers = 10000;
/// Evaluated positions and parameters beyond this magnitude (mm) are refused as absurd.
constexpr double kMaxViconMagnitude = 1.0e5;

/// The joint of a segment.
enum class ViconJointType { kFree, kBall, kHinge, kUniversal, kHardySpicer, kDummy };

/// The element name of a joint type ("JointBall").
const char* viconJointElement(ViconJointType type);

/// Evaluates one expression of Vicon parameters: numbers, names, unary minus and plus, + - * /
/// and parentheses. `lookup` gives a name's value (it may throw). `where` prefixes error
/// messages ("line 12: Segment \"LeftLeg\" POSITION"). Throws InputError (kInvalid) naming
/// `file` on a syntax error, a division by zero or a non-finite result.
double evaluateViconExpression(const std::string& text,
                               const std::function<double(const std::string&)>& lookup,
                               const std::string& file, const std::string& where);

/// Splits a vector attribute ("0 -UpperLegLength 0", "(a + b) -c 0") into its components: they
/// are separated by spaces outside parentheses, except around a binary operator; a '+' or '-'
/// after a space and directly before its operand starts a new component. Throws InputError as
/// evaluateViconExpression when the text does not have `count` components.
std::vector<std::string> splitViconVector(const std::string& text, size_t count,
                                          const std::string& file, const std::string& where);

/// The named parameters of a subject, evaluated on demand with loop detection.
class ViconParameters {
 public:
  struct Definition {
    std::string name;
    std::string expression;  ///< EXPRESSION attribute, empty when none
    bool hasValue = false;   ///< VALUE (or PRIOR) given
    double value = 0.0;
    int line = 0;
    bool isStatic = false;   ///< a StaticParameter (subject measurement)
  };

  void setFile(std::string file) { file_ = std::move(file); }
  /// Adds a definition; InputError (kInvalid) on a duplicate name.
  void add(Definition definition);
  bool contains(const std::string& name) const { return index_.count(name) > 0; }
  /// The definition of a name, or null.
  const Definition* find(const std::string& name) const {
    const auto found = index_.find(name);
    return found == index_.end() ? nullptr : &definitions_[found->second];
  }
  const std::vector<Definition>& definitions() const { return definitions_; }
  /// The value of a parameter: its expression when it has one, else its value. InputError
  /// naming the file, the line and the name when it is undefined, has no value or is defined
  /// through itself.
  double value(const std::string& name, const std::string& where) const;
  /// Evaluates an expression of these parameters.
  double evaluate(const std::string& text, const std::string& where) const;

 private:
  std::string file_;
  std::vector<Definition> definitions_;
  std::map<std::string, size_t> index_;
  mutable std::map<std::string, double> cache_;
  mutable std::vector<std::string> evaluating_;
};

/// One segment of a subject's skeleton, parents first.
struct ViconSegment {
  std::string name;
  int parent = -1;
  ViconJointType joint = ViconJointType::kDummy;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();     ///< mm, in the parent's frame
  Eigen::Vector3d orientation = Eigen::Vector3d::Zero();  ///< helical vector, radians
  std::vector<Eigen::Vector3d> axes;  ///< DOF axes: ball X Y Z (EULER-ORDER), hinge 1, pair 2
  std::vector<double> mean;           ///< the joint's MEAN, when given
  std::vector<double> covariance;     ///< the joint's COVARIANCE (row major), when given
  int line = 0;
};

/// One marker of a subject's marker set.
struct ViconMarker {
  std::string label;
  std::string segment;                                 ///< the subject's segment name
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< mm, in the segment's frame
  bool optional = false;                               ///< STATUS="optional"
  int line = 0;
};

/// A stick drawn between two markers.
struct ViconStick {
  std::string marker1, marker2;
};

/// A subject file as read.
struct ViconSubject {
  std::string source;        ///< the file, for messages
  std::string name;          ///< the file's stem
  std::string document;      ///< the XML text (kept to write the subject back)
  ViconParameters parameters;
  std::vector<ViconSegment> segments;
  std::vector<ViconMarker> markers;
  std::vector<ViconStick> sticks;

  /// Index of the segment with this name, or -1.
  int findSegment(const std::string& name) const;
};

/// True for paths ending in .vsk or .vst (any case).
bool isViconSubjectPath(const std::string& path);

/// The Vicon subject file of a trial's subject, when one lies beside the trial: `subject`
/// (MarkerMatch::subject, "Nick01" of "Nick01:LFHD") with the extension .vsk, in the trial's
/// folder, as Vicon keeps a subject's calibration with its trials. Nullopt for no such file or a
/// subject that is not a plain file name.
std::optional<std::filesystem::path> viconSubjectFileBeside(const std::filesystem::path& trial,
                                                            const std::string& subject);

/// Parses a subject document; `source` names it in errors. Throws InputError: kCorrupt
/// (malformed XML, a DOCTYPE, nesting deeper than kMaxViconNesting), kUnsupported (an unknown
/// joint type, post-joint transforms), kInvalid (duplicate names, undefined parameters, loops,
/// expressions that do not parse, absurd values), each naming the line.
ViconSubject parseViconSubject(const std::string& xml, const std::string& source);
/// Reads a subject file (at most kMaxViconFileBytes).
ViconSubject readViconSubject(const std::filesystem::path& file);

/// The humanoid template's name for a Vicon segment name ("L_Femur" -> "LeftUpLeg", "LeftToe"
/// -> "LeftToeBase", "Root" -> "Hips"), or the name itself when the table does not know it.
std::string canonicalSegmentName(const std::string& name);
/// The articulation of `skeleton` a Vicon segment name stands for: the same name, else the same
/// canonical name; -1 when none.
int matchViconSegment(const SkeletonTemplate& skeleton, const std::string& name);

/// The subject's skeleton as a template: one articulation per segment, named by
/// canonicalSegmentName (the subject's own name when two would collide), rest offsets and
/// orientations from the file (the root's orientation to the lab is left out), DOFs from the
/// joints (free root: none, its pose is free per frame; ball: 3; hinge: 1; universal and
/// Hardy-Spicer: 2; dummy: none), mirror pairs Left/Right. No markers are attached.
SkeletonTemplate viconTemplate(const ViconSubject& subject);

/// The subject's markers as a marker set for `target`: labels, segments matched by
/// matchViconSegment, STATUS kept (`optional`), weights, noisy and landmark flags from the label
/// table of docs/file-formats.md, and each nominal position converted into the target's segment
/// frame with the target's proportions (along a segment's bone the position is scaled by the
/// target's bone length over the subject's, so that none of the subject's calibrated lengths
/// enters the marker set). Throws InputError (kInvalid) naming every segment of the subject that
/// carries markers and has no match in `target`.
MarkerSet viconMarkerSet(const ViconSubject& subject, const SkeletonTemplate& target);

/// The subject file's text with `fitted` put in: each segment's rest position (a segment of the
/// subject matched to an articulation, the joint positions of the fitted skeleton at rest) and
/// each marker's position (from the fitted skeleton's marker of the same label), written as
/// Parameters (a parameter shared by segments that now differ is split: `UpperLegLength` and
/// `UpperLegLength_RightLeg`). Parameters and parts the fit does not determine are kept.
std::string viconSubjectWithFit(const ViconSubject& subject, const SkeletonTemplate& fitted);
/// A VSK document built from a fitted skeleton alone (when no subject file was given): one
/// segment per articulation, positions and marker positions as parameters.
std::string viconSubjectFromSkeleton(const SkeletonTemplate& fitted, const std::string& name);

}  // namespace skelfit
