// Reading Vicon subject files (.vsk, .vst) and turning them into templates and marker sets.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <pugixml.hpp>
#include <set>
#include <sstream>

#include "ViconDocument.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Vicon.h"

namespace skelfit {

namespace vicon {

std::string inQuotes(const std::string& text) { return "\"" + text + "\""; }

LineIndex::LineIndex(const std::string& text) {
  starts_.push_back(0);
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') starts_.push_back(i + 1);
  }
}

int LineIndex::line(ptrdiff_t offset) const {
  if (offset < 0) return 0;
  const auto it = std::upper_bound(starts_.begin(), starts_.end(), static_cast<size_t>(offset));
  return static_cast<int>(it - starts_.begin());
}

Eigen::Quaterniond helicalRotation(const Eigen::Vector3d& helical) {
  const double angle = helical.norm();
  if (angle < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, helical / angle));
}

Eigen::Vector3d helicalVector(const Eigen::Quaterniond& rotation) {
  const Eigen::AngleAxisd axisAngle(rotation.normalized());
  if (std::abs(axisAngle.angle()) < 1e-15) return Eigen::Vector3d::Zero();
  return axisAngle.axis() * axisAngle.angle();
}

namespace {

[[noreturn]] void failAt(ErrorKind kind, const std::string& file, int line,
                         const std::string& problem) {
  throw InputError(kind, file, "line " + std::to_string(line) + ": " + problem);
}

std::vector<double> numberList(const std::string& text, const std::string& file, int line,
                               const std::string& what) {
  std::vector<double> values;
  std::istringstream in(text);
  std::string word;
  while (in >> word) {
    char* end = nullptr;
    const double value = std::strtod(word.c_str(), &end);
    if (end != word.c_str() + word.size() || !std::isfinite(value)) {
      failAt(ErrorKind::kInvalid, file, line, what + ": " + inQuotes(word) + " is not a number");
    }
    values.push_back(value);
    if (values.size() > 4096) failAt(ErrorKind::kInvalid, file, line, what + ": too many numbers");
  }
  return values;
}

Eigen::Vector3d unitAxis(const std::vector<double>& values, size_t first, const std::string& file,
                         int line, const std::string& what) {
  const Eigen::Vector3d axis(values[first], values[first + 1], values[first + 2]);
  const double norm = axis.norm();
  if (!(norm > 1e-9) || !std::isfinite(norm)) {
    failAt(ErrorKind::kInvalid, file, line, what + " is a zero axis");
  }
  return axis / norm;
}

bool isJointElement(const std::string& name) {
  return name.rfind("Joint", 0) == 0 && name != "JointTemplate";
}

}  // namespace

Document::Document(const std::string& xml, const std::string& source)
    : source_(source), text_(xml), lines_(xml) {
  if (xml.size() > kMaxViconFileBytes) {
    throw InputError(ErrorKind::kInvalid, source,
                     "the file is too large (" + std::to_string(xml.size()) + " bytes, limit " +
                         std::to_string(kMaxViconFileBytes) + ")");
  }
  const unsigned options = pugi::parse_default | pugi::parse_doctype;
  const pugi::xml_parse_result result =
      document_.load_buffer(text_.data(), text_.size(), options, pugi::encoding_utf8);
  if (!result) {
    throw InputError(ErrorKind::kCorrupt, source,
                     "line " + std::to_string(lines_.line(result.offset)) +
                         ": not well-formed XML (" + result.description() + ")");
  }
  // Depth and DOCTYPE check without recursion.
  std::vector<std::pair<pugi::xml_node, int>> stack{{document_, 0}};
  while (!stack.empty()) {
    const auto [node, depth] = stack.back();
    stack.pop_back();
    if (node.type() == pugi::node_doctype) {
      throw InputError(ErrorKind::kCorrupt, source,
                       "line " + std::to_string(line(node)) +
                           ": a DOCTYPE is not allowed in a subject file (no entity declarations)");
    }
    if (depth > kMaxViconNesting) {
      throw InputError(ErrorKind::kCorrupt, source,
                       "line " + std::to_string(line(node)) + ": elements nested deeper than " +
                           std::to_string(kMaxViconNesting) + " levels");
    }
    for (pugi::xml_node child = node.first_child(); child; child = child.next_sibling()) {
      stack.emplace_back(child, depth + 1);
    }
  }
  model_ = document_.child("KinematicModel");
  if (!model_) {
    throw InputError(ErrorKind::kCorrupt, source,
                     "not a Vicon subject: the root element must be <KinematicModel>");
  }
  readParameters();
  readSkeleton();
  readMarkers();
}

int Document::line(const pugi::xml_node& node) const { return lines_.line(node.offset_debug()); }

