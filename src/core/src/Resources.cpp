#include "skelfit/core/Resources.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>
#include <system_error>

#include "skelfit/core/Error.h"
#include "skelfit/core/JsonDocument.h"

#ifndef SKELFIT_SOURCE_RESOURCE_DIR
#define SKELFIT_SOURCE_RESOURCE_DIR ""
#endif

namespace skelfit {

namespace {

using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;

constexpr int kTemplateVersion = 1;
constexpr int kMarkerSetVersion = 1;
constexpr const char* kTemplateFormat = "skelfit-template";
constexpr const char* kMarkerSetFormat = "skelfit-markerset";
constexpr double kDegree = std::numbers::pi / 180.0;

/// User text in an error message, quoted and bounded.
std::string inQuotes(const std::string& text) { return quotedForMessage(text, 80); }

std::string typeName(const Json& value) {
  if (value.is_number()) return "a number";
  if (value.is_null()) return "null";
  if (value.is_boolean()) return "a boolean";
  if (value.is_string()) return "a string";
  if (value.is_array()) return "an array";
  return "an object";
}

/// Where in a document a value sits, for error messages: `articulations[3] "LeftLeg": dofs[0]`.
class Where {
 public:
  Where(const std::string& source, std::string path) : source_(source), path_(std::move(path)) {}

  Where child(const std::string& part) const {
    return Where(source_, path_.empty() ? part : path_ + ": " + part);
  }
  Where element(const std::string& array, size_t index, const std::string& name = "") const {
    std::string part = array;
    part.append("[").append(std::to_string(index)).append("]");
    if (!name.empty()) part.append(" ").append(inQuotes(name));
    return child(part);
  }

  [[noreturn]] void fail(const std::string& problem,
                         ErrorKind kind = ErrorKind::kInvalid) const {
    throw InputError(kind, source_, path_.empty() ? problem : path_ + ": " + problem);
  }

 private:
  const std::string& source_;
  std::string path_;
};

/// Parses JSON text: the shared parse (nesting limit, duplicate keys refused, bounded messages).
Json parseDocument(const std::string& text, const std::string& source) {
  return parseJsonDocument(text, source);
}

void checkAllowedKeys(const Json& object, const Where& where,
                      std::initializer_list<const char*> allowed) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool known = false;
    for (const char* key : allowed) known = known || it.key() == key;
    if (known) continue;
    std::string list;
    for (const char* key : allowed) list += (list.empty() ? "" : ", ") + std::string(key);
    where.fail("unknown field " + inQuotes(it.key()) + " (expected " + list + ")");
  }
}

const Json* optionalField(const Json& object, const char* key) {
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const Json& requiredField(const Json& object, const char* key, const Where& where) {
  const Json* value = optionalField(object, key);
  if (value == nullptr) where.fail(std::string("missing field ") + inQuotes(key));
  return *value;
}

std::string asString(const Json& value, const char* key, const Where& where) {
  if (!value.is_string()) {
    where.fail(inQuotes(key) + " must be a string, not " + typeName(value));
  }
  return value.get<std::string>();
}

std::string asName(const Json& value, const char* key, const Where& where) {
  std::string name = asString(value, key, where);
  if (name.empty()) where.fail(inQuotes(key) + " must not be empty");
  if (std::any_of(name.begin(), name.end(),
                  [](unsigned char c) { return std::isspace(c) || std::iscntrl(c); })) {
    where.fail(inQuotes(key) + " " + inQuotes(name) +
               " must not contain spaces or control characters");
  }
  return name;
}

double asNumber(const Json& value, const char* key, const Where& where) {
  if (!value.is_number()) {
    where.fail(inQuotes(key) + " must be a number, not " + typeName(value));
  }
  const double number = value.get<double>();
  if (!std::isfinite(number)) where.fail(inQuotes(key) + " must be finite");
  return number;
}

bool asBool(const Json& value, const char* key, const Where& where) {
  if (!value.is_boolean()) {
    where.fail(inQuotes(key) + " must be true or false, not " + typeName(value));
  }
  return value.get<bool>();
}

Eigen::Vector3d asVector3(const Json& value, const char* key, const Where& where) {
  if (!value.is_array() || value.size() != 3) {
    where.fail(inQuotes(key) + " must be an array of 3 numbers");
  }
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!value[i].is_number()) where.fail(inQuotes(key) + " must be an array of 3 numbers");
    v[i] = value[i].get<double>();
    if (!std::isfinite(v[i])) where.fail(inQuotes(key) + " must be finite");
  }
  return v;
}

