#include "skelfit/app/document/TrialsEditing.h"

#include <QCoreApplication>
#include <algorithm>
#include <filesystem>
#include <system_error>

#include "skelfit/app/document/Document.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

namespace fs = std::filesystem;

QString tr(const char* text) { return QCoreApplication::translate("TrialsEditing", text); }

// The trial of `trials` whose file is `file` (the same file, however named), or null.
const SessionTrial* trialWithFile(const std::vector<SessionTrial>& trials, const fs::path& file) {
  for (const SessionTrial& trial : trials) {
    std::error_code error;
    if (trial.file.path == file || (fs::equivalent(trial.file.path, file, error) && !error)) {
      return &trial;
    }
  }
  return nullptr;
}

QString readProblem(const QString& file, const InputError& error) {
  return file + ": " + QString::fromStdString(error.problem());
}

}  // namespace

SessionTrialsEditCommand::SessionTrialsEditCommand(Document* document,
                                                   std::vector<SessionTrial> after,
                                                   const QString& text, QUndoCommand* parent)
    : DocumentValueCommand(document, document->sessionTrials(), std::move(after), text, parent) {}

void SessionTrialsEditCommand::apply(const std::vector<SessionTrial>& value) {
  std::vector<SessionTrial> trials = value;
  for (SessionTrial& trial : trials) {
    for (const SessionTrial& current : document_->sessionTrials()) {
      if (current.id == trial.id && current.file.sha256 == trial.file.sha256) {
        trial.solve = current.solve;
      }
    }
  }
  document_->setSessionTrials(std::move(trials));
}

std::unique_ptr<QUndoCommand> makeAddTrialsCommand(Document* document, const QStringList& files,
                                                   QString* why) {
  Project project;
  project.trials = document->sessionTrials();
  for (const QString& file : files) {
    const fs::path absolute = fs::absolute(file.toStdString()).lexically_normal();
    if (const SessionTrial* known = trialWithFile(project.trials, absolute)) {
      if (why) {
        *why =
            tr("%1: already in the project as \"%2\"").arg(file, QString::fromStdString(known->id));
      }
      return nullptr;
    }
    SessionTrial trial;
    try {
      trial.file = referenceTrialFile(absolute);
    } catch (const InputError& error) {
      if (why) *why = readProblem(file, error);
      return nullptr;
    }
    trial.id = newSessionTrialId(project, absolute);
    trial.name = absolute.stem().string();
    project.trials.push_back(std::move(trial));
  }
  if (files.isEmpty()) return nullptr;
  const QString text =
      files.size() == 1 ? tr("Add Trial %1").arg(QString::fromStdString(project.trials.back().id))
                        : tr("Add %1 Trials").arg(files.size());
  return std::make_unique<SessionTrialsEditCommand>(document, std::move(project.trials), text);
}

std::unique_ptr<QUndoCommand> makeRemoveTrialCommand(Document* document, const std::string& id) {
  std::vector<SessionTrial> trials = document->sessionTrials();
  const auto found = std::find_if(trials.begin(), trials.end(),
                                  [&id](const SessionTrial& trial) { return trial.id == id; });
  if (found == trials.end()) return nullptr;
  trials.erase(found);
  return std::make_unique<SessionTrialsEditCommand>(
      document, std::move(trials), tr("Remove Trial %1").arg(QString::fromStdString(id)));
}

std::unique_ptr<QUndoCommand> makeRelinkTrialCommand(Document* document, const std::string& id,
                                                     const QString& file, QString* why) {
  Project project;
  project.trials = document->sessionTrials();
  const fs::path absolute = fs::absolute(file.toStdString()).lexically_normal();
  const SessionTrial* other = trialWithFile(project.trials, absolute);
  if (other && other->id != id) {
    if (why) {
      *why =
          tr("%1: already in the project as \"%2\"").arg(file, QString::fromStdString(other->id));
    }
    return nullptr;
  }
  try {
    relinkTrial(&project, id, absolute);
  } catch (const InputError& error) {
    if (why)
      *why = readProblem(error.file().empty() ? file : QString::fromStdString(error.file()), error);
    return nullptr;
  }
  return std::make_unique<SessionTrialsEditCommand>(
      document, std::move(project.trials), tr("Relink Trial %1").arg(QString::fromStdString(id)));
}

}  // namespace skelfit::app
