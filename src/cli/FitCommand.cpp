// skelfit fit TRIAL ... --out DIR: fits the template to a trial and writes joints.csv,
// skeleton.bvh and report.json into DIR (and fitted.c3d after the global stage).

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "Commands.h"
#include "CommandSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/FitQuality.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/core/Vicon.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/envelope/EnvelopeExport.h"
#include "skelfit/solver/Faults.h"
#include "skelfit/solver/FitResults.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/TrialOutputs.h"

namespace skelfit::cli {

namespace {

constexpr const char* kFitUsage =
    "usage: skelfit fit TRIAL [--template humanoid|FILE] "
    "[--markerset cmu41|plugin-gait|opensim-gait2354|FILE] "
    "[--stage local|global] [--symmetric] [--bvh-units mm|cm|m] "
    "[--envelope FILE.obj|.ply|.stl|.glb] [--project FILE.skelfit] [--smoothness W] "
    "[--huber MM] [--joint-limits] [--free-offsets|--length-only] [--sliding-markers none|noisy] "
    "[--threads N] [--quiet] [--vsk FILE.vsk] [--faults detect|ignore] "
    "[--extras rigid-sets|none] --out DIR; "
    "or: skelfit fit --project FILE.skelfit [options] --out DIR";

struct FitOptions {
  std::string trial;
  std::string templateName = "humanoid";
  std::string markerSet = "cmu41";
  std::string stage = "global";
  bool symmetric = false;
  BvhUnits bvhUnits = BvhUnits::kCentimetres;
  std::string out;
  std::string envelope;  ///< mesh (.obj, .ply, .stl) or rigged animated glTF (.glb), or empty
  std::string project;   ///< .skelfit project read (when it exists) and written, or empty
  std::string vsk;       ///< calibrated Vicon subject written after the global stage, or empty
  bool templateGiven = false, markerSetGiven = false;
  // Global-stage settings given on the command line (override the project's).
  std::optional<double> smoothness, huberMm;
  bool jointLimits = false;
  std::optional<bool> freeOffsets;  ///< --free-offsets (true) or --length-only (false)
  std::optional<SlidingMarkers> slidingMarkers;
  int threads = 0;  ///< 0: all cores (the result is the same for any count)
  bool quiet = false;  ///< no progress on stderr
  bool detectFaults = true;  ///< find capture faults and leave their samples out of the fit
  /// --extras: points outside the marker set fitted on their rigid sets' segment (true, the
  /// default) or left out (none); unset keeps the project's setting.
  std::optional<bool> fitExtras;
};

// Parses the arguments; false and a message on bad usage.
bool parseArguments(const Arguments& arguments, FitOptions* options, std::string* why) {
  for (size_t i = 0; i < arguments.size(); ++i) {
    const std::string& a = arguments[i];
    auto value = [&](std::string* target) { return optionValue(arguments, &i, target, why); };
    if (a == "--template") {
      if (!value(&options->templateName)) return false;
      options->templateGiven = true;
    } else if (a == "--markerset") {
      if (!value(&options->markerSet)) return false;
      options->markerSetGiven = true;
    } else if (a == "--project") {
      if (!value(&options->project)) return false;
    } else if (a == "--stage") {
      if (!value(&options->stage)) return false;
      if (options->stage != "local" && options->stage != "global") {
        *why = "--stage must be 'local' or 'global'";
        return false;
      }
    } else if (a == "--symmetric") {
      options->symmetric = true;
    } else if (a == "--bvh-units") {
      std::string units;
      if (!value(&units)) return false;
      if (!parseBvhUnits(units, &options->bvhUnits)) {
        *why = "--bvh-units must be mm, cm or m";
        return false;
      }
    } else if (a == "--smoothness" || a == "--huber") {
      std::string text;
      double parsed = 0.0;
      if (!value(&text) || !parseNonNegative(a, text, &parsed, why)) return false;
      (a == "--smoothness" ? options->smoothness : options->huberMm) = parsed;
    } else if (a == "--faults") {
      std::string mode;
      if (!value(&mode) || !parseFaultsMode(mode, &options->detectFaults, why)) return false;
    } else if (a == "--extras") {
      std::string mode;
      if (!value(&mode)) return false;
      if (mode != "rigid-sets" && mode != "none") {
        *why = "--extras must be rigid-sets or none";
        return false;
      }
      options->fitExtras = mode == "rigid-sets";
    } else if (a == "--quiet") {
      options->quiet = true;
    } else if (a == "--joint-limits") {
      options->jointLimits = true;
    } else if (a == "--free-offsets" || a == "--length-only") {
      if (options->freeOffsets && *options->freeOffsets != (a == "--free-offsets")) {
        *why = "--free-offsets and --length-only exclude each other";
        return false;
      }
      options->freeOffsets = a == "--free-offsets";
    } else if (a == "--sliding-markers") {
      std::string mode;
      if (!value(&mode)) return false;
      if (mode == "none") {
        options->slidingMarkers = SlidingMarkers::kNone;
      } else if (mode == "noisy") {
        options->slidingMarkers = SlidingMarkers::kNoisy;
      } else {
        *why = "--sliding-markers must be none or noisy";
        return false;
      }
    } else if (a == "--threads") {
      std::string text;
      if (!value(&text) || !parseThreads(text, &options->threads, why)) return false;
    } else if (a == "--out") {
      if (!value(&options->out)) return false;
    } else if (a == "--vsk") {
      if (!value(&options->vsk)) return false;
      if (lowerExtension(options->vsk) != ".vsk") {
        *why = "--vsk must name a .vsk file";
        return false;
      }
    } else if (a == "--envelope") {
      if (!value(&options->envelope)) return false;
      const std::string extension = lowerExtension(options->envelope);
      if (extension != ".obj" && extension != ".ply" && extension != ".stl" &&
          extension != ".glb") {
        *why = "--envelope must name a .obj, .ply, .stl or .glb file";
        return false;
      }
    } else if (!a.empty() && a[0] == '-') {
      *why = "unknown option '" + a + "'";
      return false;
    } else if (options->trial.empty()) {
      options->trial = a;
    } else {
      *why = "more than one trial given";
      return false;
    }
  }
  if (options->trial.empty() && options->project.empty()) {
    *why = "no trial given";
    return false;
  }
  if (options->out.empty()) {
    *why = "--out DIR is required";
    return false;
  }
  if (!options->vsk.empty() && options->stage != "global") {
    *why = "--vsk needs the global stage";
    return false;
  }
  return true;
}

// joints.csv of the local stage: its per-frame joint estimates.
std::string localJointsCsv(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                           const LocalResult& result) {
  return jointsCsv(trial, skeleton, [&](int f) {
    std::vector<Eigen::Vector3d> joints;
    for (const JointEstimate& joint : result.joints) joints.push_back(joint.positions[f]);
    return joints;
  });
}

nlohmann::ordered_json reportJson(const FitOptions& options, const MarkerTrial& trial,
                                  const SkeletonTemplate& skeleton, const LocalSettings& settings,
                                  const LocalResult& result) {
  nlohmann::ordered_json report;
  report["stage"] = "local";
  report["trial"] = options.trial;
  report["template"] = options.templateName;
  report["markerset"] = options.markerSet;
  report["frames"] = trial.frameCount();
  report["rate"] = trial.rate();
  report["symmetric"] = options.symmetric;
  nlohmann::ordered_json bones = nlohmann::ordered_json::object();
  nlohmann::ordered_json boneDetails = nlohmann::ordered_json::object();
  for (const BoneEstimate& b : result.bones) {
    const double length = result.adjustment.done ? b.adjusted : b.mean;
    if (b.frames > 0) bones[b.name] = length;
    boneDetails[b.name] = {{"length", length},      {"estimated", b.frames > 0},
                           {"frames", b.frames},    {"mean", b.mean},
                           {"median", b.median},    {"deviation", b.deviation},
                           {"adjusted", b.adjusted}};
  }
  report["bones"] = bones;
  report["bone_details"] = boneDetails;
  nlohmann::ordered_json joints = nlohmann::ordered_json::object();
  for (const JointEstimate& j : result.joints) {
    const double fitRms =
        result.adjustment.done &&
                j.articulation < static_cast<int>(result.adjustment.jointRms.size())
            ? result.adjustment.jointRms[j.articulation]
            : 0.0;
    joints[j.name] = {{"coverage", j.coverage},
                      {"rms_spread", j.estimated() ? finite(j.rmsSpread) : nullptr},
                      {"precision", j.estimated() ? finite(j.precision) : nullptr},
                      {"arc_degrees", j.estimated() ? finite(j.arcDegrees) : nullptr},
                      {"hinge", j.hinge},
                      {"method", j.method},
                      {"skeleton_residual", j.estimated() ? finite(fitRms) : nullptr}};
  }
  report["joints"] = joints;
  nlohmann::ordered_json markers = nlohmann::ordered_json::object();
  for (const MarkerReport& m : result.markers) {
    markers[m.label] = {{"segment", m.segment.empty() ? nlohmann::ordered_json(nullptr)
                                                      : nlohmann::ordered_json(m.segment)},
                        {"weight", m.weight},
                        {"noisy", m.noisy},
                        {"fit_residual", m.fitResidual},
                        {"deformation", m.deformation},
                        {"fits", m.fits},
                        {"source", m.source}};
  }
  report["markers"] = markers;
  nlohmann::ordered_json sets = nlohmann::ordered_json::array();
  for (const SetAssociation& set : result.associations) {
    nlohmann::ordered_json labels = nlohmann::ordered_json::array();
    for (int m : set.markers) labels.push_back(trial.labels()[m]);
    sets.push_back({{"markers", labels},
                    {"segment", set.segment >= 0 ? nlohmann::ordered_json(
                                                       skeleton.articulation(set.segment).name)
                                                 : nlohmann::ordered_json(nullptr)}});
  }
  nlohmann::ordered_json shared = nlohmann::ordered_json::array();
  for (int m : result.partition.sharedMarkers) shared.push_back(trial.labels()[m]);
  report["partition"] = {
      {"threshold", result.partition.threshold}, {"sets", sets}, {"shared_markers", shared}};
  nlohmann::ordered_json unconstrained = nlohmann::ordered_json::array();
  for (int a : result.adjustment.unconstrained) {
    unconstrained.push_back(skeleton.articulation(a).name);
  }
  report["adjustment"] = {{"done", result.adjustment.done},
                          {"rms_residual", result.adjustment.rmsResidual},
                          {"calibration_frames", result.adjustment.calibrationFrameCount},
                          {"unconstrained_bones", unconstrained}};
  // What the trial reader repaired (a cut data section, renamed labels), then the stage's.
  nlohmann::ordered_json warnings = trial.warnings();
  for (const std::string& warning : result.warnings) warnings.push_back(warning);
  report["warnings"] = warnings;
  nlohmann::ordered_json timings = nlohmann::ordered_json::object();
  double total = 0.0;
  for (const auto& [stage, seconds] : result.timings) {
    timings[stage] = seconds;
    total += seconds;
  }
  timings["total"] = total;
  report["timings"] = timings;
  report["settings"] = nlohmann::ordered_json::parse(localSettingsToJson(settings));
  return report;
}

// report.json's `faults` and a warning per fault, after the trial reader's warnings.
void addFaultReport(const MarkerTrial& recorded, const FaultReport& faults, bool detected,
                    nlohmann::ordered_json* report) {
  (*report)["fault_detection"] = detected;
  (*report)["faults"] = nlohmann::ordered_json::parse(faultsJson(faults, recorded));
  nlohmann::ordered_json warnings = nlohmann::ordered_json::array();
  const nlohmann::ordered_json& previous = (*report)["warnings"];
  const size_t readerWarnings = recorded.warnings().size();
  for (size_t i = 0; i < previous.size() && i < readerWarnings; ++i) {
    warnings.push_back(previous[i]);
  }
  for (const MarkerFault& fault : faults.faults) warnings.push_back(faultWarning(fault, recorded));
  for (size_t i = readerWarnings; i < previous.size(); ++i) warnings.push_back(previous[i]);
  (*report)["warnings"] = warnings;
}

// The global stage's part of report.json: its bones (with uncertainty), joints, residuals; the
// local stage's report moves under "local".
void addGlobalReport(const MarkerTrial& trial, const GlobalSettings& settings,
                     const std::vector<GlobalMarker>& markers, const GlobalResult& result,
                     nlohmann::ordered_json* report) {
  nlohmann::ordered_json local = nlohmann::ordered_json::object();
  for (const char* key : {"bones", "bone_details", "joints", "markers", "adjustment"}) {
    local[key] = (*report)[key];
  }
  const SkeletonTemplate& skeleton = result.skeleton;
  nlohmann::ordered_json bones = nlohmann::ordered_json::object();
  nlohmann::ordered_json boneDetails = nlohmann::ordered_json::object();
  for (const Articulation& a : skeleton.articulations()) {
    if (a.parent < 0) continue;
    const std::string name = skeleton.articulation(a.parent).name + "-" + a.name;
    const double length = a.lengthScale * a.restTranslation.norm();
    bones[name] = length;
    const auto sd = result.boneLengthSd.find(name);
    const auto statistical = result.boneLengthSdStatistical.find(name);
    boneDetails[name] = {
        {"length", length},
        {"sd", sd != result.boneLengthSd.end() ? finite(sd->second) : nullptr},
        {"sd_statistical", statistical != result.boneLengthSdStatistical.end()
                               ? finite(statistical->second)
                               : nullptr},
        {"coefficient", a.lengthScale},
        {"local",
         local["bones"].contains(name) ? local["bones"][name] : nlohmann::ordered_json(nullptr)}};
  }
  (*report)["stage"] = "global";
  (*report)["bones"] = bones;
  (*report)["bone_details"] = boneDetails;
  // Per joint: the fitted offset in its parent's frame beside the template's, how far it moved
  // from the template's direction and how much of it rests on the prior toward the template.
  nlohmann::ordered_json offsets = nlohmann::ordered_json::object();
  for (const GlobalResult::JointOffset& joint : result.jointOffsets) {
    offsets[joint.name] = {
        {"model", joint.model},
        {"offset", {joint.offset.x(), joint.offset.y(), joint.offset.z()}},
        {"template",
         {joint.templateOffset.x(), joint.templateOffset.y(), joint.templateOffset.z()}},
        {"moved_mm", joint.movedMm},
        {"prior_share", joint.priorShare}};
    if (std::isfinite(joint.axisTiltDegrees)) {
      offsets[joint.name]["axis_tilt_deg"] = joint.axisTiltDegrees;
    }
  }
  (*report)["joint_offsets"] = offsets;
  // Per anatomical landmark: its distance from where the marker set puts it relative to its
  // nearest joint, and how far beyond the landmark prior's tolerance.
  nlohmann::ordered_json landmarks = nlohmann::ordered_json::object();
  for (const GlobalResult::Landmark& landmark : result.landmarks) {
    landmarks[landmark.label] = {{"joint", landmark.joint},
                                 {"distance_mm", landmark.distanceMm},
                                 {"beyond_tolerance_mm", landmark.beyondMm}};
  }
  (*report)["landmarks"] = landmarks;
  // Per joint: coverage of the solved motion (frames posed), beside the local estimate's.
  int posedFrames = 0;
  for (auto p : result.posed) posedFrames += p;
  const double coverage = trial.frameCount() ? double(posedFrames) / trial.frameCount() : 0.0;
  // Its precision, the whole fit's: its centre in the parent's frame (null where the prior
  // rather than the data places it).
  nlohmann::ordered_json joints = nlohmann::ordered_json::object();
  for (const Articulation& a : skeleton.articulations()) {
    const GlobalResult::JointOffset* offset = result.jointOffset(a.name);
    joints[a.name] = {{"coverage", coverage},
                      {"precision", offset ? finite(offset->precision) : nullptr},
                      {"precision_statistical",
                       offset ? finite(offset->precisionStatistical) : nullptr},
                      {"local", local["joints"].contains(a.name)
                                    ? local["joints"][a.name]
                                    : nlohmann::ordered_json(nullptr)}};
  }
  (*report)["joints"] = joints;
  nlohmann::ordered_json markerReport = (*report)["markers"];
  for (size_t k = 0; k < markers.size(); ++k) {
    const std::string& label = trial.labels()[markers[k].trialMarker];
    if (!markerReport.contains(label)) markerReport[label] = nlohmann::ordered_json::object();
    markerReport[label]["residual_rms"] = finite(result.markerRms[k]);
    if (result.markerLocal[k].allFinite()) {
      markerReport[label]["local_position"] = {result.markerLocal[k].x(), result.markerLocal[k].y(),
                                               result.markerLocal[k].z()};
    }
    markerReport[label].update(nlohmann::ordered_json::parse(
        markerModelJson(k < result.markerModels.size() ? result.markerModels[k] : PointTarget{})));
  }
  (*report)["markers"] = markerReport;
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  for (double rms : result.frameRms) frames.push_back(finite(rms));
  (*report)["residuals"] = {{"rms", finite(result.rms)},
                            {"start_rms", finite(result.startRms)},
                            {"posed_frames", posedFrames},
                            {"frame_rms", frames}};
  (*report)["global"] = {
      {"calibration_frames", result.calibrationFrameCount},
      {"iterations", result.iterations},
      {"initial_cost", result.initialCost},
      {"final_cost", result.finalCost},
      {"calibration_rms", finite(result.calibrationRms)},
      {"prior_scale", result.priorScale},
      {"settings", nlohmann::ordered_json::parse(globalSettingsToJson(settings))}};
  (*report)["local"] = local;
  for (const std::string& warning : result.warnings) (*report)["warnings"].push_back(warning);
  // The global stage's parts, and its whole ("global") added to the local stage's total.
  auto& timings = (*report)["timings"];
  for (const auto& [stage, seconds] : result.timings) {
    timings[stage] = seconds;
    if (stage == "global") timings["total"] = timings["total"].get<double>() + seconds;
  }
}

// The report's "quality": the fit judged as the studio judges it (good / check / bad, the
// reasons, what to do, the limits used).
void addQuality(const ProjectResults& results, const SkeletonTemplate& nominal,
                const QualityThresholds& limits, nlohmann::ordered_json* report) {
  (*report)["quality"] = nlohmann::ordered_json::parse(
      qualityReportJson(judgeFit(results, &nominal, limits), limits));
}

// A template read from a Vicon subject, recorded as coming from its file.
ProjectResource<SkeletonTemplate> viconTemplateResource(const ViconSubject& subject,
                                                        const std::string& file) {
  ProjectResource<SkeletonTemplate> record;
  record.origin = ResourceOrigin::kFile;
  record.file = std::filesystem::absolute(file);
  record.value = viconTemplate(subject);
  return record;
}

// A marker set read from a Vicon subject for the template in use.
ProjectResource<MarkerSet> viconMarkerSetResource(const ViconSubject& subject,
                                                  const SkeletonTemplate& skeleton,
                                                  const std::string& file) {
  ProjectResource<MarkerSet> record;
  record.origin = ResourceOrigin::kFile;
  record.file = std::filesystem::absolute(file);
  record.value = viconMarkerSet(subject, skeleton);
  return record;
}

// Records the session's gym, template, marker set, settings and results in the project.
void recordInProject(const MarkerTrial& trial, const ProjectResource<SkeletonTemplate>& skeleton,
                     const ProjectResource<MarkerSet>& markerSet, const LocalSettings& local,
                     const GlobalSettings* globalSettings, const LocalResult& localResult,
                     const GlobalResult* global, const std::vector<GlobalMarker>* markers,
                     Project* project) {
  project->gym = referenceTrialFile(trial.sourceFile());
  project->skeletonTemplate = skeleton;
  project->markerSet = markerSet;
  project->partition.threshold = localResult.partition.threshold;
  project->partition.robustSpread = local.robustSpread;
  project->partition.expectedSetCount = local.expectedSetCount;
  project->partition.sets.clear();
  for (const SetAssociation& set : localResult.associations) {
    RigidSetRecord record;
    for (int m : set.markers) record.labels.push_back(trial.labels().at(m));
    if (set.segment >= 0) record.segment = skeleton.value.articulation(set.segment).name;
    project->partition.sets.push_back(record);
  }
  project->solver.local = localSettingsToJson(local);
  if (globalSettings) project->solver.global = globalSettingsToJson(*globalSettings);
  project->results = makeProjectResults(trial, localResult, global, markers);
}

// The line printed on success: "fit: stages local+global, 1500 frames, marker residual RMS
// 2.31 mm, worst joint precision 3.10 mm (LeftKnee), 8.42 s -> DIR". The precision is the
// stage's that made the skeleton: the whole fit's (GlobalResult::JointOffset::precision) after
// the global stage, else the local stage's eq. 11.
std::string summaryLine(const GlobalResult* global, int frames, double residual,
                        const LocalResult& local, const std::string& out, double seconds) {
  double worst = -1.0;
  std::string worstName;
  const auto consider = [&](const std::string& name, double value) {
    if (std::isfinite(value) && value > worst) {
      worst = value;
      worstName = name;
    }
  };
  if (global != nullptr) {
    for (const GlobalResult::JointOffset& joint : global->jointOffsets) {
      consider(joint.name, joint.precision);
    }
  } else {
    for (const JointEstimate& joint : local.joints) {
      if (joint.estimated()) consider(joint.name, joint.precision);
    }
  }
  char precision[160] = "n/a";
  if (worst >= 0.0) {
    std::snprintf(precision, sizeof precision, "%.2f mm (%s)", worst, worstName.c_str());
  }
  char line[512];
  std::snprintf(line, sizeof line,
                "fit: stages %s, %d frames, marker residual RMS %.2f mm, worst joint precision "
                "%s, %.2f s -> ",
                global != nullptr ? "local+global" : "local", frames, residual, precision,
                seconds);
  return line + out + "\n";
}

// An exit of the fit before it could run, its message already printed.
struct FitStopped {
  int code;
};

// The trial a fit without one on its command line takes from its project: the project's gym,
// checked against the file on disk.
std::string projectGymTrial(const FitOptions& options, const Project& project, bool haveProject) {
  if (!project.gym) {
    printError(options.project + (haveProject ? ": the project has no gym trial; give one"
                                              : ": no such project; give a trial to start it"));
    throw FitStopped{kExitBadInput};
  }
  const TrialCheck check =
      checkTrial(kGymTrialId, *project.gym, std::filesystem::path(options.project).parent_path());
  if (check.status == TrialStatus::kMissing || check.status == TrialStatus::kMoved) {
    printError(options.project + ": " + check.message);
    throw FitStopped{kExitBadInput};
  }
  if (check.status == TrialStatus::kChanged) {
    std::cerr << "skelfit: warning: " << options.project << ": " << check.message << "\n";
  }
  return project.gym->path.string();
}

// The template and marker set a fit uses, as the project records them, and the Vicon subject
// given as either (its structure is also the one --vsk writes).
struct FitResources {
  std::optional<ViconSubject> subject;
  ProjectResource<SkeletonTemplate> templateRecord;
  ProjectResource<MarkerSet> markerSetRecord;
};

// The command line's template and marker set, else the project's. `context` names the file
// being read, for an error's message.
FitResources fitResources(const FitOptions& options, const Project& project, std::string* context) {
  FitResources resources;
  *context = options.templateName;
  const bool viconTemplateGiven = options.templateGiven && isViconSubjectPath(options.templateName);
  const bool viconMarkerSetGiven = options.markerSetGiven && isViconSubjectPath(options.markerSet);
  if (viconTemplateGiven) resources.subject = readViconSubject(options.templateName);
  resources.templateRecord =
      (project.skeletonTemplate && !options.templateGiven) ? *project.skeletonTemplate
      : viconTemplateGiven ? viconTemplateResource(*resources.subject, options.templateName)
                           : templateResource(options.templateName);
  const SkeletonTemplate& skeleton = resources.templateRecord.value;
  *context = options.markerSet;
  std::optional<ViconSubject> markerSubject;
  if (viconMarkerSetGiven) markerSubject = readViconSubject(options.markerSet);
  if (!resources.subject && markerSubject) resources.subject = markerSubject;
  resources.markerSetRecord =
      (project.markerSet && !options.markerSetGiven) ? *project.markerSet
      : viconMarkerSetGiven ? viconMarkerSetResource(*markerSubject, skeleton, options.markerSet)
                            : markerSetResource(options.markerSet);
  return resources;
}

// The trial's labels matched to the marker set. Stops the fit of a trial with no marker data or
// none the marker set names (a bundled set may name them: a trial given a marker-set file of
// another lab).
MarkerMatch matchMarkers(const FitOptions& options, const MarkerTrial& recorded,
                         const MarkerSet& markerSet) {
  if (recorded.frameCount() == 0 || recorded.markerCount() == 0) {
    printError(options.trial + ": the trial has no marker data");
    throw FitStopped{kExitBadInput};
  }
  MarkerMatch match = markerSet.match(recorded.labels());
  if (match.matchedCount() == 0) {
    std::string hint;
    const std::optional<MarkerSetFit> best = bestBundledMarkerSet(recorded.labels());
    if (best && best->namesTheTrial()) {  // one shared "Sternum" is no advice
      hint = "; marker set '" + best->name + "' names " + std::to_string(best->matched) +
             " of them: give --markerset " + best->name;
    }
    printError(options.trial + ": no marker label matches marker set '" + markerSet.name() + "'" +
               hint);
    throw FitStopped{kExitBadInput};
  }
  return match;
}

// The default marker set on a trial labelled for another (kineticstoolkit's Plug-in Gait tennis
// serve: cmu41 names 32 of its 39 markers and leaves the pelvis's four, RBAK and RTIB on no
// segment), or a trial with its subject's Vicon calibration beside it: the advice, which the
// fit says on stderr and in the report and then goes on as asked.
std::optional<std::string> markerSetAdvice(const FitOptions& options, const MarkerTrial& recorded,
                                           const MarkerSet& markerSet, const MarkerMatch& match) {
  const int matched = match.matchedCount();
  if (const std::optional<std::filesystem::path> vsk =
          viconSubjectFileBeside(options.trial, match.subject)) {
    // Vicon keeps a subject's calibration beside its trials, named after the subject that
    // prefixes the labels (Nick01.vsk for "Nick01:LFHD"): its markers are the trial's.
    return options.trial + ": its subject's Vicon calibration " + vsk->string() +
           " is beside it; give --markerset " + vsk->string() + " to fit with its markers";
  }
  const std::optional<MarkerSetFit> best = bestBundledMarkerSet(recorded.labels());
  if (best && best->name != markerSet.name() && best->matched > matched && best->namesTheTrial()) {
    return options.trial + ": its labels match marker set '" + best->name + "' (" +
           std::to_string(best->matched) + " of its " + std::to_string(best->entries) +
           " markers) better than the default '" + markerSet.name() + "' (" +
           std::to_string(matched) + " of " + std::to_string(markerSet.entries().size()) +
           "); give --markerset " + best->name;
  }
  return std::nullopt;
}

// The local stage's settings: the project's, with the command line's symmetry, extras and
// threads.
LocalSettings localSettingsFor(const FitOptions& options, const Project& project) {
  LocalSettings settings;
  if (!project.solver.local.empty()) {
    settings = localSettingsFromProject(project.solver.local, options.project);
  }
  settings.adjustment.symmetric = options.symmetric || settings.adjustment.symmetric;
  if (options.fitExtras) settings.fitExtras = *options.fitExtras;
  settings.adjustment.threads =
      options.threads > 0
          ? std::min(options.threads, 64)
          : static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
  return settings;
}

// The global stage's settings: the project's, with what the command line gives.
GlobalSettings globalSettingsFor(const FitOptions& options, const Project& project) {
  GlobalSettings settings;
  if (!project.solver.global.empty()) {
    settings = globalSettingsFromProject(project.solver.global, options.project);
  }
  settings.symmetric = options.symmetric;
  if (options.smoothness) settings.smoothnessWeight = *options.smoothness;
  if (options.huberMm) settings.huberMm = *options.huberMm;
  if (options.jointLimits) settings.jointLimits = true;
  if (options.freeOffsets) settings.freeOffsets = *options.freeOffsets;
  if (options.slidingMarkers) settings.slidingMarkers = *options.slidingMarkers;
  if (options.threads > 0) settings.threads = options.threads;
  return settings;
}

// The envelope over the fitted skeleton and markers: a rest-pose mesh, or with .glb the rigged
// envelope with the skeleton and the solved motion; its size and time in the report.
void writeEnvelope(const FitOptions& options, const MarkerTrial& trial, const GlobalResult& global,
                   LabUpAxis labUp, nlohmann::ordered_json* report) {
  const envelope::Envelope skin = envelope::buildEnvelope(global.skeleton);
  if (lowerExtension(options.envelope) == ".glb") {
    envelope::writeGlb(skin, global.skeleton, global.poses, trial.rate(), options.envelope,
                       labUp == LabUpAxis::kY ? envelope::LabUpAxis::kY : envelope::LabUpAxis::kZ);
  } else {
    envelope::writeMesh(skin, options.envelope);
  }
  const auto& t = skin.timings;
  (*report)["timings"]["envelope"] = t.fit + t.sample + t.polygonise + t.process + t.skinning;
  (*report)["envelope"] = {{"file", options.envelope},
                           {"faces", static_cast<int>(skin.triangles.size())},
                           {"vertices", static_cast<int>(skin.vertices.size())}};
}

// skeleton.bvh of a stage's skeleton and poses in the output directory, the lab's vertical
// detected from the poses; that vertical.
LabUpAxis writeSkeletonBvh(const FitOptions& options, const SkeletonTemplate& skeleton,
                           const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed,
                           double rate) {
  BvhOptions bvh;
  bvh.units = options.bvhUnits;
  bvh.labUp = detectLabUp(poses, posed);
  writeBvh(skeleton, poses, rate, bvh, std::filesystem::path(options.out) / "skeleton.bvh");
  return bvh.labUp;
}

// The global stage's outputs besides report.json: joints.csv, skeleton.bvh, fitted.c3d, and the
// calibrated Vicon subject and the envelope when asked for.
void writeGlobalOutputs(const FitOptions& options, const MarkerTrial& trial,
                        const GlobalResult& global, const std::vector<GlobalMarker>& markers,
                        const std::optional<ViconSubject>& subject, nlohmann::ordered_json* report,
                        std::string* context) {
  const std::filesystem::path out(options.out);
  writeFileAtomically(out / "joints.csv", posedJointsCsv(trial, global));
  const LabUpAxis labUp =
      writeSkeletonBvh(options, global.skeleton, global.poses, global.posed, trial.rate());
  writeC3d(fittedTrial(trial, global, markers), out / "fitted.c3d");
  if (!options.vsk.empty()) {
    // The calibrated subject: the given subject's structure, else one built from the fit.
    *context = options.vsk;
    const std::string name = std::filesystem::path(options.trial).stem().string();
    writeFileAtomically(options.vsk, subject ? viconSubjectWithFit(*subject, global.skeleton)
                                             : viconSubjectFromSkeleton(global.skeleton, name));
    (*report)["vsk"] = options.vsk;
    *context = options.out;
  }
  if (!options.envelope.empty()) {
    *context = options.envelope;
    writeEnvelope(options, trial, global, labUp, report);
    *context = options.out;
  }
}

}  // namespace

int runFit(const Arguments& arguments) {
  const auto started = std::chrono::steady_clock::now();
  const auto secondsTaken = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  };
  FitOptions options;
  std::string why;
  if (!parseArguments(arguments, &options, &why)) {
    printError(why + " (" + kFitUsage + ")");
    return kExitBadInput;
  }
  std::string context = options.project.empty() ? options.trial : options.project;
  ProgressLine progress("fit", options.quiet);
  try {
    // A project supplies what the command line leaves out: the gym, template, marker set and
    // solver settings of the actor's session.
    Project project;
    const bool haveProject = !options.project.empty() && std::filesystem::exists(options.project);
    if (haveProject) project = loadProject(options.project);
    if (options.trial.empty()) options.trial = projectGymTrial(options, project, haveProject);
    context = options.trial;
    const MarkerTrial recorded = readTrial(options.trial);
    const FitResources resources = fitResources(options, project, &context);
    const SkeletonTemplate& skeleton = resources.templateRecord.value;
    const MarkerSet& markerSet = resources.markerSetRecord.value;
    options.templateName = skeleton.name();
    options.markerSet = markerSet.name();
    if (!markerSet.isCompatible(skeleton, &why)) {
      printError(options.markerSet + ": " + why);
      return kExitBadInput;
    }
    context = options.trial;
    const MarkerMatch match = matchMarkers(options, recorded, markerSet);
    std::optional<std::string> advice;
    if (!options.markerSetGiven && !project.markerSet) {
      advice = markerSetAdvice(options, recorded, markerSet, match);
      if (advice) std::cerr << "skelfit: warning: " << *advice << "\n";
    }
    // The limits of the report's quality state: the project's (as the studio judges it).
    const QualityThresholds qualityLimits =
        project.solver.quality.empty()
            ? QualityThresholds()
            : qualityThresholdsFromJson(project.solver.quality, options.project);
    const LocalSettings settings = localSettingsFor(options, project);
    options.symmetric = settings.adjustment.symmetric;
    // Capture faults (swapped labels, ghosts, markers that came off, long gaps): their samples
    // are left out of both stages, as missing.
    FaultSettings faultSettings;
    faultSettings.enabled = options.detectFaults;
    const auto faultsStarted = std::chrono::steady_clock::now();
    const FaultReport faults = detectFaults(
        recorded, faultGroupsForFit(recorded, skeleton, markerSet, settings), faultSettings);
    const MarkerTrial trial = withoutFaults(recorded, faults);
    const double faultSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - faultsStarted).count();
    const auto localProgress = [&](const std::string& stage, double fraction) {
      return progress.update("local " + stage, fraction);
    };
    const LocalResult result = runLocalStage(trial, skeleton, markerSet, settings, localProgress);
    progress.clear();