void Document::readParameters() {
  parameters_.setFile(source_);
  const pugi::xml_node list = model_.child("Parameters");
  for (pugi::xml_node node = list.first_child(); node; node = node.next_sibling()) {
    if (node.type() != pugi::node_element) continue;
    const std::string element = node.name();
    if (element != "Parameter" && element != "StaticParameter") continue;
    ViconParameters::Definition definition;
    definition.line = line(node);
    definition.isStatic = element == "StaticParameter";
    definition.name = node.attribute("NAME").value();
    if (definition.name.empty() || !std::all_of(definition.name.begin(), definition.name.end(),
                                                [](unsigned char c) {
                                                  return std::isalnum(c) || c == '_';
                                                }) ||
        std::isdigit(static_cast<unsigned char>(definition.name[0]))) {
      failAt(ErrorKind::kInvalid, source_, definition.line,
             element + " NAME " + inQuotes(definition.name) +
                 " is not a name (letters, digits and '_')");
    }
    definition.expression = node.attribute("EXPRESSION").value();
    const pugi::xml_attribute value =
        node.attribute("VALUE") ? node.attribute("VALUE") : node.attribute("PRIOR");
    if (value) {
      const std::vector<double> numbers = numberList(
          value.value(), source_, definition.line, "parameter " + inQuotes(definition.name));
      if (numbers.size() != 1) {
        failAt(ErrorKind::kInvalid, source_, definition.line,
               "parameter " + inQuotes(definition.name) + ": " + value.name() +
                   " must be one number");
      }
      if (!(std::abs(numbers[0]) <= kMaxViconMagnitude)) {
        failAt(ErrorKind::kInvalid, source_, definition.line,
               "parameter " + inQuotes(definition.name) + ": absurd value " + value.value());
      }
      definition.hasValue = true;
      definition.value = numbers[0];
    }
    parameters_.add(definition);
    parameterNodes_[definition.name] = node;
  }
}

Eigen::Vector3d Document::vector(const std::string& text, const std::string& where) const {
  const std::vector<std::string> parts = splitViconVector(text, 3, source_, where);
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    v[k] = parameters_.evaluate(parts[k], where);
    if (!(std::abs(v[k]) <= kMaxViconMagnitude)) {
      throw InputError(ErrorKind::kInvalid, source_,
                       where + ": absurd value " + std::to_string(v[k]) + " in " + inQuotes(text));
    }
  }
  return v;
}

