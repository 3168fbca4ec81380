#include "skelfit/app/panels/TrialsPanel.h"

#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QItemSelectionModel>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QTableView>
#include <QUndoStack>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "skelfit/app/jobs/BackgroundRunner.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/TrialSolveRunner.h"
#include "skelfit/app/document/TrialsEditing.h"
#include "skelfit/app/models/TrialsModel.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

namespace fs = std::filesystem;

constexpr const char* kTrialFilter = "Marker trials (*.c3d *.C3D *.trc *.TRC);;All files (*)";

// Settings of a trial solve from the project's global-stage settings, as `skelfit solve` takes
// them.
TrialSolveSettings solveSettingsOf(const Document& document) {
  TrialSolveSettings settings;
  const Project project = document.projectForSaving();
  if (!project.solver.global.empty()) {
    settings.motion =
        globalSettingsFromProject(project.solver.global, document.projectPath().toStdString());
  }
  return settings;
}

fs::path projectDirectory(const Document& document) {
  if (document.projectPath().isEmpty()) return {};
  return QFileInfo(document.projectPath()).absolutePath().toStdString();
}

}  // namespace

TrialsPanel::TrialsPanel(QWidget* parent)
    : QWidget(parent), model_(new TrialsModel(this)), runner_(new TrialSolveRunner(this)) {
  view_ = new QTableView(this);
  view_->setObjectName("trialsView");
  view_->setModel(model_);
  view_->setSelectionBehavior(QAbstractItemView::SelectRows);
  view_->setSelectionMode(QAbstractItemView::ExtendedSelection);
  view_->verticalHeader()->hide();
  view_->horizontalHeader()->setStretchLastSection(true);

  auto button = [this](const QString& text, const QString& tip, const char* name) {
    auto* b = new QPushButton(text, this);
    b->setObjectName(name);
    b->setToolTip(tip);
    return b;
  };
  addButton_ = button(tr("Add…"), tr("Add trial files of the session"), "addTrialsButton");
  removeButton_ =
      button(tr("Remove"), tr("Remove the selected trial from the project"), "removeTrialButton");
  relinkButton_ =
      button(tr("Relink…"), tr("Point the selected trial at its moved file"), "relinkTrialButton");
  solveButton_ = button(tr("Solve"), tr("Solve the selected trials with the fitted skeleton"),
                        "solveTrialsButton");
  solveAllButton_ =
      button(tr("Solve All"), tr("Solve every trial with the fitted skeleton"), "solveAllButton");
  cancelButton_ = button(tr("Cancel"), tr("Stop solving"), "cancelTrialsButton");
  viewButton_ = button(tr("View"), tr("Show the selected solved trial in the 3D view and timeline"),
                       "viewTrialButton");
  exportButton_ = button(tr("Export…"),
                         tr("Write the solved trial's skeleton.bvh, joints.csv, report.json and "
                            "filled.c3d to a directory"),
                         "exportTrialButton");
  progress_ = new QProgressBar(this);
  progress_->setRange(0, 1000);
  progress_->setValue(0);
  progress_->setTextVisible(false);
  status_ = new QLabel(this);
  status_->setWordWrap(true);
  status_->setTextInteractionFlags(Qt::TextSelectableByMouse);

  auto* edit = new QHBoxLayout;
  edit->addWidget(addButton_);
  edit->addWidget(removeButton_);
  edit->addWidget(relinkButton_);
  edit->addStretch();
  auto* solving = new QHBoxLayout;
  solving->addWidget(solveButton_);
  solving->addWidget(solveAllButton_);
  solving->addWidget(cancelButton_);
  solving->addStretch();
  solving->addWidget(viewButton_);
  solving->addWidget(exportButton_);
  auto* layout = new QVBoxLayout(this);
  layout->addWidget(view_, 1);
  layout->addLayout(edit);
  layout->addLayout(solving);
  layout->addWidget(progress_);
  layout->addWidget(status_);

  connect(addButton_, &QPushButton::clicked, this, &TrialsPanel::chooseAndAdd);
  connect(removeButton_, &QPushButton::clicked, this, &TrialsPanel::removeSelected);
  connect(relinkButton_, &QPushButton::clicked, this, &TrialsPanel::chooseAndRelink);
  connect(solveButton_, &QPushButton::clicked, this, [this] { solve(selectedIds()); });
  connect(solveAllButton_, &QPushButton::clicked, this, [this] { solveAll(); });
  connect(cancelButton_, &QPushButton::clicked, this, &TrialsPanel::cancel);
  connect(viewButton_, &QPushButton::clicked, this, &TrialsPanel::toggleView);
  connect(exportButton_, &QPushButton::clicked, this, &TrialsPanel::chooseAndExport);
  connect(runner_, &TrialSolveRunner::progressChanged, this, &TrialsPanel::onProgress);
  connect(runner_, &TrialSolveRunner::finished, this, &TrialsPanel::onFinished);
  connect(runner_, &TrialSolveRunner::runningChanged, this, &TrialsPanel::updateActions);
  connect(view_->selectionModel(), &QItemSelectionModel::selectionChanged, this,
          &TrialsPanel::updateActions);
  connect(model_, &QAbstractItemModel::modelReset, this, &TrialsPanel::updateActions);
  connect(model_, &QAbstractItemModel::dataChanged, this, &TrialsPanel::updateActions);
  updateActions();
}