    context = options.out;
    std::error_code error;
    std::filesystem::create_directories(options.out, error);
    if (error || !std::filesystem::is_directory(options.out)) {
      printError(options.out + ": cannot create the output directory");
      return kExitBadInput;
    }
    const std::filesystem::path out(options.out);
    nlohmann::ordered_json report = reportJson(options, trial, skeleton, settings, result);
    addFaultReport(recorded, faults, options.detectFaults, &report);
    if (advice) report["warnings"].push_back(*advice);
    report["timings"]["faults"] = faultSeconds;
    report["timings"]["total"] = report["timings"]["total"].get<double>() + faultSeconds;
    if (options.stage == "global" && result.adjustment.done) {
      GlobalSettings globalSettings = globalSettingsFor(options, project);
      context = options.trial;
      const std::vector<GlobalMarker> markers = globalMarkers(trial, result, markerSet);
      GlobalResult global = runGlobalStage(
          trial, result.adjustment.skeleton, result.adjustment.poses, markers, globalSettings,
          [&](const std::string& stage, double f, double) {
            return progress.update("global " + stage, f);
          });
      addRigidSetPointWarnings(trial, result, markers, &global);
      progress.clear();
      context = options.out;
      addGlobalReport(trial, globalSettings, markers, global, &report);
      addQuality(makeProjectResults(trial, result, &global, &markers), skeleton, qualityLimits,
                 &report);
      writeGlobalOutputs(options, trial, global, markers, resources.subject, &report, &context);
      writeFileAtomically(out / "report.json", report.dump(2) + "\n");
      if (!options.project.empty()) {
        context = options.project;
        recordInProject(trial, resources.templateRecord, resources.markerSetRecord, settings,
                        &globalSettings, result, &global, &markers, &project);
        saveProject(project, options.project);
      }
      std::cout << summaryLine(&global, trial.frameCount(), global.rms, result, options.out,
                               secondsTaken())
                << std::flush;
      return kExitOk;
    }
    writeFileAtomically(out / "joints.csv", localJointsCsv(trial, skeleton, result));
    if (result.adjustment.done) {
      addQuality(makeProjectResults(trial, result, nullptr, nullptr), skeleton, qualityLimits,
                 &report);
      writeSkeletonBvh(options, result.adjustment.skeleton, result.adjustment.poses,
                       result.adjustment.posed, trial.rate());
    }
    writeFileAtomically(out / "report.json", report.dump(2) + "\n");
    if (!options.project.empty() && result.adjustment.done) {
      context = options.project;
      recordInProject(trial, resources.templateRecord, resources.markerSetRecord, settings, nullptr,
                      result, nullptr, nullptr, &project);
      saveProject(project, options.project);
    }
    if (!result.adjustment.done) {
      printError(options.trial + ": no joint could be estimated; skeleton.bvh was not written");
      return kExitFailed;
    }
    std::cout << summaryLine(nullptr, trial.frameCount(), result.adjustment.rmsResidual, result,
                             options.out, secondsTaken())
              << std::flush;
    return kExitOk;
  } catch (const FitStopped& stopped) {
    progress.clear();
    return stopped.code;
  } catch (const std::exception& error) {
    progress.clear();
    printError(errorMessage(error, context));
    return kExitBadInput;
  }
}

}  // namespace skelfit::cli
