// skelfit project list|add-trial|remove-trial|relink-trial: the session trials of a project.

#include <cctype>
#include <filesystem>
#include <iostream>

#include "CommandSupport.h"
#include "Commands.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kProjectUsage =
    "usage: skelfit project list FILE.skelfit | "
    "skelfit project add-trial FILE.skelfit TRIAL [--id ID] [--name NAME] | "
    "skelfit project remove-trial FILE.skelfit ID | "
    "skelfit project relink-trial FILE.skelfit ID TRIAL";

// Ids name output directories: letters, digits, '-', '_' and '.', not starting with '.'.
bool validId(const std::string& id) {
  if (id.empty() || id[0] == '.' || id == kGymTrialId || id.size() > 128) return false;
  for (char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') {
      return false;
    }
  }
  return true;
}

const char* stateName(TrialState state) {
  switch (state) {
    case TrialState::kNotSolved:
      return "not-solved";
    case TrialState::kSolved:
      return "solved";
    case TrialState::kFailed:
      return "failed";
    case TrialState::kStale:
      return "stale";
  }
  return "?";
}

const char* statusName(TrialStatus status) {
  switch (status) {
    case TrialStatus::kOk:
      return "ok";
    case TrialStatus::kMissing:
      return "missing";
    case TrialStatus::kMoved:
      return "moved";
    case TrialStatus::kChanged:
      return "changed";
  }
  return "?";
}

std::string knownIds(const Project& project) {
  std::string ids;
  for (const SessionTrial& trial : project.trials) ids += (ids.empty() ? "" : ", ") + trial.id;
  return ids.empty() ? "the project has no session trials" : "its trials: " + ids;
}

// Reads a trial to make sure it is one (InputError naming it otherwise).
void checkReadable(const fs::path& file) {
  const MarkerTrial trial = readTrial(file);
  if (trial.frameCount() == 0 || trial.markerCount() == 0) {
    throw InputError(ErrorKind::kInvalid, file.string(), "the trial has no marker data");
  }
}

int list(const Project& project) {
  for (const SessionTrial& trial : project.trials) {
    const TrialCheck check =
        checkTrial(trial.id, trial.file, fs::absolute(project.file).parent_path());
    std::cout << trial.id << '\t' << stateName(trialState(project, trial)) << '\t'
              << statusName(check.status) << '\t' << storedTrialPath(project.file, trial.file.path)
              << '\t' << trial.name << '\n';
  }
  return kExitOk;
}

}  // namespace

int runProject(const Arguments& arguments) {
  if (arguments.size() < 2) {
    printError(std::string("a subcommand and a project are needed (") + kProjectUsage + ")");
    return kExitBadInput;
  }
  const std::string& command = arguments[0];
  const std::string& file = arguments[1];
  std::string context = file;
  try {
    if (command == "list") {
      if (arguments.size() != 2) {
        printError(std::string("list takes only the project (") + kProjectUsage + ")");
        return kExitBadInput;
      }
      return list(loadProject(file));
    }
    if (command == "add-trial") {
      std::string trialFile, id, name;
      for (size_t i = 2; i < arguments.size(); ++i) {
        const std::string& a = arguments[i];
        if ((a == "--id" || a == "--name") && i + 1 < arguments.size()) {
          (a == "--id" ? id : name) = arguments[++i];
        } else if (!a.empty() && a[0] == '-') {
          printError("unknown option or missing value '" + a + "' (" + kProjectUsage + ")");
          return kExitBadInput;
        } else if (trialFile.empty()) {
          trialFile = a;
        } else {
          printError(std::string("add one trial at a time (") + kProjectUsage + ")");
          return kExitBadInput;
        }
      }
      if (trialFile.empty()) {
        printError(std::string("no trial given (") + kProjectUsage + ")");
        return kExitBadInput;
      }
      Project project = loadProject(file);
      context = trialFile;
      checkReadable(trialFile);
      const fs::path absolute = fs::absolute(trialFile).lexically_normal();
      for (const SessionTrial& trial : project.trials) {
        std::error_code error;
        if (fs::equivalent(trial.file.path, absolute, error)) {
          printError(trialFile + ": already in the project as \"" + trial.id + "\"");
          return kExitBadInput;
        }
      }
      if (id.empty()) {
        id = newSessionTrialId(project, absolute);
      } else if (!validId(id)) {
        printError("--id " + id +
                   ": an id is letters, digits, '-', '_' and '.' (not first), and not \"gym\"");
        return kExitBadInput;
      } else if (project.findTrial(id)) {
        printError(file + ": a trial with id \"" + id + "\" is already in the project");
        return kExitBadInput;
      }
      SessionTrial trial;
      trial.id = id;
      trial.name = name.empty() ? absolute.stem().string() : name;
      trial.file = referenceTrialFile(absolute);
      project.trials.push_back(trial);
      context = file;
      saveProject(project, file);
      std::cout << id << '\n';
      return kExitOk;
    }
    if (command == "remove-trial" || command == "relink-trial") {
      const size_t expected = command == "remove-trial" ? 3 : 4;
      if (arguments.size() != expected) {
        printError(command + ": wrong arguments (" + kProjectUsage + ")");
        return kExitBadInput;
      }
      Project project = loadProject(file);
      const std::string& id = arguments[2];
      SessionTrial* trial = project.findTrial(id);
      if (!trial && !(command == "relink-trial" && id == kGymTrialId)) {
        printError(file + ": no trial \"" + id + "\" in the project (" + knownIds(project) + ")");
        return kExitBadInput;
      }
      if (command == "remove-trial") {
        project.trials.erase(project.trials.begin() + (trial - project.trials.data()));
      } else {
        context = arguments[3];
        checkReadable(arguments[3]);
        relinkTrial(&project, id, fs::absolute(arguments[3]).lexically_normal());
        if (trial) trial->solve = TrialSolveState{};  // another file: not solved yet
        context = file;
      }
      saveProject(project, file);
      return kExitOk;
    }
    printError("unknown project subcommand '" + command + "' (" + kProjectUsage + ")");
    return kExitBadInput;
  } catch (const std::exception& error) {
    printError(errorMessage(error, context));
    return kExitBadInput;
  }
}

}  // namespace skelfit::cli
