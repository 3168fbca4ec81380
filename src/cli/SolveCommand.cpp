// skelfit solve --project FILE [TRIAL...] --out DIR: solves session trials with the project's
// fitted skeleton; per trial DIR/<id>/ receives skeleton.bvh, joints.csv, report.json and
// filled.c3d.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "CommandSupport.h"
#include "Commands.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/FitQuality.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Sha256.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/FitResults.h"
#include "skelfit/solver/TrialOutputs.h"
#include "skelfit/solver/TrialSolve.h"

namespace skelfit::cli {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr const char* kSolveUsage =
    "usage: skelfit solve --project FILE.skelfit [TRIAL...] [--bvh-units mm|cm|m] "
    "[--threads N] [--update-project] [--quiet] [--faults detect|ignore] --out DIR";

struct SolveOptions {
  std::string project;
  std::vector<std::string> trials;
  std::string out;
  BvhUnits bvhUnits = BvhUnits::kCentimetres;
  int threads = 0;
  bool updateProject = false;
  bool quiet = false;  ///< no progress on stderr
  bool detectFaults = true;  ///< capture faults found and solved as missing
};

bool parseArguments(const Arguments& arguments, SolveOptions* options, std::string* why) {
  for (size_t i = 0; i < arguments.size(); ++i) {
    const std::string& a = arguments[i];
    auto value = [&](std::string* target) { return optionValue(arguments, &i, target, why); };
    if (a == "--project") {
      if (!value(&options->project)) return false;
    } else if (a == "--out") {
      if (!value(&options->out)) return false;
    } else if (a == "--bvh-units") {
      std::string units;
      if (!value(&units)) return false;
      if (!parseBvhUnits(units, &options->bvhUnits)) {
        *why = "--bvh-units must be mm, cm or m";
        return false;
      }
    } else if (a == "--threads") {
      std::string text;
      if (!value(&text) || !parseThreads(text, &options->threads, why)) return false;
    } else if (a == "--faults") {
      std::string mode;
      if (!value(&mode) || !parseFaultsMode(mode, &options->detectFaults, why)) return false;
    } else if (a == "--update-project") {
      options->updateProject = true;
    } else if (a == "--quiet") {
      options->quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      *why = "unknown option '" + a + "'";
      return false;
    } else {
      options->trials.push_back(a);
    }
  }
  if (options->project.empty()) {
    *why = "--project FILE is required";
    return false;
  }
  if (options->out.empty()) {
    *why = "--out DIR is required";
    return false;
  }
  return true;
}

// One trial to solve: a session trial, the gym, or a file not in the project.
struct Job {
  std::string id;  // output subdirectory name and how the trial is reported
  std::string name;
  fs::path file;
  std::optional<TrialReference> reference;  // recorded reference (session trials and the gym)
  bool session = false;                     // a session trial (its solve state can be recorded)
};

bool samePath(const fs::path& a, const fs::path& b) {
  std::error_code error;
  return fs::equivalent(a, b, error) && !error;
}

// The jobs for the TRIAL arguments (every session trial when none); false and why on an unknown
// trial.
bool resolveJobs(const Project& project, const SolveOptions& options, std::vector<Job>* jobs,
                 std::string* why) {
  auto sessionJob = [](const SessionTrial& trial) {
    return Job{trial.id, trial.name, trial.file.path, trial.file, true};
  };
  if (options.trials.empty()) {
    for (const SessionTrial& trial : project.trials) jobs->push_back(sessionJob(trial));
    if (jobs->empty()) {
      *why = options.project +
             ": the project has no session trials to solve; add them with `skelfit project "
             "add-trial " +
             options.project + " TRIAL`";
      return false;
    }
    return true;
  }
  for (const std::string& argument : options.trials) {
    if (const SessionTrial* trial = project.findTrial(argument)) {
      jobs->push_back(sessionJob(*trial));
      continue;
    }
    if (argument == kGymTrialId && project.gym) {
      jobs->push_back(Job{kGymTrialId, kGymTrialId, project.gym->path, *project.gym, false});
      continue;
    }
    const SessionTrial* byPath = nullptr;
    for (const SessionTrial& trial : project.trials) {
      if (samePath(trial.file.path, argument)) byPath = &trial;
    }
    if (byPath) {
      jobs->push_back(sessionJob(*byPath));
    } else if (project.gym && samePath(project.gym->path, argument)) {
      jobs->push_back(Job{kGymTrialId, kGymTrialId, project.gym->path, *project.gym, false});
    } else if (fs::is_regular_file(argument)) {
      const std::string stem = safeName(fs::path(argument).stem().string());
      jobs->push_back(
          Job{stem, stem, fs::absolute(argument).lexically_normal(), std::nullopt, false});
    } else {
      std::string ids;
      for (const SessionTrial& trial : project.trials) ids += (ids.empty() ? "" : ", ") + trial.id;
      *why = options.project + ": no trial \"" + argument + "\" in the project" +
             (ids.empty() ? "" : " (its trials: " + ids + ")") + " and no such file";
      return false;
    }
  }
  // Output directories must not collide.
  for (size_t a = 0; a < jobs->size(); ++a) {
    for (size_t b = 0; b < a; ++b) {
      if ((*jobs)[a].id == (*jobs)[b].id) {
        *why = "trial \"" + (*jobs)[a].id + "\" is given twice (or two files share its name)";
        return false;
      }
    }
  }
  return true;
}

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Solves one job into DIR/<id>; an empty string on success, else why it failed.
std::string solveJob(const Job& job, const Project& project, const SolveOptions& options,
                     const TrialSolveSettings& settings, const QualityThresholds& quality,
                     const fs::path& projectDirectory, ProgressLine& progress) {
  const auto start = Clock::now();
  const std::string what = "trial \"" + job.id + "\" (" + job.file.string() + ")";
  if (job.reference) {
    const TrialCheck check = checkTrial(job.id, *job.reference, projectDirectory);
    switch (check.status) {
      case TrialStatus::kOk:
        break;
      case TrialStatus::kChanged:
        return what +
               ": its content changed since it was added to the project (SHA-256 differs); "
               "if the new content is right, relink it: skelfit project relink-trial " +
               options.project + " " + job.id + " " + job.file.string();
      case TrialStatus::kMissing:
        return what + ": the file is missing";
      case TrialStatus::kMoved:
        return what + ": the file is missing; a file of that name is at " +
               check.candidates.front().string() + " (relink it: skelfit project relink-trial " +
               options.project + " " + job.id + " " + check.candidates.front().string() + ")";
    }
  }
  std::string context = job.file.string();
  try {
    const MarkerTrial trial = readTrial(job.file);
    const std::string fileSha256 = job.reference ? job.reference->sha256 : sha256OfFile(job.file);
    const double readSeconds = secondsSince(start);
    if (trial.frameCount() == 0 || trial.markerCount() == 0) return what + ": no marker data";
    const SkeletonTemplate& fitted = *project.results->skeleton;
    const TrialSolution solution =
        solveTrial(trial, fitted, settings, [&](const std::string& stage, double f, double) {
          return progress.update(job.id + " " + stage, f);
        });
    progress.clear();
    const std::string problem = unsolvedTrialProblem(trial, solution);
    if (!problem.empty()) return what + ": " + problem;
    const std::vector<int> flagged = solution.flaggedFrames();
    const double solveSeconds = solution.motion.timings.back().second;
    const fs::path directory = fs::path(options.out) / job.id;
    context = directory.string();
    std::error_code error;
    fs::create_directories(directory, error);
    if (error || !fs::is_directory(directory)) return directory.string() + ": cannot create it";
    TrialOutputTimings timings;
    timings.start = start;
    timings.readSeconds = readSeconds;
    writeTrialOutputs(directory, {job.id, job.name, job.file, fileSha256, options.project}, trial,
                      solution, settings, quality, options.bvhUnits, timings);
    char line[512];
    std::snprintf(line, sizeof line,
                  "%s: solved %d frames (%d flagged), residual RMS %.2f mm, %.2f s (%.0f frames/s) "
                  "-> %s\n",
                  job.id.c_str(), trial.frameCount(), static_cast<int>(flagged.size()),
                  solution.motion.rms, solveSeconds,
                  trial.frameCount() / std::max(solveSeconds, 1e-9), directory.string().c_str());
    std::cout << line << std::flush;
    return {};
  } catch (const InputError& error) {
    return what + ": " +
           (error.file().empty() || error.file() == job.file.string() ? error.problem()
                                                                      : error.what());
  } catch (const std::exception& error) {
    return what + ": " + context + ": " + error.what();
  }
}

}  // namespace

