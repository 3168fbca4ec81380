#include "skelfit/core/Project.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>
#include <system_error>

#include "skelfit/core/Error.h"
#include "skelfit/core/JsonDocument.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Sha256.h"
#include "skelfit/core/TrialIO.h"

#ifndef SKELFIT_VERSION
#define SKELFIT_VERSION ""
#endif

namespace skelfit {

namespace {

using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;

constexpr const char* kFormat = "skelfit-project";
constexpr int kMaxSearchDepth = 8;
constexpr int kMaxSearchEntries = 20000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// User text in an error message, quoted and bounded.
std::string inQuotes(const std::string& text) { return quotedForMessage(text, 80); }

std::string describe(const Json& value) {
  if (value.is_null()) return "null";
  if (value.is_boolean()) return "a boolean";
  if (value.is_number()) return "a number";
  if (value.is_string()) return "a string";
  if (value.is_array()) return "an array";
  return "an object";
}

bool isHexDigest(const std::string& text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

/// A location in the document being read ("trials[2].solve.status") and the file it is in.
class Location {
 public:
  Location(const std::string& file, std::string path) : file_(file), path_(std::move(path)) {}

  Location field(const std::string& key) const {
    const std::string part = shortenedForMessage(key, 80);
    return Location(file_, path_.empty() ? part : path_ + "." + part);
  }
  Location element(size_t index) const {
    return Location(file_, path_ + "[" + std::to_string(index) + "]");
  }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& problem, ErrorKind kind = ErrorKind::kInvalid) const {
    throw InputError(kind, file_, path_.empty() ? problem : path_ + ": " + problem);
  }

 private:
  const std::string& file_;
  std::string path_;
};

/// Parses JSON: the shared parse (nesting limit, duplicate keys refused, bounded messages); a
/// document that ends early is kTruncated, other syntax errors kCorrupt.
Json parseJson(const std::string& text, const std::string& file) {
  return parseJsonDocument(text, file);
}

// ---- typed access with locations ------------------------------------------------------------

const Json& expectObject(const Json& value, const Location& where) {
  if (!value.is_object()) where.fail("must be an object, not " + describe(value));
  return value;
}

const Json& expectArray(const Json& value, const Location& where) {
  if (!value.is_array()) where.fail("must be an array, not " + describe(value));
  return value;
}

void allowOnly(const Json& object, const Location& where,
               std::initializer_list<const char*> allowed) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (std::none_of(allowed.begin(), allowed.end(),
                     [&](const char* key) { return it.key() == key; })) {
      std::string list;
      for (const char* key : allowed) list += (list.empty() ? "" : ", ") + std::string(key);
      where.fail("unknown field " + inQuotes(it.key()) + " (expected one of " + list + ")");
    }
  }
}