void Document::readSkeleton() {
  const pugi::xml_node skeleton = model_.child("Skeleton");
  if (!skeleton) throw InputError(ErrorKind::kInvalid, source_, "the subject has no <Skeleton>");
  // Segments in document order (parents first), without recursion.
  std::vector<std::pair<pugi::xml_node, int>> stack;
  std::vector<pugi::xml_node> roots;
  for (pugi::xml_node node = skeleton.last_child(); node; node = node.previous_sibling()) {
    if (node.type() == pugi::node_element && std::string(node.name()) == "Segment") {
      stack.emplace_back(node, -1);
    }
  }
  if (stack.empty()) throw InputError(ErrorKind::kInvalid, source_, "the <Skeleton> is empty");
  if (stack.size() > 1) {
    failAt(ErrorKind::kInvalid, source_, line(stack.front().first),
           "the <Skeleton> has more than one root segment");
  }
  std::map<std::string, int> lineOfName;
  while (!stack.empty()) {
    // Plain variables, not a structured binding: lambdas below capture `node` (clang 14, which
    // scripts/fuzz.sh builds with, does not capture bindings).
    const auto node = stack.back().first;
    const auto parent = stack.back().second;
    stack.pop_back();
    SegmentNodes nodes;
    nodes.segment = node;
    ViconSegment segment;
    segment.line = line(node);
    segment.parent = parent;
    segment.name = node.attribute("NAME").value();
    const std::string here = "line " + std::to_string(segment.line) + ": Segment " +
                             inQuotes(segment.name);
    if (segment.name.empty() ||
        std::any_of(segment.name.begin(), segment.name.end(),
                    [](unsigned char c) { return std::isspace(c) || std::iscntrl(c); })) {
      failAt(ErrorKind::kInvalid, source_, segment.line,
             "Segment NAME " + inQuotes(segment.name) + " is empty or has spaces");
    }
    if (const auto [it, inserted] = lineOfName.emplace(segment.name, segment.line); !inserted) {
      failAt(ErrorKind::kInvalid, source_, segment.line,
             "Segment " + inQuotes(segment.name) + " is defined twice (also line " +
                 std::to_string(it->second) + ")");
    }
    int joints = 0;
    for (pugi::xml_node child = node.first_child(); child; child = child.next_sibling()) {
      if (child.type() != pugi::node_element) continue;
      const std::string element = child.name();
      if (element == "Segment") continue;
      if (!isJointElement(element)) continue;
      ++joints;
      nodes.joint = child;
      if (element == "JointFree") {
        segment.joint = ViconJointType::kFree;
      } else if (element == "JointBall") {
        segment.joint = ViconJointType::kBall;
      } else if (element == "JointHinge") {
        segment.joint = ViconJointType::kHinge;
      } else if (element == "JointUniversal") {
        segment.joint = ViconJointType::kUniversal;
      } else if (element == "JointHardySpicer") {
        segment.joint = ViconJointType::kHardySpicer;
      } else if (element == "JointDummy") {
        segment.joint = ViconJointType::kDummy;
      } else {
        failAt(ErrorKind::kUnsupported, source_, line(child),
               "Segment " + inQuotes(segment.name) + ": unknown joint type <" + element +
                   "> (JointFree, JointBall, JointHinge, JointUniversal, JointHardySpicer, "
                   "JointDummy are read)");
      }
    }
    if (joints != 1) {
      failAt(ErrorKind::kInvalid, source_, segment.line,
             "Segment " + inQuotes(segment.name) + " has " + std::to_string(joints) +
                 " joint elements; exactly one is needed");
    }
    if (segment.joint == ViconJointType::kFree && parent >= 0) {
      failAt(ErrorKind::kUnsupported, source_, line(nodes.joint),
             "Segment " + inQuotes(segment.name) +
                 ": a JointFree is only read on the root segment");
    }
    nodes.jointTemplate = nodes.joint.child("JointTemplate");
    const int jointLine = line(nodes.joint);
    const std::string jointHere = "line " + std::to_string(jointLine) + ": " +
                                  nodes.joint.name() + " of Segment " + inQuotes(segment.name);
    // Rest position and orientation: on the segment (older files) or the joint's PRE-*
    // (newer files; the JointTemplate holds the expressions).
    auto pick = [&](const char* segmentAttribute, const char* jointAttribute,
                    pugi::xml_node* owner, std::string* where) -> std::string {
      if (pugi::xml_attribute a = node.attribute(segmentAttribute)) {
        *owner = node;
        *where = here + " " + segmentAttribute;
        return a.value();
      }
      if (nodes.jointTemplate) {
        if (pugi::xml_attribute a = nodes.jointTemplate.attribute(jointAttribute)) {
          *owner = nodes.jointTemplate;
          *where = "line " + std::to_string(line(nodes.jointTemplate)) + ": JointTemplate of " +
                   "Segment " + inQuotes(segment.name) + " " + jointAttribute;
          return a.value();
        }
      }
      if (pugi::xml_attribute a = nodes.joint.attribute(jointAttribute)) {
        *owner = nodes.joint;
        *where = jointHere + " " + jointAttribute;
        return a.value();
      }
      *owner = pugi::xml_node();
      return "";
    };
    std::string where;
    const std::string position = pick("POSITION", "PRE-POSITION", &nodes.positionOwner, &where);
    nodes.positionAttribute = nodes.positionOwner == node ? "POSITION" : "PRE-POSITION";
    if (!position.empty()) segment.position = vector(position, where);
    const std::string orientation =
        pick("ORIENTATION", "PRE-ORIENTATION", &nodes.orientationOwner, &where);
    if (!orientation.empty()) segment.orientation = vector(orientation, where);
    if (segment.orientation.norm() > 16.0 * M_PI) {
      failAt(ErrorKind::kInvalid, source_, segment.line,
             "Segment " + inQuotes(segment.name) + ": absurd orientation");
    }
    for (const char* post : {"INVERSE-POST-POSITION", "INVERSE-POST-ORIENTATION"}) {
      if (pugi::xml_attribute a = nodes.joint.attribute(post)) {
        if (vector(a.value(), jointHere + " " + post).norm() > 1e-9) {
          failAt(ErrorKind::kUnsupported, source_, jointLine,
                 std::string(nodes.joint.name()) + " of Segment " + inQuotes(segment.name) +
                     ": a " +
                     post + " other than zero is not read");
        }
      }
    }
    // DOF axes.
    switch (segment.joint) {
      case ViconJointType::kBall: {
        std::string order = nodes.joint.attribute("EULER-ORDER").value();
        if (order.empty()) order = "XYZ";
        std::string sorted = order;
        std::sort(sorted.begin(), sorted.end());
        if (sorted != "XYZ") {
          failAt(ErrorKind::kUnsupported, source_, jointLine,
                 "Segment " + inQuotes(segment.name) + ": EULER-ORDER " + inQuotes(order) +
                     " is not a permutation of XYZ");
        }
        for (char axis : order) {
          segment.axes.push_back(Eigen::Vector3d::Unit(axis - 'X'));
        }
        break;
      }
      case ViconJointType::kHinge: {
        const std::vector<double> axis =
            numberList(nodes.joint.attribute("AXIS").value(), source_, jointLine, "AXIS");
        if (axis.size() != 3) {
          failAt(ErrorKind::kInvalid, source_, jointLine,
                 "JointHinge of Segment " + inQuotes(segment.name) + " needs an AXIS of 3 numbers");
        }
        segment.axes.push_back(unitAxis(axis, 0, source_, jointLine, "AXIS"));
        break;
      }
      case ViconJointType::kUniversal:
      case ViconJointType::kHardySpicer: {
        const std::vector<double> pair =
            numberList(nodes.joint.attribute("AXIS-PAIR").value(), source_, jointLine,
                       "AXIS-PAIR");
        if (pair.size() != 6) {
          failAt(ErrorKind::kInvalid, source_, jointLine,
                 std::string(nodes.joint.name()) + " of Segment " + inQuotes(segment.name) +
                     " needs an AXIS-PAIR of 6 numbers");
        }
        segment.axes.push_back(unitAxis(pair, 0, source_, jointLine, "AXIS-PAIR"));
        segment.axes.push_back(unitAxis(pair, 3, source_, jointLine, "AXIS-PAIR"));
        break;
      }
      default:
        break;
    }
    const size_t dofs = segment.joint == ViconJointType::kFree ? 6 : segment.axes.size();
    if (pugi::xml_attribute mean = nodes.joint.attribute("MEAN")) {
      segment.mean = numberList(mean.value(), source_, jointLine, "MEAN");
      if (segment.mean.size() != dofs) {
        failAt(ErrorKind::kInvalid, source_, jointLine,
               "Segment " + inQuotes(segment.name) + ": MEAN has " +
                   std::to_string(segment.mean.size()) + " numbers for " + std::to_string(dofs) +
                   " degrees of freedom");
      }
    }
    if (pugi::xml_attribute covariance = nodes.joint.attribute("COVARIANCE")) {
      segment.covariance = numberList(covariance.value(), source_, jointLine, "COVARIANCE");
      if (segment.covariance.size() != dofs * dofs) {
        failAt(ErrorKind::kInvalid, source_, jointLine,
               "Segment " + inQuotes(segment.name) + ": COVARIANCE has " +
                   std::to_string(segment.covariance.size()) + " numbers for " +
                   std::to_string(dofs) + " degrees of freedom");
      }
    }
    if (segments_.size() >= kMaxViconSegments) {
      failAt(ErrorKind::kInvalid, source_, segment.line,
             "more than " + std::to_string(kMaxViconSegments) + " segments");
    }
    const int index = static_cast<int>(segments_.size());
    segmentIndex_[segment.name] = index;
    segments_.push_back(segment);
    segmentNodes_.push_back(nodes);
    // Children, pushed in reverse so that they come out in document order.
    std::vector<pugi::xml_node> children;
    for (pugi::xml_node child = node.first_child(); child; child = child.next_sibling()) {
      if (child.type() == pugi::node_element && std::string(child.name()) == "Segment") {
        children.push_back(child);
      }
    }
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.emplace_back(*it, index);
  }
}