int runSolve(const Arguments& arguments) {
  SolveOptions options;
  std::string why;
  if (!parseArguments(arguments, &options, &why)) {
    printError(why + " (" + kSolveUsage + ")");
    return kExitBadInput;
  }
  Project project;
  try {
    project = loadProject(options.project);
  } catch (const InputError& error) {
    printError(error.what());
    return kExitBadInput;
  }
  const bool placed = [&] {
    if (!project.results || !project.results->skeleton) return false;
    for (const Articulation& a : project.results->skeleton->articulations()) {
      for (const MarkerAttachment& m : a.markers) {
        if (m.localPosition && m.localPosition->allFinite()) return true;
      }
    }
    return false;
  }();
  if (!placed) {
    printError(options.project +
               ": the project has no fitted skeleton with placed markers; calibrate it first: "
               "skelfit fit --project " +
               options.project + " --out DIR");
    return kExitBadInput;
  }
  TrialSolveSettings settings;
  QualityThresholds quality;
  try {
    if (!project.solver.global.empty()) {
      settings.motion = globalSettingsFromProject(project.solver.global, options.project);
    }
    if (!project.solver.quality.empty()) {
      quality = qualityThresholdsFromJson(project.solver.quality, options.project);
    }
  } catch (const InputError& error) {
    printError(error.what());
    return kExitBadInput;
  }
  if (options.threads > 0) settings.motion.threads = options.threads;
  settings.faults.enabled = options.detectFaults;
  std::vector<Job> jobs;
  if (!resolveJobs(project, options, &jobs, &why)) {
    printError(why);
    return kExitBadInput;
  }
  std::error_code error;
  fs::create_directories(options.out, error);
  if (error || !fs::is_directory(options.out)) {
    printError(options.out + ": cannot create the output directory");
    return kExitBadInput;
  }
  const fs::path projectDirectory = fs::absolute(options.project).parent_path();
  std::vector<std::string> failed;
  std::vector<std::pair<std::string, std::string>> outcomes;  // session trial id, failure or ""
  ProgressLine progress("solve", options.quiet);
  for (const Job& job : jobs) {
    const std::string failure =
        solveJob(job, project, options, settings, quality, projectDirectory, progress);
    progress.clear();
    if (!failure.empty()) {
      printError(failure);
      failed.push_back(job.id);
    }
    if (job.session) outcomes.emplace_back(job.id, failure);
  }
  if (options.updateProject && !outcomes.empty()) {
    // Read again, so that edits made while solving are kept; record the trials whose file is the
    // one solved.
    try {
      Project current = loadProject(options.project);
      const std::string digest = skeletonSha256(*project.results->skeleton);
      for (const auto& [id, failure] : outcomes) {
        SessionTrial* trial = current.findTrial(id);
        const SessionTrial* solved = project.findTrial(id);
        if (!trial || trial->file.path != solved->file.path ||
            trial->file.sha256 != solved->file.sha256) {
          continue;
        }
        trial->solve.status = failure.empty() ? SolveStatus::kSolved : SolveStatus::kFailed;
        trial->solve.message = failure;
        trial->solve.skeletonSha256 = digest;
      }
      saveProject(current, options.project);
    } catch (const InputError& error) {
      printError(std::string(error.what()) + " (the solve states were not recorded)");
      return kExitFailed;
    }
  }
  if (!failed.empty()) {
    std::string names;
    for (const std::string& id : failed) names += (names.empty() ? "" : ", ") + id;
    printError(std::to_string(failed.size()) + " of " + std::to_string(jobs.size()) +
               " trials failed: " + names);
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace skelfit::cli