const Json* find(const Json& object, const char* key) {
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const Json& require(const Json& object, const char* key, const Location& where) {
  const Json* value = find(object, key);
  if (value == nullptr) where.fail("missing field " + inQuotes(key));
  return *value;
}

std::string readString(const Json& value, const Location& where) {
  if (!value.is_string()) where.fail("must be a string, not " + describe(value));
  return value.get<std::string>();
}

std::string readOptionalString(const Json& object, const char* key, const Location& where) {
  const Json* value = find(object, key);
  return value == nullptr ? std::string() : readString(*value, where.field(key));
}

bool readBool(const Json& value, const Location& where) {
  if (!value.is_boolean()) where.fail("must be true or false, not " + describe(value));
  return value.get<bool>();
}

double readNumber(const Json& value, const Location& where) {
  if (!value.is_number()) where.fail("must be a number, not " + describe(value));
  return value.get<double>();
}

/// A number where unknown values are null: null reads as NaN.
double readOptionalNumber(const Json& object, const char* key, const Location& where) {
  const Json* value = find(object, key);
  if (value == nullptr || value->is_null()) return kNaN;
  return readNumber(*value, where.field(key));
}

long long readInteger(const Json& value, const Location& where, long long lowest,
                      long long highest) {
  if (!value.is_number_integer()) where.fail("must be an integer, not " + describe(value));
  if (value.is_number_unsigned() &&
      value.get<std::uint64_t>() > static_cast<std::uint64_t>(highest)) {
    where.fail("must be at most " + std::to_string(highest));
  }
  const long long number = value.get<long long>();
  if (number < lowest || number > highest) {
    where.fail("must be between " + std::to_string(lowest) + " and " + std::to_string(highest));
  }
  return number;
}

/// null for unknown (non-finite) numbers.
Json numberOrNull(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

// ---- migration ------------------------------------------------------------------------------

bool looksLikePath(const std::string& nameOrPath) {
  const std::string suffix = ".json";
  return nameOrPath.find('/') != std::string::npos ||
         (nameOrPath.size() >= suffix.size() &&
          nameOrPath.compare(nameOrPath.size() - suffix.size(), suffix.size(), suffix) == 0);
}

/// Version 0 (the pre-release layout): {"trial": path, "template": name or path, "markerset":
/// name or path, "threshold": mm, "notes": text}. Becomes the version 1 layout.
Json migrateFromVersion0(const Json& old, const Location& top) {
  allowOnly(old, top,
            {"format", "version", "trial", "template", "markerset", "threshold", "notes"});
  Json migrated = Json::object();
  migrated["format"] = kFormat;
  migrated["version"] = 1;
  if (const Json* trial = find(old, "trial")) {
    migrated["gym"] = {{"path", readString(*trial, top.field("trial"))}};
  }
  const auto resource = [&](const char* oldKey, const char* newKey) {
    if (const Json* value = find(old, oldKey)) {
      const std::string text = readString(*value, top.field(oldKey));
      migrated[newKey] = {{looksLikePath(text) ? "file" : "bundled", text}};
    }
  };
  resource("template", "template");
  resource("markerset", "markerSet");
  if (const Json* threshold = find(old, "threshold")) {
    migrated["partition"] = {{"threshold", *threshold}};
  }
  if (const Json* notes = find(old, "notes")) migrated["notes"] = *notes;
  return migrated;
}

/// Brings a document of any supported version to the current layout, one version at a time.
Json migrate(Json document, long long version, const Location& top) {
  if (version == 0) {
    document = migrateFromVersion0(document, top);
    version = 1;
  }
  return document;
}

// ---- reading --------------------------------------------------------------------------------

struct Reader {
  const std::string& file;  // the name used in errors
  fs::path base;            // the project file the paths are relative to

  TrialReference trialReference(const Json& object, const Location& where) const {
    TrialReference reference;
    const Location pathAt = where.field("path");
    const std::string stored = readString(require(object, "path", where), pathAt);
    if (stored.empty()) pathAt.fail("must not be empty");
    reference.path = resolveTrialPath(base, fs::path(stored));
    const Json* digest = find(object, "sha256");
    if (digest != nullptr && !digest->is_null()) {
      reference.sha256 = readString(*digest, where.field("sha256"));
      if (!isHexDigest(reference.sha256)) {
        where.field("sha256").fail("must be 64 lower-case hexadecimal digits");
      }
      reference.size = static_cast<std::uint64_t>(
          readInteger(require(object, "size", where), where.field("size"), 0,
                      std::numeric_limits<long long>::max()));
    } else if (const Json* size = find(object, "size"); size != nullptr && !size->is_null()) {
      readInteger(*size, where.field("size"), 0, std::numeric_limits<long long>::max());
    }
    return reference;
  }

  TrialSolveState solveState(const Json& value, const Location& where) const {
    expectObject(value, where);
    allowOnly(value, where, {"status", "message", "skeleton"});
    TrialSolveState state;
    const std::string status = readString(require(value, "status", where), where.field("status"));
    if (status == "not-solved") {
      state.status = SolveStatus::kNotSolved;
    } else if (status == "solved") {
      state.status = SolveStatus::kSolved;
    } else if (status == "failed") {
      state.status = SolveStatus::kFailed;
    } else {
      where.field("status").fail(inQuotes(status) +
                                 " is not one of \"not-solved\", \"solved\", \"failed\"");
    }
    state.message = readOptionalString(value, "message", where);
    const Json* skeleton = find(value, "skeleton");
    if (skeleton != nullptr && !skeleton->is_null()) {
      state.skeletonSha256 = readString(*skeleton, where.field("skeleton"));
      if (!isHexDigest(state.skeletonSha256)) {
        where.field("skeleton").fail("must be 64 lower-case hexadecimal digits");
      }
    }
    return state;
  }

  /// Runs a resource parser on an embedded document, reporting its errors at `where`.
  template <class Resource, class Parse>
  Resource embedded(const Json& document, const Location& where, Parse parse) const {
    try {
      return parse(document.dump(), file);
    } catch (const InputError& error) {
      throw InputError(error.kind(), file, where.path() + ": " + error.problem());
    }
  }

  template <class Resource, class Parse, class Load>
  ProjectResource<Resource> resource(const Json& value, const Location& where, Parse parse,
                                     Load load) const {
    expectObject(value, where);
    allowOnly(value, where, {"bundled", "file", "document"});
    ProjectResource<Resource> result;
    const Json* bundled = find(value, "bundled");
    const Json* source = find(value, "file");
    if (bundled != nullptr && source != nullptr) where.fail("has both \"bundled\" and \"file\"");
    if (bundled != nullptr) {
      result.origin = ResourceOrigin::kBundled;
      result.bundledName = readString(*bundled, where.field("bundled"));
      if (result.bundledName.empty()) where.field("bundled").fail("must not be empty");
    } else if (source != nullptr) {
      result.origin = ResourceOrigin::kFile;
      const std::string stored = readString(*source, where.field("file"));
      if (stored.empty()) where.field("file").fail("must not be empty");
      result.file = resolveTrialPath(base, fs::path(stored));
    }
    if (const Json* document = find(value, "document")) {
      result.value = embedded<Resource>(*document, where.field("document"), parse);
    } else if (result.origin == ResourceOrigin::kEmbedded) {
      where.fail("missing field \"document\"");
    } else {
      // A hand-written or migrated project: take the document from its origin now.
      const Location at =
          where.field(result.origin == ResourceOrigin::kBundled ? "bundled" : "file");
      try {
        result.value = load(result.origin == ResourceOrigin::kBundled ? result.bundledName
                                                                      : result.file.string());
      } catch (const InputError& error) {
        at.fail(error.what(), error.kind());
      }
    }
    return result;
  }

  PartitionRecord partition(const Json& value, const Location& where) const {
    expectObject(value, where);
    allowOnly(value, where, {"threshold", "robustSpread", "expectedSetCount", "sets"});
    PartitionRecord record;
    if (const Json* threshold = find(value, "threshold")) {
      record.threshold = readNumber(*threshold, where.field("threshold"));
      if (!(record.threshold > 0.0)) where.field("threshold").fail("must be positive");
    }
    if (const Json* robust = find(value, "robustSpread")) {
      record.robustSpread = readBool(*robust, where.field("robustSpread"));
    }
    if (const Json* count = find(value, "expectedSetCount")) {
      record.expectedSetCount =
          static_cast<int>(readInteger(*count, where.field("expectedSetCount"), 0, 100000));
    }
    if (const Json* sets = find(value, "sets")) {
      const Location setsAt = where.field("sets");
      expectArray(*sets, setsAt);
      for (size_t i = 0; i < sets->size(); ++i) {
        const Location at = setsAt.element(i);
        const Json& item = expectObject((*sets)[i], at);
        allowOnly(item, at, {"labels", "segment"});
        RigidSetRecord set;
        const Json& labels = expectArray(require(item, "labels", at), at.field("labels"));
        for (size_t k = 0; k < labels.size(); ++k) {
          set.labels.push_back(readString(labels[k], at.field("labels").element(k)));
        }
        set.segment = readOptionalString(item, "segment", at);
        record.sets.push_back(std::move(set));
      }
    }
    return record;
  }

  MarkerAssociation association(const Json& value, const Location& where) const {
    expectObject(value, where);
    allowOnly(value, where, {"label", "segment", "weight", "noisy"});
    MarkerAssociation association;
    association.label = readString(require(value, "label", where), where.field("label"));
    if (association.label.empty()) where.field("label").fail("must not be empty");
    const Json& segment = require(value, "segment", where);
    if (!segment.is_null()) association.segment = readString(segment, where.field("segment"));
    if (const Json* weight = find(value, "weight"); weight != nullptr && !weight->is_null()) {
      association.weight = readNumber(*weight, where.field("weight"));
      if (!(*association.weight >= 0.0)) where.field("weight").fail("must be >= 0");
    }
    if (const Json* noisy = find(value, "noisy"); noisy != nullptr && !noisy->is_null()) {
      association.noisy = readBool(*noisy, where.field("noisy"));
    }
    return association;
  }

  ProjectResults results(const Json& value, const Location& where) const {
    expectObject(value, where);
    allowOnly(value, where, {"stage", "residualRms", "skeleton", "bones", "joints", "markers"});
    ProjectResults results;
    results.stage = readOptionalString(value, "stage", where);
    results.residualRms = readOptionalNumber(value, "residualRms", where);
    if (const Json* skeleton = find(value, "skeleton");
        skeleton != nullptr && !skeleton->is_null()) {
      results.skeleton =
          embedded<SkeletonTemplate>(*skeleton, where.field("skeleton"), parseTemplate);
    }
    const auto eachEntry = [&](const char* key, auto&& read) {
      const Json* map = find(value, key);
      if (map == nullptr) return;
      const Location mapAt = where.field(key);
      expectObject(*map, mapAt);
      for (auto it = map->begin(); it != map->end(); ++it)
        read(it.key(), it.value(), mapAt.field(it.key()));
    };
    eachEntry("bones", [&](const std::string& name, const Json& item, const Location& at) {
      expectObject(item, at);
      allowOnly(item, at, {"length", "sd"});
      results.bones[name] = {readOptionalNumber(item, "length", at),
                             readOptionalNumber(item, "sd", at)};
    });
    eachEntry("joints", [&](const std::string& name, const Json& item, const Location& at) {
      expectObject(item, at);
      allowOnly(item, at, {"precision", "coverage", "rmsSpread", "arc", "hinge"});
      JointRecord joint;
      joint.precision = readOptionalNumber(item, "precision", at);
      joint.coverage = readOptionalNumber(item, "coverage", at);
      joint.rmsSpread = readOptionalNumber(item, "rmsSpread", at);
      joint.arcDegrees = readOptionalNumber(item, "arc", at);
      if (const Json* hinge = find(item, "hinge"))
        joint.hinge = readBool(*hinge, at.field("hinge"));
      results.joints[name] = joint;
    });
    eachEntry("markers", [&](const std::string& name, const Json& item, const Location& at) {
      expectObject(item, at);
      allowOnly(item, at, {"rms"});
      results.markerRms[name] = readOptionalNumber(item, "rms", at);
    });
    return results;
  }

  std::string settingsObject(const Json& value, const Location& where) const {
    expectObject(value, where);
    return value.dump();
  }

  Project project(const Json& document) const {
    const Location top(file, "");
    allowOnly(document, top,
              {"format", "version", "generator", "actor", "gym", "trials", "template", "markerSet",
               "partition", "associations", "solver", "results", "notes"});
    Project project;
    project.file = base;
    project.actor = readOptionalString(document, "actor", top);
    project.notes = readOptionalString(document, "notes", top);
    if (const Json* gym = find(document, "gym"); gym != nullptr && !gym->is_null()) {
      const Location at = top.field("gym");
      expectObject(*gym, at);
      allowOnly(*gym, at, {"path", "sha256", "size"});
      project.gym = trialReference(*gym, at);
    }
    if (const Json* trials = find(document, "trials")) {
      const Location trialsAt = top.field("trials");
      expectArray(*trials, trialsAt);
      std::set<std::string> ids;
      for (size_t i = 0; i < trials->size(); ++i) {
        const Location at = trialsAt.element(i);
        const Json& item = expectObject((*trials)[i], at);
        allowOnly(item, at, {"id", "name", "path", "sha256", "size", "solve"});
        SessionTrial trial;
        trial.id = readString(require(item, "id", at), at.field("id"));
        if (trial.id.empty()) at.field("id").fail("must not be empty");
        if (trial.id == kGymTrialId) at.field("id").fail("\"gym\" is reserved for the gym trial");
        if (!ids.insert(trial.id).second) at.field("id").fail("repeats " + inQuotes(trial.id));
        trial.name = readOptionalString(item, "name", at);
        trial.file = trialReference(item, at);
        if (const Json* solve = find(item, "solve"))
          trial.solve = solveState(*solve, at.field("solve"));
        project.trials.push_back(std::move(trial));
      }
    }
    if (const Json* value = find(document, "template"); value != nullptr && !value->is_null()) {
      project.skeletonTemplate =
          resource<SkeletonTemplate>(*value, top.field("template"), parseTemplate, loadTemplate);
    }
    if (const Json* value = find(document, "markerSet"); value != nullptr && !value->is_null()) {
      project.markerSet =
          resource<MarkerSet>(*value, top.field("markerSet"), parseMarkerSet, loadMarkerSet);
    }
    if (const Json* value = find(document, "partition")) {
      project.partition = partition(*value, top.field("partition"));
    }
    if (const Json* value = find(document, "associations")) {
      const Location listAt = top.field("associations");
      expectArray(*value, listAt);
      std::set<std::string> labels;
      for (size_t i = 0; i < value->size(); ++i) {
        MarkerAssociation item = association((*value)[i], listAt.element(i));
        if (!labels.insert(item.label).second) {
          listAt.element(i).field("label").fail("repeats " + inQuotes(item.label));
        }
        project.associations.push_back(std::move(item));
      }
    }
    if (const Json* value = find(document, "solver")) {
      const Location at = top.field("solver");
      expectObject(*value, at);
      allowOnly(*value, at, {"local", "global", "quality"});
      if (const Json* local = find(*value, "local")) {
        project.solver.local = settingsObject(*local, at.field("local"));
      }
      if (const Json* global = find(*value, "global")) {
        project.solver.global = settingsObject(*global, at.field("global"));
      }
      if (const Json* quality = find(*value, "quality")) {
        project.solver.quality = settingsObject(*quality, at.field("quality"));
      }
    }
    if (const Json* value = find(document, "results"); value != nullptr && !value->is_null()) {
      project.results = results(*value, top.field("results"));
    }
    return project;
  }
};

/// Fills the digests a document did not record from the files found at their paths.
void fillMissingDigests(TrialReference* reference) {
  std::error_code error;
  if (!reference->sha256.empty() || !fs::is_regular_file(reference->path, error)) return;
  try {
    *reference = referenceTrialFile(reference->path);
  } catch (const InputError&) {
    // Unreadable now: checkTrials reports it.
  }
}

Project parseText(const std::string& text, const std::string& source, const fs::path& base) {
  const Json document = parseJson(text, source);
  const Location top(source, "");
  if (!document.is_object()) top.fail("the document must be a JSON object", ErrorKind::kCorrupt);
  const Json* format = find(document, "format");
  if (format == nullptr) top.fail("missing field \"format\" (expected \"skelfit-project\")");
  if (!format->is_string() || format->get<std::string>() != kFormat) {
    top.field("format").fail("is " + describeForMessage(*format) +
                             ", expected \"skelfit-project\"");
  }
  const Json& versionValue = require(document, "version", top);
  if (!versionValue.is_number_integer()) {
    top.field("version").fail("must be an integer, not " + describe(versionValue));
  }
  if (versionValue.is_number_unsigned() && versionValue.get<std::uint64_t>() > kProjectVersion) {
    top.fail("project version " + versionValue.dump() +
                 " was written by a newer SkelFit; this program reads project versions up to " +
                 std::to_string(kProjectVersion),
             ErrorKind::kVersion);
  }
  const long long version = versionValue.get<long long>();
  if (version < 0) top.field("version").fail("must not be negative");
  const Json current = migrate(document, version, top);
  Project project = Reader{source, base}.project(current);
  if (project.gym) fillMissingDigests(&*project.gym);
  for (SessionTrial& trial : project.trials) fillMissingDigests(&trial.file);
  return project;
}

// ---- writing --------------------------------------------------------------------------------

Json referenceJson(const TrialReference& reference, const fs::path& file) {
  Json json = Json::object();
  json["path"] = storedTrialPath(file, reference.path);
  json["sha256"] = reference.sha256.empty() ? Json(nullptr) : Json(reference.sha256);
  json["size"] = reference.sha256.empty() ? Json(nullptr) : Json(reference.size);
  return json;
}

template <class Resource>
Json resourceJson(const ProjectResource<Resource>& resource, const std::string& document,
                  const fs::path& file) {
  Json json = Json::object();
  if (resource.origin == ResourceOrigin::kBundled) json["bundled"] = resource.bundledName;
  if (resource.origin == ResourceOrigin::kFile) json["file"] = storedTrialPath(file, resource.file);
  json["document"] = Json::parse(document);
  return json;
}

const char* statusName(SolveStatus status) {
  switch (status) {
    case SolveStatus::kSolved:
      return "solved";
    case SolveStatus::kFailed:
      return "failed";
    case SolveStatus::kNotSolved:
      break;
  }
  return "not-solved";
}

Json documentJson(const Project& project, const fs::path& file) {
  Json json = Json::object();
  json["format"] = kFormat;
  json["version"] = kProjectVersion;
  json["generator"] = std::string("SkelFit ") + SKELFIT_VERSION;
  json["actor"] = project.actor;
  json["gym"] = project.gym ? referenceJson(*project.gym, file) : Json(nullptr);
  Json trials = Json::array();
  for (const SessionTrial& trial : project.trials) {
    Json item = Json::object();
    item["id"] = trial.id;
    item["name"] = trial.name;
    const Json reference = referenceJson(trial.file, file);
    for (auto it = reference.begin(); it != reference.end(); ++it) item[it.key()] = it.value();
    Json solve = Json::object();
    solve["status"] = statusName(trial.solve.status);
    if (!trial.solve.message.empty()) solve["message"] = trial.solve.message;
    if (!trial.solve.skeletonSha256.empty()) solve["skeleton"] = trial.solve.skeletonSha256;
    item["solve"] = std::move(solve);
    trials.push_back(std::move(item));
  }
  json["trials"] = std::move(trials);
  json["template"] = project.skeletonTemplate
                         ? resourceJson(*project.skeletonTemplate,
                                        templateToJson(project.skeletonTemplate->value), file)
                         : Json(nullptr);
  json["markerSet"] =
      project.markerSet
          ? resourceJson(*project.markerSet, markerSetToJson(project.markerSet->value), file)
          : Json(nullptr);
  Json partition = Json::object();
  partition["threshold"] = project.partition.threshold;
  partition["robustSpread"] = project.partition.robustSpread;
  partition["expectedSetCount"] = project.partition.expectedSetCount;
  Json sets = Json::array();
  for (const RigidSetRecord& set : project.partition.sets) {
    Json item = {{"labels", set.labels}};
    if (!set.segment.empty()) item["segment"] = set.segment;
    sets.push_back(std::move(item));
  }
  partition["sets"] = std::move(sets);
  json["partition"] = std::move(partition);
  Json associations = Json::array();
  for (const MarkerAssociation& association : project.associations) {
    Json item = Json::object();
    item["label"] = association.label;
    item["segment"] = association.segment.empty() ? Json(nullptr) : Json(association.segment);
    item["weight"] = association.weight ? Json(*association.weight) : Json(nullptr);
    item["noisy"] = association.noisy ? Json(*association.noisy) : Json(nullptr);
    associations.push_back(std::move(item));
  }
  json["associations"] = std::move(associations);
  Json solver = Json::object();
  if (!project.solver.local.empty()) solver["local"] = Json::parse(project.solver.local);
  if (!project.solver.global.empty()) solver["global"] = Json::parse(project.solver.global);
  if (!project.solver.quality.empty()) solver["quality"] = Json::parse(project.solver.quality);
  json["solver"] = std::move(solver);
  if (project.results) {
    const ProjectResults& results = *project.results;
    Json item = Json::object();
    item["stage"] = results.stage;
    item["residualRms"] = numberOrNull(results.residualRms);
    item["skeleton"] =
        results.skeleton ? Json::parse(templateToJson(*results.skeleton)) : Json(nullptr);
    Json bones = Json::object();
    for (const auto& [name, bone] : results.bones) {
      bones[name] = {{"length", numberOrNull(bone.length)},
                     {"sd", numberOrNull(bone.standardDeviation)}};
    }
    item["bones"] = std::move(bones);
    Json joints = Json::object();
    for (const auto& [name, joint] : results.joints) {
      joints[name] = {{"precision", numberOrNull(joint.precision)},
                      {"coverage", numberOrNull(joint.coverage)},
                      {"rmsSpread", numberOrNull(joint.rmsSpread)},
                      {"arc", numberOrNull(joint.arcDegrees)},
                      {"hinge", joint.hinge}};
    }
    item["joints"] = std::move(joints);
    Json markers = Json::object();
    for (const auto& [label, rms] : results.markerRms)
      markers[label] = {{"rms", numberOrNull(rms)}};
    item["markers"] = std::move(markers);
    json["results"] = std::move(item);
  } else {
    json["results"] = nullptr;
  }
  json["notes"] = project.notes;
  return json;
}

/// Indented JSON with arrays of plain values (vectors, label lists) on one line.
std::string formatDocument(const Json& document) {
  const std::string text = document.dump(2);
  std::string out;
  out.reserve(text.size());
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) {
        out += text[++i];
      } else if (c == '"') {
        inString = false;
      }
      continue;
    }
    if (c == '"') {
      inString = true;
      out += c;
      continue;
    }
    if (c == '[') {
      // Collapse the array when it holds no object or array (strings may hold brackets).
      size_t k = i + 1;
      bool plain = true, quotedPart = false;
      for (; k < text.size(); ++k) {
        const char d = text[k];
        if (quotedPart) {
          if (d == '\\') {
            ++k;
          } else if (d == '"') {
            quotedPart = false;
          }
        } else if (d == '"') {
          quotedPart = true;
        } else if (d == '[' || d == '{') {
          plain = false;
          break;
        } else if (d == ']') {
          break;
        }
      }
      if (plain && k < text.size()) {
        std::string inner;
        bool innerQuoted = false;
        for (size_t m = i + 1; m < k; ++m) {
          const char d = text[m];
          if (innerQuoted) {
            inner += d;
            if (d == '\\') {
              inner += text[++m];
            } else if (d == '"') {
              innerQuoted = false;
            }
          } else if (d == '"') {
            innerQuoted = true;
            inner += d;
          } else if (d != ' ' && d != '\n') {
            inner += d;
            if (d == ',') inner += ' ';
          }
        }
        out.append("[").append(inner).append("]");
        i = k;
        continue;
      }
    }
    out += c;
  }
  return out + "\n";
}