const Json& asArray(const Json& value, const char* key, const Where& where) {
  if (!value.is_array()) where.fail(inQuotes(key) + " must be an array, not " + typeName(value));
  return value;
}

const Json& asObject(const Json& value, const Where& where) {
  if (!value.is_object()) where.fail("must be an object, not " + typeName(value));
  return value;
}

/// Checks "format", "version" and "units" of a document.
void checkHeader(const Json& document, const std::string& source, const char* format,
                 int supportedVersion) {
  const Where top(source, "");
  if (!document.is_object()) top.fail("the document must be a JSON object", ErrorKind::kCorrupt);
  const Json* formatValue = optionalField(document, "format");
  if (formatValue == nullptr) {
    top.fail(std::string("missing field \"format\" (expected \"") + format + "\")");
  }
  if (!formatValue->is_string() || formatValue->get<std::string>() != format) {
    top.fail(std::string("\"format\" is ") + describeForMessage(*formatValue) + ", expected \"" + format +
             "\"");
  }
  const Json& versionValue = requiredField(document, "version", top);
  if (!versionValue.is_number_integer()) top.fail("\"version\" must be an integer");
  const long long version = versionValue.get<long long>();
  if (version > supportedVersion) {
    top.fail(std::string(format) + " version " + std::to_string(version) +
                 " was written by a newer SkelFit; this build reads versions up to " +
                 std::to_string(supportedVersion),
             ErrorKind::kVersion);
  }
  if (version < 1) top.fail("\"version\" must be at least 1");
  if (const Json* units = optionalField(document, "units")) {
    const std::string text = asString(*units, "units", top);
    if (text != "mm") {
      top.fail("\"units\" is " + inQuotes(text) + "; only \"mm\" is supported",
               ErrorKind::kUnsupported);
    }
  }
}

/// A non-zero direction, scaled to unit length unless it already is (so that a file SkelFit wrote
/// reads back bit for bit).
Eigen::Vector3d asDirection(const Json& value, const char* key, const Where& where) {
  Eigen::Vector3d v = asVector3(value, key, where);
  const double norm = v.norm();
  if (!(norm > 1e-9) || !std::isfinite(norm)) where.fail(inQuotes(key) + " must not be zero");
  if (std::abs(norm - 1.0) > 1e-12) v /= norm;
  return v;
}

/// Limits in the file: [lo, hi] in degrees, null for an unbounded side.
void parseLimits(const Json& value, const Where& where, Dof* dof) {
  if (!value.is_array() || value.size() != 2) {
    where.fail("\"limits\" must be [lower, upper] in degrees");
  }
  double bounds[2] = {-std::numeric_limits<double>::infinity(),
                      std::numeric_limits<double>::infinity()};
  for (int i = 0; i < 2; ++i) {
    if (value[i].is_null()) continue;
    if (!value[i].is_number()) {
      where.fail("\"limits\" must be [lower, upper] in degrees (numbers or null)");
    }
    bounds[i] = value[i].get<double>();
    if (!std::isfinite(bounds[i])) where.fail("\"limits\" must be finite or null");
  }
  if (bounds[0] > bounds[1]) {
    std::ostringstream out;
    out << "\"limits\" lower " << bounds[0] << " is above upper " << bounds[1];
    where.fail(out.str());
  }
  dof->lowerLimit = bounds[0] * kDegree;
  dof->upperLimit = bounds[1] * kDegree;
}

/// One DOF of an articulation; `where` is the articulation, `index` the DOF's place in "dofs".
Dof parseDof(const Json& value, const Where& where, size_t index) {
  const Where bare = where.element("dofs", index);
  asObject(value, bare);
  Dof dof;
  dof.name = asName(requiredField(value, "name", bare), "name", bare);
  const Where here = where.element("dofs", index, dof.name);
  checkAllowedKeys(value, here, {"name", "axis", "limits", "rest", "description"});
  dof.axis = asDirection(requiredField(value, "axis", here), "axis", here);
  if (const Json* limits = optionalField(value, "limits")) parseLimits(*limits, here, &dof);
  double restDegrees = 0.0;
  if (const Json* rest = optionalField(value, "rest")) restDegrees = asNumber(*rest, "rest", here);
  dof.restValue = restDegrees * kDegree;
  if (dof.restValue < dof.lowerLimit - 1e-12 || dof.restValue > dof.upperLimit + 1e-12) {
    std::ostringstream out;
    out << "\"rest\" " << restDegrees << " is outside the limits [" << dof.lowerLimit / kDegree
        << ", " << dof.upperLimit / kDegree << "]";
    here.fail(out.str());
  }
  return dof;
}