void Document::readMarkers() {
  const pugi::xml_node markerSet = model_.child("MarkerSet");
  // Newer files: segment and position of each marker in the TargetSet.
  std::map<std::string, pugi::xml_node> targets;
  for (pugi::xml_node node = model_.child("TargetSet").child("Targets").first_child(); node;
       node = node.next_sibling()) {
    if (node.type() != pugi::node_element) continue;
    if (std::string(node.name()) != "TargetLocalPointToWorldPoint") continue;
    const std::string marker = node.attribute("MARKER").value();
    if (!targets.emplace(marker, node).second) {
      failAt(ErrorKind::kInvalid, source_, line(node),
             "marker " + inQuotes(marker) + " has two targets");
    }
  }
  std::map<std::string, int> lineOfLabel;
  for (pugi::xml_node node = markerSet.child("Markers").first_child(); node;
       node = node.next_sibling()) {
    if (node.type() != pugi::node_element || std::string(node.name()) != "Marker") continue;
    ViconMarker marker;
    marker.line = line(node);
    marker.label = node.attribute("NAME").value();
    std::string lower = marker.label;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (const auto [it, inserted] = lineOfLabel.emplace(lower, marker.line); !inserted) {
      failAt(ErrorKind::kInvalid, source_, marker.line,
             "Marker " + inQuotes(marker.label) + " is defined twice (also line " +
                 std::to_string(it->second) + ")");
    }
    const std::string status = node.attribute("STATUS").value();
    if (!status.empty() && status != "required" && status != "optional") {
      failAt(ErrorKind::kInvalid, source_, marker.line,
             "Marker " + inQuotes(marker.label) + ": STATUS " + inQuotes(status) +
                 " is neither required nor optional");
    }
    marker.optional = status == "optional";
    MarkerNodes nodes;
    nodes.positionOwner = node;
    if (!node.attribute("SEGMENT")) {
      const auto target = targets.find(marker.label);
      if (target == targets.end()) {
        failAt(ErrorKind::kInvalid, source_, marker.line,
               "Marker " + inQuotes(marker.label) +
                   " has no SEGMENT and no target in the TargetSet");
      }
      nodes.positionOwner = target->second;
    }
    marker.segment = nodes.positionOwner.attribute("SEGMENT").value();
    const int ownerLine = line(nodes.positionOwner);
    if (findSegment(marker.segment) < 0) {
      failAt(ErrorKind::kInvalid, source_, ownerLine,
             "Marker " + inQuotes(marker.label) + " is on unknown segment " +
                 inQuotes(marker.segment));
    }
    const std::string where = "line " + std::to_string(ownerLine) + ": Marker " +
                              inQuotes(marker.label) + " POSITION";
    const std::string position = nodes.positionOwner.attribute("POSITION").value();
    if (!position.empty()) marker.position = vector(position, where);
    if (markers_.size() >= kMaxViconMarkers) {
      failAt(ErrorKind::kInvalid, source_, marker.line,
             "more than " + std::to_string(kMaxViconMarkers) + " markers");
    }
    markers_.push_back(marker);
    markerNodes_.push_back(nodes);
  }
  for (pugi::xml_node node = markerSet.child("Sticks").first_child(); node;
       node = node.next_sibling()) {
    if (node.type() != pugi::node_element || std::string(node.name()) != "Stick") continue;
    ViconStick stick{node.attribute("MARKER1").value(), node.attribute("MARKER2").value()};
    for (const std::string& label : {stick.marker1, stick.marker2}) {
      if (!lineOfLabel.count([&] {
            std::string lower = label;
            std::transform(lower.begin(), lower.end(), lower.begin(),
                           [](unsigned char c) { return std::tolower(c); });
            return lower;
          }())) {
        failAt(ErrorKind::kInvalid, source_, line(node),
               "Stick names unknown marker " + inQuotes(label));
      }
    }
    sticks_.push_back(stick);
  }
}

int Document::findSegment(const std::string& name) const {
  const auto found = segmentIndex_.find(name);
  return found == segmentIndex_.end() ? -1 : found->second;
}

ViconSubject Document::subject() const {
  ViconSubject subject;
  subject.source = source_;
  subject.name = std::filesystem::path(source_).stem().string();
  subject.document = text_;
  subject.parameters = parameters_;
  subject.segments = segments_;
  subject.markers = markers_;
  subject.sticks = sticks_;
  return subject;
}

}  // namespace vicon

using vicon::inQuotes;