bool isJsonObjectText(const std::string& text) {
  try {
    return Json::parse(text).is_object();
  } catch (const Json::exception&) {
    return false;
  }
}

fs::path normalised(const fs::path& path) {
  std::error_code error;
  fs::path absolute = fs::absolute(path, error);
  if (error) absolute = path;
  return absolute.lexically_normal();
}

bool modifiedAfter(const fs::path& newer, const fs::path& older) {
  std::error_code error;
  const auto newerTime = fs::last_write_time(newer, error);
  if (error) return false;
  const auto olderTime = fs::last_write_time(older, error);
  if (error) return true;
  return newerTime > olderTime;
}

}  // namespace

// ---- public API -----------------------------------------------------------------------------

TrialReference referenceTrialFile(const std::filesystem::path& file) {
  TrialReference reference;
  reference.path = normalised(file);
  std::error_code error;
  const std::uintmax_t size = fs::file_size(reference.path, error);
  if (error) {
    throw InputError(ErrorKind::kIo, reference.path.string(),
                     "cannot read the trial: " + error.message());
  }
  reference.sha256 = sha256OfFile(reference.path);
  reference.size = size;
  return reference;
}

namespace {

// Where a template or marker set named on the command line or in a dialog comes from.
template <class Resource>
ProjectResource<Resource> resourceFrom(const std::string& nameOrPath, Resource value) {
  ProjectResource<Resource> resource;
  resource.value = std::move(value);
  if (looksLikePath(nameOrPath)) {
    resource.origin = ResourceOrigin::kFile;
    resource.file = normalised(nameOrPath);
  } else {
    resource.origin = ResourceOrigin::kBundled;
    resource.bundledName = nameOrPath;
  }
  return resource;
}

}  // namespace

