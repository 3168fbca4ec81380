// Writing a fitted skeleton and its marker placement as a Vicon subject (.vsk).

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <pugixml.hpp>
#include <set>
#include <sstream>

#include "ViconDocument.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Vicon.h"

namespace skelfit {

namespace {

using vicon::inQuotes;

/// The shortest text that reads back as the same double.
std::string number(double value) {
  if (value == 0.0) return "0";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string numbers(const Eigen::Vector3d& v) {
  return number(v.x()) + " " + number(v.y()) + " " + number(v.z());
}

std::string trim(const std::string& text) {
  size_t begin = 0, end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
  return text.substr(begin, end - begin);
}

bool isName(const std::string& text) {
  return !text.empty() && (std::isalpha(static_cast<unsigned char>(text[0])) || text[0] == '_') &&
         std::all_of(text.begin(), text.end(),
                     [](unsigned char c) { return std::isalnum(c) || c == '_'; });
}

/// Puts values into expression components: a component that is a plain parameter (or its
/// negation) takes the value through the parameter, unless another component already gave that
/// parameter a different value; then, and for anything else, a new parameter is made.
class Assigner {
 public:
  explicit Assigner(const ViconParameters& parameters) : parameters_(parameters) {
    for (const auto& definition : parameters.definitions()) taken_.insert(definition.name);
  }

  /// The component's text after giving it `value`; `fallback` names a new parameter.
  std::string assign(const std::string& component, double value, const std::string& fallback) {
    const std::string text = trim(component);
    double sign = 1.0;
    std::string name = text;
    if (!name.empty() && (name[0] == '-' || name[0] == '+')) {
      sign = name[0] == '-' ? -1.0 : 1.0;
      name = trim(name.substr(1));
    }
    if (isName(name) && assignable(name)) {
      const double wanted = sign * value;
      const auto it = values_.find(name);
      if (it == values_.end()) {
        values_[name] = wanted;
        return text;
      }
      if (std::abs(it->second - wanted) <= 1e-9) return text;
      // Keep the component's form: "-UpperLegLength" becomes "-UpperLegLength_RightLeg".
      if (fallbackOwner_.empty()) return fresh(fallback, value);
      std::string renamed = sign < 0 ? std::string("-") : std::string();
      renamed.append(fresh(name + "_" + fallbackOwner_, wanted));
      return renamed;
    }
    char* end = nullptr;
    const double literal = std::strtod(text.c_str(), &end);
    if (!text.empty() && end == text.c_str() + text.size() && std::abs(literal - value) <= 1e-12) {
      return text;
    }
    return fresh(fallback, value);
  }

  void setOwner(const std::string& owner) { fallbackOwner_ = owner; }
  const std::map<std::string, double>& values() const { return values_; }
  const std::vector<std::string>& created() const { return created_; }

 private:
  bool assignable(const std::string& name) const {
    const ViconParameters::Definition* definition = parameters_.find(name);
    // An unknown name is not ours to define.
    return definition && !definition->isStatic && definition->expression.empty();
  }

  std::string fresh(const std::string& base, double value) {
    std::string name = base;
    for (int k = 2; taken_.count(name); ++k) name = base + "_" + std::to_string(k);
    taken_.insert(name);
    values_[name] = value;
    created_.push_back(name);
    return name;
  }

  const ViconParameters& parameters_;
  std::set<std::string> taken_;
  std::map<std::string, double> values_;
  std::vector<std::string> created_;
  std::string fallbackOwner_;
};

/// The fitted skeleton's marker with this label (ignoring case): articulation and position.
bool findFittedMarker(const SkeletonTemplate& fitted, const std::string& label, int* articulation,
                      Eigen::Vector3d* position) {
  for (int i = 0; i < fitted.articulationCount(); ++i) {
    for (const MarkerAttachment& marker : fitted.articulation(i).markers) {
      if (!marker.localPosition) continue;
      if (marker.label.size() != label.size() ||
          !std::equal(marker.label.begin(), marker.label.end(), label.begin(),
                      [](unsigned char x, unsigned char y) {
                        return std::tolower(x) == std::tolower(y);
                      })) {
        continue;
      }
      *articulation = i;
      *position = *marker.localPosition;
      return true;
    }
  }
  return false;
}

const char* kAxisNames[] = {"X", "Y", "Z"};

std::string saveDocument(const pugi::xml_document& document, const std::string& original) {
  std::ostringstream out;
  const bool tabs = original.find("\n\t") != std::string::npos;
  document.save(out, tabs ? "\t" : "    ", pugi::format_indent, pugi::encoding_utf8);
  return out.str();
}

}  // namespace

std::string viconSubjectWithFit(const ViconSubject& subject, const SkeletonTemplate& fitted) {
  vicon::Document document(subject.document, subject.source);
  const ViconSubject base = document.subject();
  const vicon::RestFrames subjectFrames = vicon::subjectRest(base);
  const vicon::RestFrames fittedFrames = vicon::templateRest(fitted);
  const Eigen::Matrix3d align =
      vicon::modelAlignment(base, subjectFrames, fitted, fittedFrames);
  const size_t n = base.segments.size();
  std::vector<int> match(n);
  const vicon::SegmentMatcher matcher(fitted);
  for (size_t i = 0; i < n; ++i) match[i] = matcher.match(base.segments[i].name);

  // New rest positions of the matched segments (in the parent segment's frame).
  std::vector<Eigen::Vector3d> position(n);
  std::vector<bool> moved(n, false);
  for (size_t i = 0; i < n; ++i) {
    position[i] = base.segments[i].position;
    const int parent = base.segments[i].parent;
    if (parent < 0 || match[i] < 0 || match[parent] < 0) continue;
    const Eigen::Vector3d offset =
        fittedFrames.origin[match[i]] - fittedFrames.origin[match[parent]];
    position[i] = subjectFrames.rotation[parent].transpose() * (align.transpose() * offset);
    moved[i] = true;
  }
  std::vector<Eigen::Vector3d> origin(n);
  for (size_t i = 0; i < n; ++i) {
    const int parent = base.segments[i].parent;
    origin[i] = Eigen::Vector3d::Zero();
    if (parent >= 0) origin[i] = origin[parent] + subjectFrames.rotation[parent] * position[i];
  }

  Assigner assigner(document.parameters());
  auto writeVector = [&](pugi::xml_node owner, const char* attribute, const Eigen::Vector3d& value,
                         const std::string& owner_name, const std::string& fallbackStem) {
    const std::string where = "line " + std::to_string(document.line(owner)) + ": " +
                              owner.name() + " " + attribute;
    std::vector<std::string> parts = {"0", "0", "0"};
    if (pugi::xml_attribute existing = owner.attribute(attribute)) {
      parts = splitViconVector(existing.value(), 3, document.source(), where);
    }
    assigner.setOwner(owner_name);
    std::string text;
    for (int k = 0; k < 3; ++k) {
      if (k > 0) text.push_back(' ');
      text.append(assigner.assign(parts[k], value[k], fallbackStem + kAxisNames[k]));
    }
    if (!owner.attribute(attribute)) owner.append_attribute(attribute);
    owner.attribute(attribute).set_value(text.c_str());
  };

  const std::vector<vicon::SegmentNodes>& segmentNodes = document.segmentNodes();
  for (size_t i = 0; i < n; ++i) {
    if (!moved[i]) continue;
    const ViconSegment& segment = base.segments[i];
    const vicon::SegmentNodes& nodes = segmentNodes[i];
    pugi::xml_node owner = nodes.positionOwner ? nodes.positionOwner : nodes.segment;
    const char* attribute = nodes.positionOwner ? nodes.positionAttribute.c_str() : "POSITION";
    writeVector(owner, attribute, position[i], segment.name, segment.name + "_");
    if (owner == nodes.jointTemplate && nodes.joint.attribute("PRE-POSITION")) {
      // Newer files repeat the evaluated position on the joint.
      nodes.joint.attribute("PRE-POSITION").set_value(numbers(position[i]).c_str());
    }
  }

  const std::vector<vicon::MarkerNodes>& markerNodes = document.markerNodes();
  for (size_t m = 0; m < base.markers.size(); ++m) {
    const ViconMarker& marker = base.markers[m];
    int articulation = -1;
    Eigen::Vector3d local;
    if (!findFittedMarker(fitted, marker.label, &articulation, &local)) continue;
    const int s = document.findSegment(marker.segment);
    const Eigen::Vector3d model =
        fittedFrames.origin[articulation] + fittedFrames.rotation[articulation] * local;
    const Eigen::Vector3d placed =
        subjectFrames.rotation[s].transpose() * (align.transpose() * model - origin[s]);
    const std::string stem = marker.label + "_" + marker.segment + "_";
    writeVector(markerNodes[m].positionOwner, "POSITION", placed, "", stem);
  }

  // Parameter values: existing ones updated, new ones appended.
  pugi::xml_node parameters = document.model().child("Parameters");
  if (!parameters) parameters = document.model().prepend_child("Parameters");
  for (const auto& [name, value] : assigner.values()) {
    const auto existing = document.parameterNodes().find(name);
    pugi::xml_node node;
    if (existing != document.parameterNodes().end()) {
      node = existing->second;
    } else {
      node = parameters.append_child("Parameter");
      node.append_attribute("NAME").set_value(name.c_str());
    }
    if (!node.attribute("VALUE")) node.append_attribute("VALUE");
    node.attribute("VALUE").set_value(number(value).c_str());
  }
  return saveDocument(document.xml(), subject.document);
}

std::string viconSubjectFromSkeleton(const SkeletonTemplate& fitted, const std::string& name) {
  pugi::xml_document document;
  pugi::xml_node model = document.append_child("KinematicModel");
  model.append_attribute("MODEL").set_value(("SkelFit " + name).c_str());
  pugi::xml_node parameters = model.append_child("Parameters");
  pugi::xml_node skeleton = model.append_child("Skeleton");
  pugi::xml_node markerSet = model.append_child("MarkerSet");
  markerSet.append_attribute("NAME").set_value(name.c_str());
  pugi::xml_node markers = markerSet.append_child("Markers");
  markerSet.append_child("Sticks");
  auto parameter = [&](const std::string& parameterName, double value) {
    pugi::xml_node node = parameters.append_child("Parameter");
    node.append_attribute("NAME").set_value(parameterName.c_str());
    node.append_attribute("VALUE").set_value(number(value).c_str());
  };
  auto expressions = [&](const Eigen::Vector3d& value, const std::string& stem) {
    std::string text;
    for (int k = 0; k < 3; ++k) {
      std::string component = "0";
      if (value[k] != 0.0) {
        component = stem + kAxisNames[k];
        parameter(component, value[k]);
      }
      text += (k ? " " : "") + component;
    }
    return text;
  };
  std::vector<pugi::xml_node> segments;
  for (int i = 0; i < fitted.articulationCount(); ++i) {
    const Articulation& a = fitted.articulation(i);
    pugi::xml_node segment =
        (a.parent < 0 ? skeleton : segments[a.parent]).append_child("Segment");
    segments.push_back(segment);
    segment.append_attribute("NAME").set_value(a.name.c_str());
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (a.parent >= 0) offset = a.lengthScale * a.restTranslation;
    segment.append_attribute("POSITION").set_value(expressions(offset, a.name + "_").c_str());
    const Eigen::Vector3d helical =
        a.parent < 0 ? Eigen::Vector3d::Zero() : vicon::helicalVector(a.restRotation);
    segment.append_attribute("ORIENTATION").set_value(numbers(helical).c_str());
    pugi::xml_node joint;
    if (a.parent < 0) {
      joint = segment.append_child("JointFree");
    } else if (a.dofs.empty()) {
      joint = segment.append_child("JointDummy");
    } else if (a.dofs.size() == 1) {
      joint = segment.append_child("JointHinge");
      joint.append_attribute("AXIS").set_value(numbers(a.dofs[0].axis).c_str());
    } else if (a.dofs.size() == 2) {
      joint = segment.append_child("JointUniversal");
      joint.append_attribute("AXIS-PAIR")
          .set_value((numbers(a.dofs[0].axis) + " " + numbers(a.dofs[1].axis)).c_str());
    } else {
      joint = segment.append_child("JointBall");
    }
    // Segments are nested: the joint element comes before the child segments.
    segment.prepend_move(joint);
    for (const MarkerAttachment& attachment : a.markers) {
      if (!attachment.localPosition) continue;
      pugi::xml_node marker = markers.append_child("Marker");
      marker.append_attribute("NAME").set_value(attachment.label.c_str());
      marker.append_attribute("SEGMENT").set_value(a.name.c_str());
      marker.append_attribute("POSITION")
          .set_value(expressions(*attachment.localPosition, attachment.label + "_" + a.name + "_")
                         .c_str());
      marker.append_attribute("STATUS").set_value("required");
    }
  }
  std::ostringstream out;
  document.save(out, "    ", pugi::format_indent, pugi::encoding_utf8);
  return out.str();
}

}  // namespace skelfit