TrialsPanel::~TrialsPanel() = default;

void TrialsPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  model_->setDocument(document);
  if (document_) {
    connect(document_, &Document::trialChanged, this, &TrialsPanel::updateActions);
    connect(document_, &Document::resultsChanged, this, &TrialsPanel::updateActions);
    connect(document_, &Document::viewedTrialChanged, this, &TrialsPanel::updateActions);
  }
  updateActions();
}

QString TrialsPanel::statusText() const { return status_->text(); }

void TrialsPanel::report(const QString& message) {
  status_->setText(message);
  emit statusMessage(message);
}

// Editing ------------------------------------------------------------------------------------

bool TrialsPanel::addTrials(const QStringList& files, QString* why) {
  QString problem;
  std::unique_ptr<QUndoCommand> command =
      document_ ? makeAddTrialsCommand(document_, files, &problem) : nullptr;
  if (!command) {
    if (problem.isEmpty()) problem = tr("no trial file given");
    report(problem);
    if (why) *why = problem;
    return false;
  }
  document_->undoStack()->push(command.release());
  return true;
}

bool TrialsPanel::removeTrial(const std::string& id) {
  std::unique_ptr<QUndoCommand> command =
      document_ ? makeRemoveTrialCommand(document_, id) : nullptr;
  if (!command) return false;
  if (document_->viewedSessionTrial() == id) document_->viewGym();
  solved_.erase(id);
  document_->undoStack()->push(command.release());
  return true;
}

bool TrialsPanel::relinkTrial(const std::string& id, const QString& file, QString* why) {
  QString problem;
  std::unique_ptr<QUndoCommand> command =
      document_ ? makeRelinkTrialCommand(document_, id, file, &problem) : nullptr;
  if (!command) {
    if (problem.isEmpty()) problem = tr("no trial \"%1\"").arg(QString::fromStdString(id));
    report(problem);
    if (why) *why = problem;
    return false;
  }
  document_->undoStack()->push(command.release());
  return true;
}

void TrialsPanel::chooseAndAdd() {
  if (!interactive_ || !document_) return;
  const QStringList files = QFileDialog::getOpenFileNames(
      this, tr("Add Session Trials"), QFileInfo(document_->projectPath()).absolutePath(),
      tr(kTrialFilter));
  if (!files.isEmpty()) addTrials(files);
}

void TrialsPanel::removeSelected() {
  for (const std::string& id : selectedIds()) removeTrial(id);
}

void TrialsPanel::chooseAndRelink() {
  const std::string id = currentId();
  if (!interactive_ || id.empty()) return;
  const TrialCheck* check = model_->checkOf(model_->rowOf(id));
  const QString start =
      check && !check->candidates.empty()
          ? QString::fromStdString(check->candidates.front().string())
          : QFileInfo(QString::fromStdString(check ? check->path.string() : "")).absolutePath();
  const QString file = QFileDialog::getOpenFileName(
      this, tr("Relink Trial %1").arg(QString::fromStdString(id)), start, tr(kTrialFilter));
  if (!file.isEmpty()) relinkTrial(id, file);
}

std::vector<std::string> TrialsPanel::selectedIds() const {
  std::vector<std::string> ids;
  for (const QModelIndex& index : view_->selectionModel()->selectedRows()) {
    ids.push_back(model_->idOf(index.row()));
  }
  std::sort(ids.begin(), ids.end(), [this](const std::string& a, const std::string& b) {
    return model_->rowOf(a) < model_->rowOf(b);
  });
  return ids;
}

std::string TrialsPanel::currentId() const {
  const std::vector<std::string> ids = selectedIds();
  return ids.size() == 1 ? ids.front() : std::string();
}

// Solving ------------------------------------------------------------------------------------