ProjectResource<SkeletonTemplate> templateResource(const std::string& nameOrPath) {
  return resourceFrom(nameOrPath, loadTemplate(nameOrPath));
}

ProjectResource<MarkerSet> markerSetResource(const std::string& nameOrPath) {
  return resourceFrom(nameOrPath, loadMarkerSet(nameOrPath));
}

const SessionTrial* Project::findTrial(const std::string& id) const {
  for (const SessionTrial& trial : trials) {
    if (trial.id == id) return &trial;
  }
  return nullptr;
}

SessionTrial* Project::findTrial(const std::string& id) {
  for (SessionTrial& trial : trials) {
    if (trial.id == id) return &trial;
  }
  return nullptr;
}

bool Project::isValid(std::string* why) const {
  const auto fail = [&](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  const auto referenceValid = [&](const TrialReference& reference, const std::string& what) {
    if (reference.path.empty()) return fail(what + ": empty path");
    if (!reference.sha256.empty() && !isHexDigest(reference.sha256)) {
      return fail(what + ": sha256 is not 64 lower-case hexadecimal digits");
    }
    return true;
  };
  if (gym && !referenceValid(*gym, "gym")) return false;
  std::set<std::string> ids;
  for (const SessionTrial& trial : trials) {
    if (trial.id.empty()) return fail("a trial has an empty id");
    if (trial.id == kGymTrialId) return fail("trial id \"gym\" is reserved for the gym trial");
    if (!ids.insert(trial.id).second) return fail("trial id " + inQuotes(trial.id) + " repeats");
    if (!referenceValid(trial.file, "trial " + inQuotes(trial.id))) return false;
    if (!trial.solve.skeletonSha256.empty() && !isHexDigest(trial.solve.skeletonSha256)) {
      return fail("trial " + inQuotes(trial.id) + ": skeleton digest is not 64 hexadecimal digits");
    }
  }
  if (!std::isfinite(partition.threshold) || partition.threshold <= 0.0) {
    return fail("partition threshold must be finite and positive");
  }
  if (partition.expectedSetCount < 0) return fail("expected set count must be >= 0");
  std::set<std::string> labels;
  for (const MarkerAssociation& association : associations) {
    if (association.label.empty()) return fail("an association has an empty label");
    if (!labels.insert(association.label).second) {
      return fail("association " + inQuotes(association.label) + " repeats");
    }
    if (association.weight && !(std::isfinite(*association.weight) && *association.weight >= 0)) {
      return fail("association " + inQuotes(association.label) + ": weight must be finite, >= 0");
    }
  }
  if (!solver.local.empty() && !isJsonObjectText(solver.local)) {
    return fail("local solver settings are not a JSON object");
  }
  if (!solver.global.empty() && !isJsonObjectText(solver.global)) {
    return fail("global solver settings are not a JSON object");
  }
  if (!solver.quality.empty() && !isJsonObjectText(solver.quality)) {
    return fail("quality thresholds are not a JSON object");
  }
  return true;
}

Project parseProject(const std::string& json, const std::filesystem::path& file) {
  return parseText(json, file.string(), normalised(file));
}

Project loadProject(const std::filesystem::path& file) {
  return parseProject(readTextFile(file, kMaxProjectBytes), file);
}

std::string projectToJson(const Project& project, const std::filesystem::path& file) {
  return formatDocument(documentJson(project, file));
}

std::string projectToJson(const Project& project) { return projectToJson(project, project.file); }

void saveProject(const Project& project, const std::filesystem::path& file) {
  std::string why;
  if (!project.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, file.string(), "cannot save the project: " + why);
  }
  writeFileAtomically(file, projectToJson(project, file));
}