const char* viconJointElement(ViconJointType type) {
  switch (type) {
    case ViconJointType::kFree:
      return "JointFree";
    case ViconJointType::kBall:
      return "JointBall";
    case ViconJointType::kHinge:
      return "JointHinge";
    case ViconJointType::kUniversal:
      return "JointUniversal";
    case ViconJointType::kHardySpicer:
      return "JointHardySpicer";
    case ViconJointType::kDummy:
      return "JointDummy";
  }
  return "JointDummy";
}

int ViconSubject::findSegment(const std::string& segmentName) const {
  for (size_t i = 0; i < segments.size(); ++i) {
    if (segments[i].name == segmentName) return static_cast<int>(i);
  }
  return -1;
}

bool isViconSubjectPath(const std::string& path) {
  if (path.size() < 4) return false;
  std::string extension = path.substr(path.size() - 4);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return extension == ".vsk" || extension == ".vst";
}

std::optional<std::filesystem::path> viconSubjectFileBeside(const std::filesystem::path& trial,
                                                            const std::string& subject) {
  // A subject name that is a plain file name (no folders, no dots only).
  if (subject.empty() || subject.find_first_of("/\\") != std::string::npos ||
      subject.find_first_not_of('.') == std::string::npos) {
    return std::nullopt;
  }
  const std::filesystem::path file = trial.parent_path() / (subject + ".vsk");
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) return std::nullopt;
  return file;
}

ViconSubject parseViconSubject(const std::string& xml, const std::string& source) {
  return vicon::Document(xml, source).subject();
}

ViconSubject readViconSubject(const std::filesystem::path& file) {
  return parseViconSubject(readTextFile(file, kMaxViconFileBytes), file.string());
}

// --- Segment names ------------------------------------------------------------------------------

namespace {

/// The humanoid's names of the midline segments, by Vicon variant (compared ignoring case).
const std::vector<std::pair<const char*, const char*>> kMidlineNames = {
    {"Root", "Hips"},        {"Pelvis", "Hips"},     {"Hips", "Hips"},     {"Hip", "Hips"},
    {"Abdomen", "Spine"},    {"Spine", "Spine"},     {"LowerBack", "Spine1"},
    {"Thorax", "Spine1"},    {"Chest", "Spine1"},    {"Spine1", "Spine1"}, {"UpperBack", "Spine1"},
    {"Neck", "Neck"},        {"Head", "Head"},
};

/// The humanoid's limb stems, by Vicon variant of the stem (after the side).
const std::vector<std::pair<const char*, const char*>> kLimbStems = {
    {"Collar", "Shoulder"},  {"Clavicle", "Shoulder"}, {"Clav", "Shoulder"},
    {"Shoulder", "Shoulder"}, {"Humerus", "Arm"},      {"UpperArm", "Arm"},
    {"Arm", "Arm"},          {"Elbow", "ForeArm"},     {"Radius", "ForeArm"},
    {"ForeArm", "ForeArm"},  {"LowerArm", "ForeArm"},  {"Wrist", "Hand"},
    {"Hand", "Hand"},        {"Femur", "UpLeg"},       {"Thigh", "UpLeg"},
    {"UpLeg", "UpLeg"},      {"UpperLeg", "UpLeg"},    {"Tibia", "Leg"},
    {"Shank", "Leg"},        {"Shin", "Leg"},          {"LowerLeg", "Leg"},
    {"Leg", "Leg"},          {"Foot", "Foot"},         {"Toe", "ToeBase"},
    {"Toes", "ToeBase"},     {"ToeBase", "ToeBase"},
};

bool equalIgnoringCase(const std::string& a, const std::string& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](unsigned char x, unsigned char y) {
           return std::tolower(x) == std::tolower(y);
         });
}

}  // namespace

std::string canonicalSegmentName(const std::string& name) {
  for (const auto& [variant, canonical] : kMidlineNames) {
    if (equalIgnoringCase(name, variant)) return canonical;
  }
  // Side: "Left"/"Right" or "L_"/"R_" or "L"/"R" before an upper-case letter.
  std::string side, stem;
  if (name.rfind("Left", 0) == 0 && name.size() > 4) {
    side = "Left";
    stem = name.substr(4);
  } else if (name.rfind("Right", 0) == 0 && name.size() > 5) {
    side = "Right";
    stem = name.substr(5);
  } else if (name.size() > 2 && (name[0] == 'L' || name[0] == 'R') && name[1] == '_') {
    side = name[0] == 'L' ? "Left" : "Right";
    stem = name.substr(2);
  } else if (name.size() > 1 && (name[0] == 'L' || name[0] == 'R') &&
             std::isupper(static_cast<unsigned char>(name[1]))) {
    side = name[0] == 'L' ? "Left" : "Right";
    stem = name.substr(1);
  }
  if (!side.empty()) {
    if (!stem.empty() && stem[0] == '_') stem = stem.substr(1);
    for (const auto& [variant, canonical] : kLimbStems) {
      if (equalIgnoringCase(stem, variant)) return side + canonical;
    }
  }
  return name;
}

int matchViconSegment(const SkeletonTemplate& skeleton, const std::string& name) {
  if (const int exact = skeleton.find(name); exact >= 0) return exact;
  const std::string canonical = canonicalSegmentName(name);
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    if (canonicalSegmentName(skeleton.articulation(i).name) == canonical) return i;
  }
  return -1;
}

// --- Template ------------------------------------------------------------------------------------