bool TrialsPanel::solve(const std::vector<std::string>& ids, QString* why) {
  auto refuse = [&](const QString& problem) {
    report(problem);
    if (why) *why = problem;
    return false;
  };
  if (!document_) return refuse(tr("no document"));
  if (runner_->isRunning()) return refuse(tr("trials are being solved; wait or cancel"));
  const SkeletonTemplate* fitted = document_->fittedSkeleton();
  if (!fitted) {
    return refuse(
        tr("no fitted skeleton to solve the trials with: fit the gym first (Solver "
           "panel) or open a project with results"));
  }
  if (ids.empty()) return refuse(tr("no trial to solve: add trials or select some"));
  std::vector<SessionTrial> trials;
  for (const std::string& id : ids) {
    const int row = model_->rowOf(id);
    if (row < 0)
      return refuse(tr("no trial \"%1\" in the project").arg(QString::fromStdString(id)));
    trials.push_back(document_->sessionTrials()[row]);
  }
  TrialSolveSettings settings;
  try {
    settings = solveSettingsOf(*document_);
  } catch (const InputError& error) {
    return refuse(QString::fromStdString(error.what()));
  }
  const int count = static_cast<int>(trials.size());
  if (!runner_->start(std::move(trials), *fitted, settings, projectDirectory(*document_))) {
    return refuse(tr("the solve could not be started"));
  }
  progress_->setValue(0);
  report(tr("Solving %n trial(s)…", nullptr, count));
  return true;
}

bool TrialsPanel::solveAll(QString* why) {
  std::vector<std::string> ids;
  for (int row = 0; row < model_->rowCount(); ++row) ids.push_back(model_->idOf(row));
  return solve(ids, why);
}

void TrialsPanel::cancel() {
  if (runner_->isRunning()) runner_->cancel();
}

bool TrialsPanel::isRunning() const { return runner_->isRunning(); }

void TrialsPanel::waitForFinished() { runner_->waitForFinished(); }

void TrialsPanel::onProgress(const QString& stage, double fraction) {
  progress_->setValue(static_cast<int>(std::lround(fraction * 1000)));
  status_->setText(tr("Solving %1…").arg(stage));
}

void TrialsPanel::onFinished(const TrialSolveRun& run) {
  QStringList failures;
  QStringList judged;  // solved, but not good
  int solvedCount = 0;
  for (const TrialSolveOutcome& outcome : run.outcomes) {
    // Record the outcome only on the trial whose file was solved (it may have been relinked or
    // removed meanwhile).
    const SessionTrial* trial = nullptr;
    for (const SessionTrial& t : document_->sessionTrials()) {
      if (t.id == outcome.id) trial = &t;
    }
    const bool sameFile =
        trial && (!outcome.solved || (trial->file.path == outcome.solved->file &&
                                      trial->file.sha256 == outcome.solved->sha256));
    if (!sameFile) continue;
    if (outcome.state.status == SolveStatus::kSolved) {
      ++solvedCount;
      solved_[outcome.id] = outcome.solved;
      const TrialSolution& solution = outcome.solved->solution;
      const int frames = outcome.solved->trial->frameCount();
      const int flagged = static_cast<int>(solution.flaggedFrames().size());
      model_->setSolveFigures(outcome.id, solution.motion.rms, flagged, frames);
      const QualityAssessment quality = assessTrialSolve(
          solution.motion.rms, flagged, frames, document_->solverSettings().quality);
      if (quality.quality != Quality::kGood) {
        judged << tr("%1 %2 (%3)").arg(QString::fromStdString(trial->name), quality.word(),
                                        quality.reasons.join(QStringLiteral(", ")));
      }
      if (document_->viewedSessionTrial() == outcome.id) {
        document_->viewSessionTrial(outcome.id, outcome.solved->trial, outcome.solved->motion,
                                    QString::fromStdString(outcome.solved->file.string()));
      }
    } else {
      solved_.erase(outcome.id);
      failures << QString::fromStdString(outcome.state.message);
    }
    document_->setSessionTrialSolve(outcome.id, outcome.state);
  }
  progress_->setValue(run.cancelled ? 0 : 1000);
  QString message = tr("%n trial(s) solved", nullptr, solvedCount);
  if (!judged.isEmpty()) message += QStringLiteral(": ") + judged.join(QStringLiteral("; "));
  if (!failures.isEmpty())
    message += tr("; %n failed: ", nullptr, failures.size()) + failures.join("; ");
  if (run.cancelled) message += tr("; cancelled");
  report(message);
  updateActions();
  emit solveFinished(failures.isEmpty() && !run.cancelled, message);
}