std::filesystem::path resolveTrialPath(const std::filesystem::path& projectFile,
                                       const std::filesystem::path& stored) {
  if (stored.is_absolute()) return stored.lexically_normal();
  const fs::path base = projectFile.empty() ? fs::path(".") : normalised(projectFile).parent_path();
  return normalised(base / stored);
}

std::string storedTrialPath(const std::filesystem::path& projectFile,
                            const std::filesystem::path& absolute) {
  const fs::path target = normalised(absolute);
  if (projectFile.empty()) return target.generic_string();
  const fs::path base = normalised(projectFile).parent_path();
  if (base.root_path() != target.root_path()) return target.generic_string();
  const fs::path relative = target.lexically_relative(base);
  return relative.empty() ? target.generic_string() : relative.generic_string();
}

std::vector<std::filesystem::path> findTrialCandidates(const TrialReference& reference,
                                                       const std::filesystem::path& directory) {
  std::vector<fs::path> matching, others;
  const fs::path name = reference.path.filename();
  std::error_code error;
  if (name.empty() || !fs::is_directory(directory, error)) return {};
  fs::recursive_directory_iterator it(directory, fs::directory_options::skip_permission_denied,
                                      error);
  int visited = 0;
  for (; !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    if (++visited > kMaxSearchEntries) break;
    if (it.depth() >= kMaxSearchDepth) it.disable_recursion_pending();
    std::error_code typeError;
    if (it->path().filename() != name || !it->is_regular_file(typeError)) continue;
    const fs::path found = normalised(it->path());
    bool sameContent = false;
    if (!reference.sha256.empty() && fs::file_size(found, typeError) == reference.size &&
        !typeError) {
      try {
        sameContent = sha256OfFile(found) == reference.sha256;
      } catch (const InputError&) {
        sameContent = false;
      }
    }
    (sameContent ? matching : others).push_back(found);
  }
  std::sort(matching.begin(), matching.end());
  std::sort(others.begin(), others.end());
  matching.insert(matching.end(), others.begin(), others.end());
  return matching;
}