SkeletonTemplate viconTemplate(const ViconSubject& subject) {
  SkeletonTemplate skeleton;
  skeleton.setName(subject.name.empty() ? "vicon" : subject.name);
  // Names: canonical where unique.
  std::vector<std::string> names;
  std::map<std::string, int> uses;
  for (const ViconSegment& segment : subject.segments) ++uses[canonicalSegmentName(segment.name)];
  std::set<std::string> own;
  for (const ViconSegment& segment : subject.segments) own.insert(segment.name);
  for (const ViconSegment& segment : subject.segments) {
    const std::string canonical = canonicalSegmentName(segment.name);
    const bool clash = uses[canonical] > 1 || (canonical != segment.name && own.count(canonical));
    names.push_back(clash ? segment.name : canonical);
  }
  for (size_t i = 0; i < subject.segments.size(); ++i) {
    const ViconSegment& segment = subject.segments[i];
    Articulation articulation;
    articulation.name = names[i];
    articulation.parent = segment.parent;
    articulation.restTranslation = segment.parent < 0 ? Eigen::Vector3d::Zero() : segment.position;
    articulation.restRotation = segment.parent < 0 ? Eigen::Quaterniond::Identity()
                                                   : vicon::helicalRotation(segment.orientation);
    static const std::string kBallNames[] = {"rx", "ry", "rz"};
    for (size_t k = 0; k < segment.axes.size(); ++k) {
      Dof dof;
      dof.axis = segment.axes[k];
      if (segment.joint == ViconJointType::kBall) {
        const int axis = segment.axes[k].x() != 0 ? 0 : segment.axes[k].y() != 0 ? 1 : 2;
        dof.name = kBallNames[axis];
      } else if (segment.joint == ViconJointType::kHinge) {
        dof.name = std::string("flex");
      } else {
        dof.name = k == 0 ? "axis1" : "axis2";
      }
      articulation.dofs.push_back(dof);
    }
    articulation.description = std::string("Vicon segment ") + segment.name + " (" +
                               viconJointElement(segment.joint) + ")";
    skeleton.addArticulation(std::move(articulation));
  }
  // Mirror pairs.
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    const std::string& name = skeleton.articulation(i).name;
    std::string mirror;
    if (name.rfind("Left", 0) == 0) mirror = "Right" + name.substr(4);
    if (name.rfind("Right", 0) == 0) mirror = "Left" + name.substr(5);
    if (name.rfind("L_", 0) == 0) mirror = "R_" + name.substr(2);
    if (name.rfind("R_", 0) == 0) mirror = "L_" + name.substr(2);
    const int other = mirror.empty() ? -1 : skeleton.find(mirror);
    if (other >= 0 &&
        skeleton.articulation(other).dofs.size() == skeleton.articulation(i).dofs.size()) {
      skeleton.articulation(i).symmetricWith = mirror;
    }
  }
  return skeleton;
}

// --- Marker set ----------------------------------------------------------------------------------

namespace vicon {

RestFrames subjectRest(const ViconSubject& subject) {
  RestFrames rest;
  const size_t n = subject.segments.size();
  rest.origin.resize(n);
  rest.rotation.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const ViconSegment& segment = subject.segments[i];
    if (segment.parent < 0) {
      rest.origin[i].setZero();
      rest.rotation[i] = Eigen::Matrix3d::Identity();
    } else {
      rest.origin[i] =
          rest.origin[segment.parent] + rest.rotation[segment.parent] * segment.position;
      rest.rotation[i] =
          rest.rotation[segment.parent] * helicalRotation(segment.orientation).toRotationMatrix();
    }
  }
  return rest;
}

RestFrames templateRest(const SkeletonTemplate& skeleton) {
  RestFrames rest;
  Pose pose;
  pose.dofValues = skeleton.restDofValues();
  std::vector<Eigen::Isometry3d> frames;
  forwardKinematics(skeleton, pose, &frames);
  // The model frame is the root's.
  const Eigen::Isometry3d inverseRoot = frames.empty() ? Eigen::Isometry3d::Identity()
                                                       : frames[0].inverse();
  for (const Eigen::Isometry3d& frame : frames) {
    const Eigen::Isometry3d model = inverseRoot * frame;
    rest.origin.push_back(model.translation());
    rest.rotation.push_back(model.linear());
  }
  return rest;
}

namespace {

int findCanonical(const ViconSubject& subject, const char* canonical) {
  for (size_t i = 0; i < subject.segments.size(); ++i) {
    if (canonicalSegmentName(subject.segments[i].name) == canonical) return static_cast<int>(i);
  }
  return -1;
}

int findCanonical(const SkeletonTemplate& skeleton, const char* canonical) {
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    if (canonicalSegmentName(skeleton.articulation(i).name) == canonical) return i;
  }
  return -1;
}

/// Up (root to head) and left (right to left hip, else shoulder) of a skeleton at rest.
bool upAndLeft(const std::vector<Eigen::Vector3d>& origin, int head, int left, int right,
               Eigen::Matrix3d* frame) {
  if (head < 0 || left < 0 || right < 0) return false;
  Eigen::Vector3d up = origin[head] - origin[0];
  Eigen::Vector3d side = origin[left] - origin[right];
  if (up.norm() < 1e-6 || side.norm() < 1e-6) return false;
  up.normalize();
  side = (side - side.dot(up) * up);
  if (side.norm() < 1e-6) return false;
  side.normalize();
  frame->col(0) = side;
  frame->col(1) = up;
  frame->col(2) = side.cross(up);
  return true;
}

}  // namespace