/// Rest rotation: a unit quaternion [w, x, y, z] or {"axis": [x, y, z], "angle": degrees}.
Eigen::Quaterniond parseRotation(const Json& value, const Where& where) {
  if (value.is_array()) {
    if (value.size() != 4) {
      where.fail("\"rotation\" must be a quaternion [w, x, y, z] or {\"axis\", \"angle\"}");
    }
    double q[4];
    for (int i = 0; i < 4; ++i) {
      if (!value[i].is_number()) where.fail("\"rotation\" quaternion must hold 4 numbers");
      q[i] = value[i].get<double>();
    }
    const Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
    const double norm = rotation.norm();
    if (!std::isfinite(norm) || norm < 1e-9) where.fail("\"rotation\" quaternion is zero");
    if (std::abs(norm - 1.0) > 1e-3) {
      where.fail("\"rotation\" quaternion is not unit (norm " + std::to_string(norm) + ")");
    }
    // SkeletonTemplate::addArticulation normalises it (and keeps one unit to rounding as it is).
    return rotation;
  }
  if (value.is_object()) {
    const Where here = where.child("\"rotation\"");
    checkAllowedKeys(value, here, {"axis", "angle"});
    Eigen::Vector3d axis = asVector3(requiredField(value, "axis", here), "axis", here);
    const double angle = asNumber(requiredField(value, "angle", here), "angle", here);
    if (!(axis.norm() > 1e-9)) here.fail("\"axis\" must not be zero");
    return Eigen::Quaterniond(Eigen::AngleAxisd(angle * kDegree, axis.normalized()));
  }
  where.fail("\"rotation\" must be a quaternion [w, x, y, z] or {\"axis\", \"angle\"}");
}

/// A sliding marker's circle is refused when its radius is above this (mm): no marker sits a
/// metre from its bone.
constexpr double kMaxCircleRadiusMm = 1000.0;
/// A circle's reference direction must be within this of perpendicular to its axis (degrees);
/// it is then projected onto the circle's plane.
constexpr double kCirclePerpendicularToleranceDegrees = 5.0;
/// A marker's "position" must be this close to its circle's rest point (mm).
constexpr double kCircleRestPointToleranceMm = 0.01;

/// A marker's "circle": {"axis", "centre", "radius", "reference"}; `where` is the marker.
SlidingCircle parseCircle(const Json& value, const Where& where) {
  const Where here = where.child("\"circle\"");
  asObject(value, here);
  checkAllowedKeys(value, here, {"axis", "centre", "radius", "reference"});
  SlidingCircle circle;
  circle.axis = asDirection(requiredField(value, "axis", here), "axis", here);
  circle.centre = asVector3(requiredField(value, "centre", here), "centre", here);
  circle.radius = asNumber(requiredField(value, "radius", here), "radius", here);
  if (!(circle.radius > 0.0)) here.fail("\"radius\" must be positive");
  if (circle.radius > kMaxCircleRadiusMm) {
    std::ostringstream out;
    out << "\"radius\" " << circle.radius << " mm is above the limit of " << kMaxCircleRadiusMm
        << " mm";
    here.fail(out.str());
  }
  Eigen::Vector3d reference =
      asDirection(requiredField(value, "reference", here), "reference", here);
  const double cosine = circle.axis.dot(reference);
  if (std::abs(cosine) > std::sin(kCirclePerpendicularToleranceDegrees * kDegree)) {
    std::ostringstream out;
    out << "\"reference\" is " << std::acos(std::clamp(cosine, -1.0, 1.0)) / kDegree
        << " degrees from \"axis\"; it must be within " << kCirclePerpendicularToleranceDegrees
        << " degrees of perpendicular";
    here.fail(out.str());
  }
  if (std::abs(cosine) > 1e-12) reference = (reference - circle.axis * cosine).normalized();
  circle.reference = reference;
  return circle;
}