TrialCheck checkTrial(const std::string& id, const TrialReference& reference,
                      const std::filesystem::path& searchDirectory) {
  TrialCheck check;
  check.id = id;
  check.path = reference.path;
  const std::string what =
      (id == kGymTrialId ? std::string("gym trial") : "trial " + inQuotes(id)) + " (" +
      reference.path.string() + ")";
  std::error_code error;
  if (fs::is_regular_file(reference.path, error)) {
    if (reference.sha256.empty()) {
      check.status = TrialStatus::kOk;
    } else {
      const std::uintmax_t size = fs::file_size(reference.path, error);
      bool same = !error && size == reference.size;
      if (same) {
        try {
          same = sha256OfFile(reference.path) == reference.sha256;
        } catch (const InputError&) {
          same = false;
        }
      }
      check.status = same ? TrialStatus::kOk : TrialStatus::kChanged;
    }
    check.message = what + (check.status == TrialStatus::kOk
                                ? ": ok"
                                : ": changed since the project recorded it (SHA-256 differs)");
    return check;
  }
  if (!searchDirectory.empty()) check.candidates = findTrialCandidates(reference, searchDirectory);
  if (check.candidates.empty()) {
    check.status = TrialStatus::kMissing;
    check.message = what + ": missing";
  } else {
    check.status = TrialStatus::kMoved;
    check.message = what + ": missing; found " + check.candidates.front().string() +
                    (check.candidates.size() > 1
                         ? " and " + std::to_string(check.candidates.size() - 1) + " more"
                         : "");
  }
  return check;
}

