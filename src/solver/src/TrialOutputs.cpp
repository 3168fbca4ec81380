#include "skelfit/solver/TrialOutputs.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/FitResults.h"
#include "skelfit/solver/Referential.h"

namespace skelfit {

namespace {

using Clock = std::chrono::steady_clock;

std::string number(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.3f", value);
  return buffer;
}

nlohmann::ordered_json finiteOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

nlohmann::ordered_json reportJson(const TrialOutputSource& source, const MarkerTrial& trial,
                                  const TrialSolution& solution, const FilledTrial& filled,
                                  const TrialSolveSettings& settings,
                                  const QualityThresholds& quality) {
  const GlobalResult& motion = solution.motion;
  nlohmann::ordered_json report;
  report["trial"] = source.id;
  report["name"] = source.name;
  report["file"] = source.file.string();
  report["sha256"] = source.sha256;
  report["project"] = source.project;
  report["skeleton_sha256"] = skeletonSha256(motion.skeleton);
  report["frames"] = trial.frameCount();
  report["rate"] = trial.rate();
  report["first_frame"] = trial.firstFrame();
  report["model_markers"] = static_cast<int>(solution.markers.size());
  report["unknown_labels"] = solution.unknownLabels;
  report["absent_markers"] = solution.absentMarkers;
  report["minimum_seen_markers"] = solution.minimumSeen;
  // The capture faults found (their samples solved as missing), and a warning per fault after
  // the trial reader's.
  report["faults"] = nlohmann::ordered_json::parse(faultsJson(solution.faults, trial));
  nlohmann::ordered_json warnings = trial.warnings();
  for (const MarkerFault& fault : solution.faults.faults) {
    warnings.push_back(faultWarning(fault, trial));
  }
  report["warnings"] = warnings;
  nlohmann::ordered_json flagged = nlohmann::ordered_json::array();
  for (int f : solution.flaggedFrames()) flagged.push_back(trial.firstFrame() + f);
  nlohmann::ordered_json frameRms = nlohmann::ordered_json::array();
  for (double rms : motion.frameRms) frameRms.push_back(finiteOrNull(rms));
  const int posedFrames = trial.frameCount() - static_cast<int>(flagged.size());
  report["residuals"] = {{"rms", finiteOrNull(motion.rms)},
                         {"posed_frames", posedFrames},
                         {"flagged_frames", flagged},
                         {"frame_rms", frameRms},
                         {"seen_markers", solution.seenMarkers}};
  // The state the studio's Trials dock shows for this solve (good / check / bad).
  report["quality"] = nlohmann::ordered_json::parse(qualityReportJson(
      judgeTrialSolve(motion.rms, static_cast<int>(flagged.size()), trial.frameCount(), quality),
      quality));
  nlohmann::ordered_json markers = nlohmann::ordered_json::object();
  int filledTotal = 0;
  for (size_t m = 0; m < solution.markers.size(); ++m) {
    const int k = solution.markers[m].trialMarker;
    markers[trial.labels()[k]] = {
        {"segment", motion.skeleton.articulation(solution.markers[m].segment).name},
        {"weight", solution.markers[m].weight},
        {"residual_rms", finiteOrNull(motion.markerRms[m])},
        {"missing_samples", trial.frameCount() - trial.seenCount(k)},
        {"filled_samples", filled.filledSamples[k]}};
    if (m < motion.markerModels.size()) {
      markers[trial.labels()[k]].update(
          nlohmann::ordered_json::parse(markerModelJson(motion.markerModels[m])));
    }
    filledTotal += filled.filledSamples[k];
  }
  report["markers"] = markers;
  report["filled"] = {{"file", "filled.c3d"},
                      {"samples", filledTotal},
                      {"flag",
                       "POINT residual 0 marks filled samples and joint centres; "
                       "measured samples keep a positive residual"}};
  report["settings"] = nlohmann::ordered_json::parse(globalSettingsToJson(settings.motion));
  report["settings"]["threads"] = settings.motion.threads;
  return report;
}

}  // namespace

std::string jointsCsv(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                      const std::function<std::vector<Eigen::Vector3d>(int)>& jointsOfFrame) {
  std::string out = "frame,time";
  for (const Articulation& a : skeleton.articulations()) {
    out += "," + a.name + ".x," + a.name + ".y," + a.name + ".z";
  }
  out += "\n";
  for (int f = 0; f < trial.frameCount(); ++f) {
    out += std::to_string(trial.firstFrame() + f);
    char time[32];
    std::snprintf(time, sizeof time, ",%.6f", trial.time(f));
    out += time;
    const std::vector<Eigen::Vector3d> joints = jointsOfFrame(f);
    for (int j = 0; j < skeleton.articulationCount(); ++j) {
      const bool known = j < static_cast<int>(joints.size()) && isKnown(joints[j]);
      for (int c = 0; c < 3; ++c) {
        out += ",";
        if (known) out += number(joints[j][c]);
      }
    }
    out += "\n";
  }
  return out;
}

std::string markerModelJson(const PointTarget& model) {
  nlohmann::ordered_json entry = nlohmann::ordered_json::object();
  if (model.model != TargetModel::kCircle) {
    entry["model"] = "fixed";
    return entry.dump();
  }
  entry["model"] = "circle";
  entry["circle"] = {{"centre", {model.local.x(), model.local.y(), model.local.z()}},
                     {"axis", {model.axis.x(), model.axis.y(), model.axis.z()}},
                     {"radius", model.radius}};
  return entry.dump();
}

std::string posedJointsCsv(const MarkerTrial& trial, const GlobalResult& result) {
  return jointsCsv(trial, result.skeleton, [&](int f) {
    const bool posed = f < static_cast<int>(result.posed.size()) && result.posed[f];
    return posed ? jointPositions(result.skeleton, result.poses[f])
                 : std::vector<Eigen::Vector3d>();
  });
}

std::string unsolvedTrialProblem(const MarkerTrial& trial, const TrialSolution& solution) {
  if (static_cast<int>(solution.flaggedFrames().size()) < trial.frameCount()) return {};
  return "no frame has enough markers seen (at least " + std::to_string(solution.minimumSeen) +
         " of the skeleton's) to be solved";
}

void writeTrialOutputs(const std::filesystem::path& directory, const TrialOutputSource& source,
                       const MarkerTrial& trial, const TrialSolution& solution,
                       const TrialSolveSettings& settings, const QualityThresholds& quality,
                       BvhUnits bvhUnits, const TrialOutputTimings& timings) {
  const auto startWrite = Clock::now();
  const double solveSeconds =
      solution.motion.timings.empty() ? 0.0 : solution.motion.timings.back().second;
  const FilledTrial filled = gapFilledTrial(trial, solution);
  writeFileAtomically(directory / "joints.csv", posedJointsCsv(trial, solution.motion));
  BvhOptions bvh;
  bvh.units = bvhUnits;
  bvh.labUp = detectLabUp(solution.motion.poses, solution.motion.posed);
  writeBvh(solution.motion.skeleton, solution.motion.poses, trial.rate(), bvh,
           directory / "skeleton.bvh");
  C3dWriteOptions c3d;
  c3d.filledMask = filled.filledMask;
  writeC3d(filled.trial, directory / "filled.c3d", c3d);
  nlohmann::ordered_json report = reportJson(source, trial, solution, filled, settings, quality);
  const double writeSeconds = secondsSince(startWrite);
  report["timings"] = {
      {"read", timings.readSeconds},
      {"solve", solveSeconds},
      {"write", writeSeconds},
      {"total", secondsSince(timings.start)},
      {"frames_per_second", solveSeconds > 0 ? trial.frameCount() / solveSeconds : 0.0}};
  writeFileAtomically(directory / "report.json", report.dump(2) + "\n");
}

}  // namespace skelfit