std::shared_ptr<const SolvedTrial> TrialsPanel::solvedTrial(const std::string& id) const {
  const auto found = solved_.find(id);
  const SkeletonTemplate* fitted = document_ ? document_->fittedSkeleton() : nullptr;
  const int row = model_->rowOf(id);
  if (found == solved_.end() || !fitted || row < 0) return nullptr;
  const SessionTrial& trial = document_->sessionTrials()[row];
  const std::shared_ptr<const SolvedTrial>& solved = found->second;
  if (trial.file.path != solved->file || trial.file.sha256 != solved->sha256 ||
      skeletonSha256(*fitted) != skeletonSha256(solved->solution.motion.skeleton)) {
    return nullptr;
  }
  return solved;
}

// Viewing and exporting ----------------------------------------------------------------------

bool TrialsPanel::viewTrial(const std::string& id, QString* why) {
  const std::shared_ptr<const SolvedTrial> solved = solvedTrial(id);
  if (!solved) {
    const QString problem =
        tr("trial \"%1\" has no solution with the current skeleton in this session: solve it "
           "first")
            .arg(QString::fromStdString(id));
    report(problem);
    if (why) *why = problem;
    return false;
  }
  document_->viewSessionTrial(id, solved->trial, solved->motion,
                              QString::fromStdString(solved->file.string()));
  report(tr("Showing trial \"%1\"; View Gym shows the gym again")
             .arg(QString::fromStdString(solved->name)));
  return true;
}

void TrialsPanel::viewGym() {
  if (document_) document_->viewGym();
}

void TrialsPanel::toggleView() {
  if (!document_) return;
  if (!document_->viewedSessionTrial().empty() &&
      (currentId().empty() || currentId() == document_->viewedSessionTrial())) {
    viewGym();
  } else if (!currentId().empty()) {
    viewTrial(currentId());
  }
}

bool TrialsPanel::exportTrial(const std::string& id, const QString& directory, QString* why,
                              BvhUnits units) {
  auto refuse = [&](const QString& problem) {
    report(problem);
    if (why) *why = problem;
    return false;
  };
  const std::shared_ptr<const SolvedTrial> solved = solvedTrial(id);
  if (!solved) {
    return refuse(tr("trial \"%1\" has no solution with the current skeleton in this session: "
                     "solve it first")
                      .arg(QString::fromStdString(id)));
  }
  const fs::path target = directory.toStdString();
  std::error_code error;
  fs::create_directories(target, error);
  if (error || !fs::is_directory(target)) return refuse(tr("%1: cannot create it").arg(directory));
  try {
    writeTrialOutputs(target,
                      {solved->id, solved->name, solved->file, solved->sha256,
                       document_->projectPath().toStdString()},
                      *solved->trial, solved->solution, solved->settings,
                      document_->solverSettings().quality, units, solved->timings);
  } catch (const std::exception& failure) {
    return refuse(jobErrorMessage(failure, directory, tr("not enough memory to write it")));
  }
  report(tr("Trial \"%1\" exported to %2").arg(QString::fromStdString(id), directory));
  return true;
}

void TrialsPanel::chooseAndExport() {
  const std::string id = currentId();
  if (!interactive_ || id.empty()) return;
  const QString directory = QFileDialog::getExistingDirectory(
      this, tr("Export Trial %1 to a Directory").arg(QString::fromStdString(id)),
      QFileInfo(document_->projectPath()).absolutePath());
  if (!directory.isEmpty()) exportTrial(id, directory);
}

void TrialsPanel::updateActions() {
  const bool running = runner_->isRunning();
  const bool open = document_ != nullptr;
  const std::string id = currentId();
  const bool hasSelection = !selectedIds().empty();
  const bool fitted = open && document_->fittedSkeleton() != nullptr;
  addButton_->setEnabled(open && !running);
  removeButton_->setEnabled(hasSelection && !running);
  relinkButton_->setEnabled(!id.empty() && !running);
  solveButton_->setEnabled(fitted && hasSelection && !running);
  solveAllButton_->setEnabled(fitted && model_->rowCount() > 0 && !running);
  cancelButton_->setEnabled(running);
  const bool viewing = open && !document_->viewedSessionTrial().empty();
  const bool showsSelected = viewing && (id.empty() || id == document_->viewedSessionTrial());
  viewButton_->setText(showsSelected ? tr("View Gym") : tr("View"));
  viewButton_->setEnabled(showsSelected || (!id.empty() && solvedTrial(id) != nullptr));
  exportButton_->setEnabled(!id.empty() && solvedTrial(id) != nullptr);
}

}  // namespace skelfit::app