std::vector<TrialCheck> checkTrials(const Project& project) {
  const fs::path directory =
      project.file.empty() ? fs::path() : normalised(project.file).parent_path();
  std::vector<TrialCheck> checks;
  if (project.gym) checks.push_back(checkTrial(kGymTrialId, *project.gym, directory));
  for (const SessionTrial& trial : project.trials) {
    checks.push_back(checkTrial(trial.id, trial.file, directory));
  }
  return checks;
}

std::string newSessionTrialId(const Project& project, const std::filesystem::path& file) {
  std::string base;
  for (char c : file.stem().string()) {
    base += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '-';
  }
  if (base.empty()) base = "trial";
  if (base == kGymTrialId) base = "trial-" + base;
  std::string id = base;
  for (int n = 2; project.findTrial(id); ++n) id = base + "-" + std::to_string(n);
  return id;
}

void relinkTrial(Project* project, const std::string& id, const std::filesystem::path& file) {
  TrialReference* target = nullptr;
  if (id == kGymTrialId) {
    if (!project->gym) project->gym.emplace();
    target = &*project->gym;
  } else if (SessionTrial* trial = project->findTrial(id)) {
    target = &trial->file;
  }
  if (target == nullptr) {
    throw InputError(ErrorKind::kInvalid, project->file.string(),
                     "no trial with id " + inQuotes(id) + " in the project");
  }
  *target = referenceTrialFile(file);
}