/// One marker of an articulation; `where` is the articulation, `index` its place in "markers".
MarkerAttachment parseTemplateMarker(const Json& value, const Where& where, size_t index) {
  const Where bare = where.element("markers", index);
  asObject(value, bare);
  MarkerAttachment marker;
  marker.label = asName(requiredField(value, "label", bare), "label", bare);
  const Where here = where.element("markers", index, marker.label);
  checkAllowedKeys(value, here, {"label", "position", "weight", "noisy", "circle", "description"});
  if (const Json* position = optionalField(value, "position")) {
    marker.localPosition = asVector3(*position, "position", here);
  }
  if (const Json* circle = optionalField(value, "circle")) {
    marker.circle = parseCircle(*circle, here);
    const Eigen::Vector3d rest = marker.circle->restPoint();
    if (!marker.localPosition) {
      marker.localPosition = rest;
    } else if ((*marker.localPosition - rest).norm() > kCircleRestPointToleranceMm) {
      std::ostringstream out;
      out << "\"position\" is " << (*marker.localPosition - rest).norm()
          << " mm from the circle's rest point (centre + radius * reference)";
      here.fail(out.str());
    }
  }
  if (const Json* weight = optionalField(value, "weight")) {
    marker.weight = asNumber(*weight, "weight", here);
    if (marker.weight < 0.0) here.fail("\"weight\" must not be negative");
  }
  if (const Json* noisy = optionalField(value, "noisy")) {
    marker.noisy = asBool(*noisy, "noisy", here);
  }
  return marker;
}

/// Rounds a value written in degrees when it is within rounding error of a short decimal.
double tidyDegrees(double radians) {
  const double degrees = radians / kDegree;
  const double rounded = std::round(degrees * 1e6) / 1e6;
  return std::abs(rounded - degrees) < 1e-9 ? rounded : degrees;
}

Json vectorJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json circleJson(const SlidingCircle& circle) {
  Json item = Json::object();
  item["axis"] = vectorJson(circle.axis);
  item["centre"] = vectorJson(circle.centre);
  item["radius"] = circle.radius;
  item["reference"] = vectorJson(circle.reference);
  return item;
}

/// Indented JSON text with arrays of plain values (vectors, limits) kept on one line.
std::string dumpDocument(const Json& document) {
  const std::string text = document.dump(2);
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] == '[') {
      const size_t close = text.find_first_of("[]{}\"", i + 1);
      if (close != std::string::npos && text[close] == ']') {
        std::string inner;
        for (size_t k = i + 1; k < close; ++k) {
          if (text[k] == ' ' || text[k] == '\n') continue;
          inner += text[k];
          if (text[k] == ',') inner += ' ';
        }
        out.append("[").append(inner).append("]");
        i = close + 1;
        continue;
      }
    }
    out += text[i++];
  }
  return out + "\n";
}

bool isPathLike(const std::string& nameOrPath) {
  if (nameOrPath.find('/') != std::string::npos) return true;
  const std::string suffix = ".json";
  return nameOrPath.size() >= suffix.size() &&
         nameOrPath.compare(nameOrPath.size() - suffix.size(), suffix.size(), suffix) == 0;
}

fs::path executableDirectory() {
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (error) return {};
  return exe.parent_path();
}

bool hasResources(const fs::path& directory) {
  std::error_code error;
  return !directory.empty() && (fs::is_directory(directory / "templates", error) ||
                                fs::is_directory(directory / "markersets", error));
}