Eigen::Matrix3d modelAlignment(const ViconSubject& subject, const RestFrames& subjectFrames,
                               const SkeletonTemplate& target, const RestFrames& targetFrames) {
  Eigen::Matrix3d subjectFrame, targetFrame;
  auto sides = [](auto& skeleton, auto&& find, int* left, int* right) {
    *left = find(skeleton, "LeftUpLeg");
    *right = find(skeleton, "RightUpLeg");
    if (*left < 0 || *right < 0) {
      *left = find(skeleton, "LeftArm");
      *right = find(skeleton, "RightArm");
    }
  };
  int subjectLeft, subjectRight, targetLeft, targetRight;
  auto findSubject = [](const ViconSubject& s, const char* c) { return findCanonical(s, c); };
  auto findTarget = [](const SkeletonTemplate& t, const char* c) { return findCanonical(t, c); };
  sides(subject, findSubject, &subjectLeft, &subjectRight);
  sides(target, findTarget, &targetLeft, &targetRight);
  int subjectHead = findCanonical(subject, "Head");
  if (subjectHead < 0) subjectHead = findCanonical(subject, "Neck");
  int targetHead = findCanonical(target, "Head");
  if (targetHead < 0) targetHead = findCanonical(target, "Neck");
  if (!upAndLeft(subjectFrames.origin, subjectHead, subjectLeft, subjectRight, &subjectFrame) ||
      !upAndLeft(targetFrames.origin, targetHead, targetLeft, targetRight, &targetFrame)) {
    return Eigen::Matrix3d::Identity();
  }
  const Eigen::Matrix3d raw = targetFrame * subjectFrame.transpose();
  // The nearest signed permutation: model axes are axis-aligned by convention.
  Eigen::Matrix3d snapped = Eigen::Matrix3d::Zero();
  for (int column = 0; column < 3; ++column) {
    Eigen::Index row;
    raw.col(column).cwiseAbs().maxCoeff(&row);
    snapped(row, column) = raw(row, column) > 0 ? 1.0 : -1.0;
  }
  if (std::abs(snapped.determinant() - 1.0) > 1e-9) return Eigen::Matrix3d::Identity();
  return snapped;
}

}  // namespace vicon

namespace vicon {

SegmentMatcher::SegmentMatcher(const SkeletonTemplate& skeleton) {
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    exact_.emplace(skeleton.articulation(i).name, i);
    canonical_.emplace(canonicalSegmentName(skeleton.articulation(i).name), i);
  }
}

int SegmentMatcher::match(const std::string& name) const {
  if (const auto found = exact_.find(name); found != exact_.end()) return found->second;
  const auto found = canonical_.find(canonicalSegmentName(name));
  return found == canonical_.end() ? -1 : found->second;
}

std::vector<std::vector<int>> subjectChildren(const ViconSubject& subject) {
  std::vector<std::vector<int>> children(subject.segments.size());
  for (size_t i = 0; i < subject.segments.size(); ++i) {
    if (subject.segments[i].parent >= 0) {
      children[subject.segments[i].parent].push_back(static_cast<int>(i));
    }
  }
  return children;
}

}  // namespace vicon

namespace {

/// The label's stem: the label without a leading side letter (LKNE -> KNE).
std::string labelStem(const std::string& label) {
  std::string upper = label;
  std::transform(upper.begin(), upper.end(), upper.begin(),
                 [](unsigned char c) { return std::toupper(c); });
  if (upper.size() > 2 && (upper[0] == 'L' || upper[0] == 'R')) return upper.substr(1);
  return upper;
}

/// Weight, noisy and landmark flags of a marker by its label (docs/file-formats.md).
void classifyMarker(MarkerSetEntry* entry) {
  static const std::set<std::string> kTracking = {"THI", "TIB", "SHN", "UPA", "FRM", "WRE", "HIP"};
  // Shoulder-girdle skin: the scapula asymmetry marker and the front and back shoulder markers
  // over the acromion. On Nick01's range of motion LFSH moves 40 mm against the upper arm's
  // markers and 42 mm against the thorax's (1st to 99th percentile of their distances): they ride
  // the scapula, which no segment of the humanoid models, so they are not held as landmarks.
  static const std::set<std::string> kScapula = {"BAK", "BAC", "FSH", "BSH"};
  static const std::set<std::string> kOverJoint = {"SHO", "ELB", "IEL", "KNE", "KNI", "ANK"};
  const std::string stem = labelStem(entry->label);
  if (kTracking.count(stem)) {
    entry->noisy = true;
    entry->landmark = false;
  } else if (kScapula.count(stem)) {
    entry->noisy = true;
    entry->landmark = false;
    entry->weight = 0.5;
  } else if (kOverJoint.count(stem)) {
    entry->weight = 0.5;
  }
}

}  // namespace