std::string skeletonSha256(const SkeletonTemplate& skeleton) {
  return sha256Hex(templateToJson(skeleton));
}

TrialState trialState(const Project& project, const SessionTrial& trial) {
  switch (trial.solve.status) {
    case SolveStatus::kNotSolved:
      return TrialState::kNotSolved;
    case SolveStatus::kFailed:
      return TrialState::kFailed;
    case SolveStatus::kSolved:
      break;
  }
  if (!project.results || !project.results->skeleton) return TrialState::kStale;
  return skeletonSha256(*project.results->skeleton) == trial.solve.skeletonSha256
             ? TrialState::kSolved
             : TrialState::kStale;
}

std::filesystem::path userRecoveryDirectory() {
  const char* state = std::getenv("XDG_STATE_HOME");
  if (state != nullptr && *state == '/') return fs::path(state) / "skelfit" / "recovery";
  const char* home = std::getenv("HOME");
  if (home != nullptr && *home == '/') {
    return fs::path(home) / ".local" / "state" / "skelfit" / "recovery";
  }
  return fs::temp_directory_path() / "skelfit-recovery";
}

std::filesystem::path recoveryPathFor(const std::filesystem::path& projectFile) {
  if (projectFile.empty()) return userRecoveryDirectory() / "untitled.skelfit.recovery";
  const fs::path file = normalised(projectFile);
  return file.parent_path() / ("." + file.filename().string() + ".recovery");
}

void saveRecovery(const Project& project) {
  std::string why;
  const fs::path recovery = recoveryPathFor(project.file);
  if (!project.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, recovery.string(), "cannot save the project: " + why);
  }
  if (project.file.empty()) {
    std::error_code error;
    fs::create_directories(recovery.parent_path(), error);
    if (error) {
      throw InputError(ErrorKind::kIo, recovery.string(),
                       "cannot create the recovery directory: " + error.message());
    }
  }
  // Paths relative to the project's directory (the recovery file sits beside the project).
  writeFileAtomically(recovery, projectToJson(project, project.file));
}

std::optional<std::filesystem::path> findRecovery(const std::filesystem::path& projectFile) {
  const fs::path recovery = recoveryPathFor(projectFile);
  std::error_code error;
  if (!fs::is_regular_file(recovery, error)) return std::nullopt;
  if (projectFile.empty() || !fs::exists(projectFile, error)) return recovery;
  if (!modifiedAfter(recovery, projectFile)) return std::nullopt;
  return recovery;
}

Project loadRecovery(const std::filesystem::path& projectFile) {
  const fs::path recovery = recoveryPathFor(projectFile);
  Project project = parseText(readTextFile(recovery, kMaxProjectBytes), recovery.string(),
                              projectFile.empty() ? fs::path() : normalised(projectFile));
  project.file = projectFile.empty() ? fs::path() : normalised(projectFile);
  return project;
}

void discardRecovery(const std::filesystem::path& projectFile) {
  std::error_code error;
  fs::remove(recoveryPathFor(projectFile), error);
}

}  // namespace skelfit