/// Names (file stems) of the bundled JSON files in a resource subdirectory, sorted.
std::vector<std::string> bundledNames(const fs::path& directory) {
  std::vector<std::string> names;
  std::error_code error;
  for (fs::directory_iterator it(directory, error), end; !error && it != end;
       it.increment(error)) {
    if (it->path().extension() == ".json") names.push_back(it->path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

/// Resolves a bundled name or a path to a file; `kind` is "template" or "marker set".
fs::path resolveResource(const std::string& nameOrPath, const char* subdirectory,
                         const char* kind) {
  if (nameOrPath.empty()) {
    throw InputError(ErrorKind::kInvalid, "", std::string("no ") + kind + " name given");
  }
  if (isPathLike(nameOrPath)) return fs::path(nameOrPath);
  const fs::path directory = resourceDirectory() / subdirectory;
  const fs::path file = directory / (nameOrPath + ".json");
  std::error_code error;
  if (fs::is_regular_file(file, error)) return file;
  const std::vector<std::string> names = bundledNames(directory);
  std::string list;
  for (const auto& name : names) list += (list.empty() ? "" : ", ") + name;
  throw InputError(ErrorKind::kIo, "",
                   std::string("unknown bundled ") + kind + " " + inQuotes(nameOrPath) +
                       (names.empty() ? " (no bundled " + std::string(kind) + "s found in " +
                                            directory.string() + "; set SKELFIT_RESOURCES)"
                                      : " (bundled: " + list + ")"));
}

/// Puts articulations in an order where every parent precedes its children, keeping the file's
/// order where it allows. Returns the file indices in that order; reports cycles.
std::vector<size_t> parentsFirstOrder(const std::vector<Articulation>& articulations,
                                      const std::vector<std::string>& parentNames,
                                      const std::map<std::string, size_t>& indexOfName,
                                      const std::string& source) {
  const size_t n = articulations.size();
  std::vector<size_t> order;
  std::vector<bool> placed(n, false);
  bool progress = true;
  while (order.size() < n && progress) {
    progress = false;
    for (size_t i = 0; i < n; ++i) {
      if (placed[i]) continue;
      const bool ready = parentNames[i].empty() || placed[indexOfName.at(parentNames[i])];
      if (!ready) continue;
      placed[i] = true;
      order.push_back(i);
      progress = true;
    }
  }
  if (order.size() == n) return order;
  // What remains hangs off a cycle: walk up from the first unplaced articulation.
  size_t start = 0;
  while (placed[start]) ++start;
  std::vector<size_t> chain;
  std::vector<int> seenAt(n, -1);
  size_t current = start;
  while (seenAt[current] < 0) {
    seenAt[current] = static_cast<int>(chain.size());
    chain.push_back(current);
    current = indexOfName.at(parentNames[current]);
  }
  std::string cycle;
  for (size_t k = static_cast<size_t>(seenAt[current]); k < chain.size(); ++k) {
    cycle += inQuotes(articulations[chain[k]].name) + " -> ";
  }
  cycle += inQuotes(articulations[current].name);
  const Where where(source, "articulations[" + std::to_string(current) + "] " +
                                inQuotes(articulations[current].name));
  where.fail("the parent links form a cycle (child -> parent): " + cycle);
}

}  // namespace

std::filesystem::path resourceDirectory() {
  if (const char* variable = std::getenv("SKELFIT_RESOURCES"); variable && *variable) {
    return fs::path(variable);
  }
  const fs::path exeDir = executableDirectory();
  if (!exeDir.empty()) {
    for (const fs::path& candidate :
         {exeDir / ".." / "share" / "skelfit", exeDir / ".." / ".." / "resources"}) {
      if (hasResources(candidate)) return candidate.lexically_normal();
    }
  }
  return fs::path(SKELFIT_SOURCE_RESOURCE_DIR);
}

std::string readTextFile(const std::filesystem::path& file, size_t maxBytes) {
  const std::string name = file.string();
  std::error_code error;
  if (fs::is_directory(file, error)) {
    throw InputError(ErrorKind::kIo, name, "is a directory, not a file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(ErrorKind::kIo, name, "cannot open the file for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(ErrorKind::kIo, name, "cannot read the file");
  if (static_cast<unsigned long long>(size) > maxBytes) {
    throw InputError(ErrorKind::kInvalid, name,
                     "the file is too large (" + std::to_string(size) + " bytes, limit " +
                         std::to_string(maxBytes) + ")");
  }
  in.seekg(0, std::ios::beg);
  std::string text(static_cast<size_t>(size), '\0');
  if (size > 0 && !in.read(text.data(), size)) {
    throw InputError(ErrorKind::kIo, name, "cannot read the file");
  }
  return text;
}

SkeletonTemplate parseTemplate(const std::string& json, const std::string& source) {
  const Json document = parseDocument(json, source);
  checkHeader(document, source, kTemplateFormat, kTemplateVersion);
  const Where top(source, "");
  checkAllowedKeys(document, top,
                   {"format", "version", "name", "units", "description", "articulations"});
  std::string templateName;
  if (const Json* name = optionalField(document, "name")) {
    templateName = asName(*name, "name", top);
  }
  const Json& list = asArray(requiredField(document, "articulations", top), "articulations", top);
  if (list.empty()) top.fail("\"articulations\" is empty");

  // First pass: each articulation on its own.
  std::vector<Articulation> articulations;
  std::vector<std::string> parentNames;
  std::vector<Where> places;
  std::map<std::string, size_t> indexOfName;
  for (size_t i = 0; i < list.size(); ++i) {
    const Json& value = list[i];
    const Where bare = top.element("articulations", i);
    asObject(value, bare);
    Articulation a;
    a.name = asName(requiredField(value, "name", bare), "name", bare);
    const Where where = top.element("articulations", i, a.name);
    checkAllowedKeys(value, where,
                     {"name", "parent", "offset", "rotation", "dofs", "scale", "symmetric", "end",
                      "description", "markers"});
    if (const auto [it, inserted] = indexOfName.emplace(a.name, i); !inserted) {
      where.fail("duplicate articulation name (also articulations[" + std::to_string(it->second) +
                 "])");
    }
    const Json& parent = requiredField(value, "parent", where);
    std::string parentName;
    if (!parent.is_null()) {
      parentName = asString(parent, "parent", where);
      if (parentName.empty()) where.fail("\"parent\" must be a name or null (for the root)");
      if (parentName == a.name) where.fail("\"parent\" is the articulation itself");
    }
    a.restTranslation = asVector3(requiredField(value, "offset", where), "offset", where);
    if (const Json* rotation = optionalField(value, "rotation")) {
      a.restRotation = parseRotation(*rotation, where);
    }
    if (const Json* dofs = optionalField(value, "dofs")) {
      asArray(*dofs, "dofs", where);
      std::set<std::string> dofNames;
      for (size_t k = 0; k < dofs->size(); ++k) {
        Dof dof = parseDof((*dofs)[k], where, k);
        if (!dofNames.insert(dof.name).second) {
          where.element("dofs", k, dof.name).fail("duplicate DOF name");
        }
        a.dofs.push_back(std::move(dof));
      }
    }
    if (const Json* scale = optionalField(value, "scale")) {
      a.lengthScale = asNumber(*scale, "scale", where);
      if (!(a.lengthScale > 0.0)) where.fail("\"scale\" must be positive");
    }
    if (const Json* symmetric = optionalField(value, "symmetric")) {
      if (!symmetric->is_null()) {
        a.symmetricWith = asName(*symmetric, "symmetric", where);
        if (a.symmetricWith == a.name) where.fail("\"symmetric\" names the articulation itself");
      }
    }
    if (const Json* end = optionalField(value, "end")) a.endSite = asVector3(*end, "end", where);
    if (const Json* description = optionalField(value, "description")) {
      a.description = asString(*description, "description", where);
    }
    if (const Json* markers = optionalField(value, "markers")) {
      asArray(*markers, "markers", where);
      for (size_t k = 0; k < markers->size(); ++k) {
        a.markers.push_back(parseTemplateMarker((*markers)[k], where, k));
      }
    }
    articulations.push_back(std::move(a));
    parentNames.push_back(parentName);
    places.push_back(where);
  }

  // Second pass: links between articulations.
  int root = -1;
  for (size_t i = 0; i < articulations.size(); ++i) {
    const Articulation& a = articulations[i];
    if (parentNames[i].empty()) {
      if (root >= 0) {
        places[i].fail("a second root (parent null); the root is already articulations[" +
                       std::to_string(root) + "] " + inQuotes(articulations[root].name));
      }
      root = static_cast<int>(i);
    } else if (indexOfName.count(parentNames[i]) == 0) {
      places[i].fail("parent " + inQuotes(parentNames[i]) + " is unknown");
    }
    if (!a.symmetricWith.empty()) {
      const auto mirror = indexOfName.find(a.symmetricWith);
      if (mirror == indexOfName.end()) {
        places[i].fail("symmetric articulation " + inQuotes(a.symmetricWith) + " is unknown");
      }
      const Articulation& other = articulations[mirror->second];
      if (other.symmetricWith != a.name) {
        places[i].fail("symmetric pair is not mutual: " + inQuotes(a.symmetricWith) +
                       (other.symmetricWith.empty()
                            ? " names no mirror"
                            : " is symmetric with " + inQuotes(other.symmetricWith)));
      }
      if (other.dofs.size() != a.dofs.size()) {
        places[i].fail("symmetric with " + inQuotes(a.symmetricWith) + " but has " +
                       std::to_string(a.dofs.size()) + " DOFs against " +
                       std::to_string(other.dofs.size()));
      }
    }
  }
  if (root < 0) top.fail("no root articulation (one must have \"parent\": null)");
  std::map<std::string, size_t> labelOwner;
  for (size_t i = 0; i < articulations.size(); ++i) {
    for (const MarkerAttachment& m : articulations[i].markers) {
      const auto [it, inserted] = labelOwner.emplace(m.label, i);
      if (!inserted) {
        places[i].fail("marker " + inQuotes(m.label) + " is also on articulations[" +
                       std::to_string(it->second) + "] " +
                       inQuotes(articulations[it->second].name));
      }
    }
  }

  const std::vector<size_t> order =
      parentsFirstOrder(articulations, parentNames, indexOfName, source);
  std::vector<int> newIndex(articulations.size(), -1);
  for (size_t k = 0; k < order.size(); ++k) newIndex[order[k]] = static_cast<int>(k);

  SkeletonTemplate skeleton;
  skeleton.setName(templateName);
  for (size_t fileIndex : order) {
    Articulation a = articulations[fileIndex];
    a.parent = parentNames[fileIndex].empty()
                   ? -1
                   : newIndex[indexOfName.at(parentNames[fileIndex])];
    try {
      skeleton.addArticulation(std::move(a));
    } catch (const InputError& error) {
      places[fileIndex].fail(error.problem());
    }
  }
  std::string why;
  if (!skeleton.isValid(&why)) top.fail(why);
  return skeleton;
}

SkeletonTemplate loadTemplate(const std::string& nameOrPath) {
  const fs::path file = resolveResource(nameOrPath, "templates", "template");
  return parseTemplate(readTextFile(file), file.string());
}

std::string templateToJson(const SkeletonTemplate& skeleton) {
  Json document = Json::object();
  document["format"] = kTemplateFormat;
  document["version"] = kTemplateVersion;
  document["name"] = skeleton.name();
  document["units"] = "mm";
  Json list = Json::array();
  for (const Articulation& a : skeleton.articulations()) {
    Json item = Json::object();
    item["name"] = a.name;
    item["parent"] = a.parent < 0 ? Json(nullptr) : Json(skeleton.articulation(a.parent).name);
    item["offset"] = vectorJson(a.restTranslation);
    if (a.restRotation.coeffs() != Eigen::Quaterniond::Identity().coeffs()) {
      const Eigen::Quaterniond& q = a.restRotation;
      item["rotation"] = Json::array({q.w(), q.x(), q.y(), q.z()});
    }
    Json dofs = Json::array();
    for (const Dof& dof : a.dofs) {
      Json d = Json::object();
      d["name"] = dof.name;
      d["axis"] = vectorJson(dof.axis);
      if (std::isfinite(dof.lowerLimit) || std::isfinite(dof.upperLimit)) {
        d["limits"] = Json::array(
            {std::isfinite(dof.lowerLimit) ? Json(tidyDegrees(dof.lowerLimit)) : Json(nullptr),
             std::isfinite(dof.upperLimit) ? Json(tidyDegrees(dof.upperLimit)) : Json(nullptr)});
      }
      d["rest"] = tidyDegrees(dof.restValue);
      dofs.push_back(std::move(d));
    }
    item["dofs"] = std::move(dofs);
    if (a.lengthScale != 1.0) item["scale"] = a.lengthScale;
    if (!a.symmetricWith.empty()) item["symmetric"] = a.symmetricWith;
    if (a.endSite) item["end"] = vectorJson(*a.endSite);
    if (!a.description.empty()) item["description"] = a.description;
    if (!a.markers.empty()) {
      Json markers = Json::array();
      for (const MarkerAttachment& m : a.markers) {
        Json mj = Json::object();
        mj["label"] = m.label;
        if (m.localPosition) mj["position"] = vectorJson(*m.localPosition);
        mj["weight"] = m.weight;
        mj["noisy"] = m.noisy;
        if (m.circle) mj["circle"] = circleJson(*m.circle);
        markers.push_back(std::move(mj));
      }
      item["markers"] = std::move(markers);
    }
    list.push_back(std::move(item));
  }
  document["articulations"] = std::move(list);
  return dumpDocument(document);
}

MarkerSet parseMarkerSet(const std::string& json, const std::string& source) {
  const Json document = parseDocument(json, source);
  checkHeader(document, source, kMarkerSetFormat, kMarkerSetVersion);
  const Where top(source, "");
  checkAllowedKeys(document, top,
                   {"format", "version", "name", "template", "units", "description", "markers",
                    "derivedPoints"});
  MarkerSet markerSet;
  markerSet.setName(asName(requiredField(document, "name", top), "name", top));
  if (const Json* templateName = optionalField(document, "template")) {
    markerSet.setTemplateName(asName(*templateName, "template", top));
  }
  if (const Json* description = optionalField(document, "description")) {
    markerSet.setDescription(asString(*description, "description", top));
  }
  const Json& list = asArray(requiredField(document, "markers", top), "markers", top);
  if (list.empty()) top.fail("\"markers\" is empty");
  for (size_t i = 0; i < list.size(); ++i) {
    const Json& value = list[i];
    const Where bare = top.element("markers", i);
    asObject(value, bare);
    MarkerSetEntry entry;
    entry.label = asName(requiredField(value, "label", bare), "label", bare);
    const Where where = top.element("markers", i, entry.label);
    checkAllowedKeys(value, where,
                     {"label", "segment", "position", "weight", "noisy", "landmark", "optional",
                      "description"});
    entry.segment = asName(requiredField(value, "segment", where), "segment", where);
    if (const Json* position = optionalField(value, "position")) {
      entry.localPosition = asVector3(*position, "position", where);
    }
    if (const Json* weight = optionalField(value, "weight")) {
      entry.weight = asNumber(*weight, "weight", where);
      if (entry.weight < 0.0) where.fail("\"weight\" must not be negative");
    }
    if (const Json* noisy = optionalField(value, "noisy")) {
      entry.noisy = asBool(*noisy, "noisy", where);
    }
    // A marker is a landmark unless it is said to be noisy, when the file does not say.
    entry.landmark = !entry.noisy;
    if (const Json* landmark = optionalField(value, "landmark")) {
      entry.landmark = asBool(*landmark, "landmark", where);
    }
    if (const Json* optional = optionalField(value, "optional")) {
      entry.optional = asBool(*optional, "optional", where);
    }
    if (const Json* description = optionalField(value, "description")) {
      entry.description = asString(*description, "description", where);
    }
    const int previous = markerSet.find(entry.label);
    if (previous >= 0) {
      where.fail("duplicate label (also markers[" + std::to_string(previous) + "] " +
                 inQuotes(markerSet.entries()[previous].label) + ")");
    }
    try {
      markerSet.addEntry(std::move(entry));
    } catch (const InputError& error) {
      where.fail(error.problem());
    }
  }
  if (const Json* derived = optionalField(document, "derivedPoints")) {
    const Json& points = asArray(*derived, "derivedPoints", top);
    for (size_t i = 0; i < points.size(); ++i) {
      const Where where = top.element("derivedPoints", i);
      const std::string label = asName(points[i], "derived point", where);
      try {
        markerSet.addDerivedPoint(label);
      } catch (const InputError& error) {
        where.fail(error.problem());
      }
    }
  }
  return markerSet;
}

MarkerSet loadMarkerSet(const std::string& nameOrPath) {
  const fs::path file = resolveResource(nameOrPath, "markersets", "marker set");
  return parseMarkerSet(readTextFile(file), file.string());
}

std::vector<std::string> bundledMarkerSetNames() {
  return bundledNames(resourceDirectory() / "markersets");
}

std::optional<MarkerSetFit> bestBundledMarkerSet(const std::vector<std::string>& labels) {
  int labelled = 0;
  for (const std::string& label : labels) labelled += MarkerSet::isUnlabelled(label) ? 0 : 1;
  std::optional<MarkerSetFit> best;
  for (const std::string& name : bundledMarkerSetNames()) {
    std::optional<MarkerSet> set;
    try {
      set = loadMarkerSet(name);
    } catch (const InputError&) {
      continue;  // a broken bundled file is not offered; it must not stop the trial's work
    }
    const MarkerMatch match = set->match(labels);
    const MarkerSetFit fit{name, match.matchedCount(), static_cast<int>(set->entries().size()),
                           match.subject, labelled};
    // Ties go to the smaller set: it explains the same markers with fewer absent ones.
    if (fit.matched > 0 &&
        (!best || fit.matched > best->matched ||
         (fit.matched == best->matched && fit.entries < best->entries))) {
      best = fit;
    }
  }
  return best;
}

std::string markerSetToJson(const MarkerSet& markerSet) {
  Json document = Json::object();
  document["format"] = kMarkerSetFormat;
  document["version"] = kMarkerSetVersion;
  document["name"] = markerSet.name();
  if (!markerSet.templateName().empty()) document["template"] = markerSet.templateName();
  document["units"] = "mm";
  if (!markerSet.description().empty()) document["description"] = markerSet.description();
  Json list = Json::array();
  for (const MarkerSetEntry& entry : markerSet.entries()) {
    Json item = Json::object();
    item["label"] = entry.label;
    item["segment"] = entry.segment;
    if (entry.localPosition) item["position"] = vectorJson(*entry.localPosition);
    item["weight"] = entry.weight;
    item["noisy"] = entry.noisy;
    // Written only when they differ from what a reader assumes, so older files stay as they were.
    if (entry.landmark == entry.noisy) item["landmark"] = entry.landmark;
    if (entry.optional) item["optional"] = true;
    if (!entry.description.empty()) item["description"] = entry.description;
    list.push_back(std::move(item));
  }
  document["markers"] = std::move(list);
  if (!markerSet.derivedPoints().empty()) document["derivedPoints"] = markerSet.derivedPoints();
  return dumpDocument(document);
}

}  // namespace skelfit