MarkerSet viconMarkerSet(const ViconSubject& subject, const SkeletonTemplate& target) {
  // Every marker-carrying segment must have a match.
  const vicon::SegmentMatcher matcher(target);
  std::map<std::string, std::vector<std::string>> unmatched;
  for (const ViconMarker& marker : subject.markers) {
    if (matcher.match(marker.segment) < 0) {
      unmatched[marker.segment].push_back(marker.label);
    }
  }
  if (!unmatched.empty()) {
    std::string list;
    for (const auto& [segment, labels] : unmatched) {
      list += (list.empty() ? "" : ", ") + inQuotes(segment) + " (";
      for (size_t k = 0; k < labels.size(); ++k) list += (k ? " " : "") + labels[k];
      list += ")";
    }
    throw InputError(ErrorKind::kInvalid, subject.source,
                     "segments with markers have no match in template " +
                         inQuotes(target.name()) + ": " + list);
  }
  const vicon::RestFrames subjectFrames = vicon::subjectRest(subject);
  const vicon::RestFrames targetFrames = vicon::templateRest(target);
  const Eigen::Matrix3d align =
      vicon::modelAlignment(subject, subjectFrames, target, targetFrames);

  const std::vector<std::vector<int>> children = vicon::subjectChildren(subject);
  // End sites: leaf segments with a JointDummy and no markers (Head_End, L_Toe_End). Their
  // position is a display constant, not a calibrated length, so they are no bone to scale along.
  std::vector<int> markerCount(subject.segments.size(), 0);
  for (const ViconMarker& marker : subject.markers) {
    const int s = subject.findSegment(marker.segment);
    if (s >= 0) ++markerCount[s];
  }
  auto isEndSite = [&](int s) {
    return children[s].empty() && markerCount[s] == 0 &&
           subject.segments[s].joint == ViconJointType::kDummy;
  };
  std::vector<std::vector<int>> targetChildren(target.articulationCount());
  for (int i = 1; i < target.articulationCount(); ++i) {
    targetChildren[target.articulation(i).parent].push_back(i);
  }
  std::map<std::string, int> segmentIndex;
  for (size_t i = 0; i < subject.segments.size(); ++i) {
    segmentIndex.emplace(subject.segments[i].name, static_cast<int>(i));
  }
  MarkerSet markerSet;
  markerSet.setName(subject.name.empty() ? "vicon" : subject.name);
  markerSet.setTemplateName(target.name());
  markerSet.setDescription("Read from the Vicon subject " +
                           std::filesystem::path(subject.source).filename().string() +
                           "; positions converted into the segment frames and proportions of "
                           "template " + inQuotes(target.name()) + ".");
  for (const ViconMarker& marker : subject.markers) {
    const int s = segmentIndex.at(marker.segment);
    const int a = matcher.match(marker.segment);
    const Articulation& articulation = target.articulation(a);
    // The marker in the target's model axes, relative to the segment's joint.
    const Eigen::Vector3d x = align * subjectFrames.rotation[s] * marker.position;
    Eigen::Vector3d converted = x;
    // Bones: the only child (or end site) of each side.
    std::vector<int> subjectKids;
    for (int child : children[s]) {
      if (!isEndSite(child)) subjectKids.push_back(child);
    }
    const std::vector<int>& targetKids = targetChildren[a];
    Eigen::Vector3d subjectBone = Eigen::Vector3d::Zero(), targetBone = Eigen::Vector3d::Zero();
    if (subjectKids.size() == 1) {
      subjectBone = align * (subjectFrames.origin[subjectKids[0]] - subjectFrames.origin[s]);
    }
    if (targetKids.size() == 1) {
      targetBone = targetFrames.origin[targetKids[0]] - targetFrames.origin[a];
    } else if (targetKids.empty() && articulation.endSite) {
      targetBone = targetFrames.rotation[a] * (articulation.lengthScale * *articulation.endSite);
    }
    if (subjectBone.norm() > 1e-6 && targetBone.norm() > 1e-6) {
      // Along the bone: scaled to the target's length; across it: kept, turned with the bone.
      const Eigen::Vector3d u = subjectBone.normalized(), v = targetBone.normalized();
      const double along = x.dot(u);
      const Eigen::Vector3d across = x - along * u;
      const Eigen::Matrix3d turn = Eigen::Quaterniond::FromTwoVectors(u, v).toRotationMatrix();
      converted = along * (targetBone.norm() / subjectBone.norm()) * v + turn * across;
    } else {
      // Several children: per model axis, the ratio of the children's extents where both sides
      // have one (above 20 mm).
      Eigen::Vector3d subjectExtent = Eigen::Vector3d::Zero();
      Eigen::Vector3d targetExtent = Eigen::Vector3d::Zero();
      for (int child : subjectKids) {
        const int match = matcher.match(subject.segments[child].name);
        if (match < 0 || target.articulation(match).parent != a) continue;
        subjectExtent +=
            (align * (subjectFrames.origin[child] - subjectFrames.origin[s])).cwiseAbs();
        targetExtent += (targetFrames.origin[match] - targetFrames.origin[a]).cwiseAbs();
      }
      for (int k = 0; k < 3; ++k) {
        if (subjectExtent[k] > 20.0 && targetExtent[k] > 20.0) {
          converted[k] *= targetExtent[k] / subjectExtent[k];
        }
      }
    }
    MarkerSetEntry entry;
    entry.label = marker.label;
    entry.segment = articulation.name;
    const Eigen::Vector3d local = targetFrames.rotation[a].transpose() * converted;
    // Keep what the file wrote when nothing changed it (round-off of the frame products).
    Eigen::Vector3d tidy = local;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(tidy[k] - marker.position[k]) < 1e-9) tidy[k] = marker.position[k];
    }
    entry.localPosition = tidy;
    entry.optional = marker.optional;
    classifyMarker(&entry);
    entry.description = "Vicon marker on segment " + marker.segment;
    try {
      markerSet.addEntry(entry);
    } catch (const InputError& error) {
      throw InputError(ErrorKind::kInvalid, subject.source,
                       "line " + std::to_string(marker.line) + ": " + error.problem());
    }
  }
  if (markerSet.size() == 0) {
    throw InputError(ErrorKind::kInvalid, subject.source, "the subject has no markers");
  }
  return markerSet;
}

}  // namespace skelfit
