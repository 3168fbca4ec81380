#include "skelfit/app/panels/SolverPanel.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QTabWidget>
#include <QTableWidget>
#include <QTime>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitRunner.h"

namespace skelfit::app {

namespace {

QTableWidget* makeTable(const QStringList& headers, QWidget* parent) {
  auto* table = new QTableWidget(0, headers.size(), parent);
  table->setHorizontalHeaderLabels(headers);
  table->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table->setSelectionBehavior(QAbstractItemView::SelectRows);
  table->verticalHeader()->setVisible(false);
  table->horizontalHeader()->setStretchLastSection(true);
  table->setSortingEnabled(false);
  return table;
}

// A table cell: the text, and the number itself under Qt::UserRole (NaN when unknown) so that
// tests and sorting see the value rather than its rounding.
QTableWidgetItem* numberItem(double value, int decimals) {
  auto* item = new QTableWidgetItem(std::isfinite(value) ? QString::number(value, 'f', decimals)
                                                         : QStringLiteral("\u2014"));
  item->setData(Qt::UserRole, value);
  item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
  return item;
}

QTableWidgetItem* textItem(const QString& text) { return new QTableWidgetItem(text); }

}  // namespace

SolverPanel::SolverPanel(QWidget* parent) : QWidget(parent), runner_(new FitRunner(this)) {
  auto* layout = new QVBoxLayout(this);
  auto* controls = new QHBoxLayout;
  stagesCombo_ = new QComboBox(this);
  stagesCombo_->setObjectName("stagesCombo");
  stagesCombo_->addItem(tr("Local and global"), static_cast<int>(FitStages::kLocalAndGlobal));
  stagesCombo_->addItem(tr("Local stage"), static_cast<int>(FitStages::kLocal));
  stagesCombo_->addItem(tr("Global stage (from the last local fit)"),
                        static_cast<int>(FitStages::kGlobal));
  stagesCombo_->setToolTip(tr("Which stages of the fit to run"));
  runButton_ = new QPushButton(tr("&Run"), this);
  runButton_->setObjectName("runButton");
  cancelButton_ = new QPushButton(tr("Cancel"), this);
  cancelButton_->setObjectName("cancelButton");
  controls->addWidget(stagesCombo_, 1);
  controls->addWidget(runButton_);
  controls->addWidget(cancelButton_);
  layout->addLayout(controls);

  progress_ = new QProgressBar(this);
  progress_->setRange(0, 1000);
  progress_->setValue(0);
  progress_->setFormat(tr("Idle"));
  progress_->setTextVisible(true);
  layout->addWidget(progress_);
  summary_ = new QLabel(tr("No fit yet."), this);
  summary_->setWordWrap(true);
  layout->addWidget(summary_);

  auto* tabs = new QTabWidget(this);
  bones_ = makeTable({tr("Bone"), tr("Length (mm)"), tr("SD (mm)")}, tabs);
  bones_->horizontalHeaderItem(kBoneDeviation)
      ->setToolTip(tr("Global stage: standard deviation of the fitted length. Local stage only: "
                      "standard deviation of the joint distance over the frames."));
  joints_ = makeTable({tr("Joint"), tr("Coverage (%)"), tr("Precision (mm)"), tr("Spread (mm)"),
                       tr("Arc (\u00b0)"), tr("Hinge"), tr("Warning")},
                      tabs);
  joints_->horizontalHeaderItem(kJointCoverage)
      ->setToolTip(tr("Global stage: share of the frames the fit posed. Local stage only: share "
                      "of the frames the joint's centre was estimated in."));
  joints_->horizontalHeaderItem(kJointPrecision)
      ->setToolTip(tr("Global stage: how precisely the whole fit places the joint's centre "
                      "relative to its parent segment's markers (RMS over the three axes, skin "
                      "artefact included); empty where the template's prior places it. Local "
                      "stage only: eq. 11 of its centre fits."));
  joints_->horizontalHeaderItem(kJointSpread)
      ->setToolTip(tr("The local stage's: RMS spread of the joint's per-frame centre estimates."));
  joints_->horizontalHeaderItem(kJointArc)
      ->setToolTip(tr("The local stage's: the widest arc of its centre fits."));
  markers_ = makeTable({tr("Marker"), tr("Segment"), tr("Residual RMS (mm)")}, tabs);
  log_ = new QPlainTextEdit(tabs);
  log_->setReadOnly(true);
  log_->setMaximumBlockCount(5000);
  tabs->addTab(bones_, tr("Bones"));
  tabs->addTab(joints_, tr("Joints"));
  tabs->addTab(markers_, tr("Residuals"));
  tabs->addTab(log_, tr("Log"));
  layout->addWidget(tabs, 1);

  connect(runButton_, &QPushButton::clicked, this, [this] { run(); });
  connect(cancelButton_, &QPushButton::clicked, this, &SolverPanel::cancel);
  connect(runner_, &FitRunner::progressChanged, this, &SolverPanel::onProgress);
  connect(runner_, &FitRunner::finished, this, &SolverPanel::onFinished);
  connect(runner_, &FitRunner::runningChanged, this, &SolverPanel::updateActions);
  connect(stagesCombo_, qOverload<int>(&QComboBox::currentIndexChanged), this,
          &SolverPanel::updateActions);
  updateActions();
}

SolverPanel::~SolverPanel() = default;

void SolverPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::fitSolutionChanged, this, &SolverPanel::updateResults);
    connect(document_, &Document::resultsChanged, this, &SolverPanel::updateResults);
    connect(document_, &Document::solverSettingsChanged, this, &SolverPanel::updateResults);
    connect(document_, &Document::trialChanged, this, &SolverPanel::updateActions);
    connect(document_, &Document::trialChanged, this, [this] {
      // Another gym: the log and the bar start afresh (a session trial shown in the gym's
      // place, and back, keep them).
      if (!document_->viewedSessionTrial().empty() || runner_->isRunning()) return;
      if (document_->gymTrialPath() == loggedGym_ && document_->hasTrial()) return;
      loggedGym_ = document_->gymTrialPath();
      log_->clear();
      doneText_.clear();
      updateResults();
    });
    connect(document_, &Document::assignmentChanged, this, &SolverPanel::updateActions);
    connect(document_, &QObject::destroyed, this, [this] { document_ = nullptr; });
  }
  updateResults();
}

void SolverPanel::setStages(FitStages stages) {
  stagesCombo_->setCurrentIndex(stagesCombo_->findData(static_cast<int>(stages)));
}

FitStages SolverPanel::stages() const {
  return static_cast<FitStages>(stagesCombo_->currentData().toInt());
}

bool SolverPanel::run(QString* why) {
  QString problem;
  if (runner_->isRunning()) {
    problem = tr("a fit is already running");
  } else if (!document_ || !document_->hasTrial()) {
    problem = tr("no trial is open");
  } else if (!document_->skeletonTemplate()) {
    problem = tr("no skeleton template is chosen");
  } else if (!document_->markerSet()) {
    problem = tr("no marker set is chosen");
  } else if (stages() == FitStages::kGlobal &&
             (!document_->fitSolution() || document_->fitSolution()->restored)) {
    problem = tr("the global stage starts from a local fit: run the local stage first");
  } else {
    // The fit command's checks, with its wording.
    std::string incompatible;
    const MarkerSet& markerSet = *document_->markerSet();
    if (!markerSet.isCompatible(*document_->skeletonTemplate(), &incompatible)) {
      problem = QString::fromStdString(markerSet.name() + ": " + incompatible);
    } else if (markerSet.match(document_->trial()->labels()).matchedCount() == 0) {
      problem = tr("%1: no marker label matches marker set '%2'")
                    .arg(document_->trialPath(), QString::fromStdString(markerSet.name()));
    }
  }
  if (!problem.isEmpty()) {
    log(tr("Cannot fit: %1.").arg(problem));
    if (why) *why = problem;
    return false;
  }
  // The document's settings, edited in the solver settings panel.
  const FitRequest request = fitRequestOf(*document_, stages());
  log(tr("Fitting %1 (%2) with template %3 and marker set %4…")
          .arg(document_->displayName(), stagesCombo_->currentText(),
               QString::fromStdString(document_->skeletonTemplate()->name()),
               QString::fromStdString(document_->markerSet()->name())));
  clock_.start();
  fittedTrial_ = document_->trial();
  showState(tr("Starting… %p%"), std::nullopt);
  progress_->setValue(0);
  return runner_->start(document_->trial(), *document_->skeletonTemplate(), *document_->markerSet(),
                        request, document_->fitSolution());
}

void SolverPanel::cancel() {
  if (!runner_->isRunning()) return;
  log(tr("Cancelling…"));
  progress_->setFormat(tr("Cancelling… %p%"));
  runner_->cancel();
}

bool SolverPanel::isRunning() const { return runner_->isRunning(); }

void SolverPanel::waitForFinished() { runner_->waitForFinished(); }

QString SolverPanel::logText() const { return log_->toPlainText(); }

void SolverPanel::onProgress(const QString& stage, double fraction) {
  progress_->setValue(static_cast<int>(std::lround(1000.0 * std::clamp(fraction, 0.0, 1.0))));
  progress_->setFormat(tr("%1… %p%").arg(stage));
}

void SolverPanel::onFinished(const FitOutcome& outcome) {
  const double seconds = clock_.isValid() ? clock_.elapsed() / 1000.0 : 0.0;
  if (outcome.cancelled || !outcome.solution) fittedTrial_.reset();
  if (outcome.cancelled) {
    doneText_.clear();
    progress_->setValue(0);
    showState(tr("Cancelled"), std::nullopt);
    log(tr("Cancelled after %1 s; the document is unchanged.").arg(seconds, 0, 'f', 1));
    emit fitFinished(false, tr("cancelled"));
    return;
  }
  if (!outcome.solution) {
    doneText_.clear();
    progress_->setValue(0);
    showState(tr("Failed"), std::nullopt);
    log(tr("The fit failed: %1").arg(outcome.error));
    emit fitFinished(false, outcome.error);
    return;
  }
  progress_->setValue(progress_->maximum());
  doneText_ = tr("Done in %1 s").arg(seconds, 0, 'f', 1);
  showState(doneText_, std::nullopt);
  const FitSolution& solution = *outcome.solution;
  for (const auto& [stage, stageSeconds] : solution.local.timings) {
    if (solution.stages != FitStages::kGlobal) {
      log(tr("  local %1: %2 s").arg(QString::fromStdString(stage)).arg(stageSeconds, 0, 'f', 2));
    }
  }
  if (solution.global) {
    for (const auto& [stage, stageSeconds] : solution.global->timings) {
      log(tr("  global %1: %2 s").arg(QString::fromStdString(stage)).arg(stageSeconds, 0, 'f', 2));
    }
  }
  for (const std::string& warning : solution.warnings()) {
    log(tr("Warning: %1").arg(QString::fromStdString(warning)));
  }
  log(tr("Fit done in %1 s.").arg(solution.seconds, 0, 'f', 2));
  QString problem;
  if (!document_ || document_->trial() != fittedTrial_) {
    problem = tr("another trial was opened while the fit ran");
  } else if (!solution.motion) {
    problem = tr("no skeleton could be fitted");
  }
  fittedTrial_.reset();
  if (!problem.isEmpty()) {
    log(tr("The fit is not applied: %1; the document is unchanged.").arg(problem));
    emit fitFinished(false, problem);
    return;
  }
  document_->setFitSolution(outcome.solution);
  if (quality_) {
    log(tr("Quality: %1 (%2).").arg(quality_->word(), quality_->headline));
    for (const QString& reason : quality_->reasons) log(tr("  %1").arg(reason));
    if (!quality_->advice.isEmpty()) log(quality_->advice);
  }
  emit fitFinished(true, QString());
}

void SolverPanel::updateActions() {
  const bool running = runner_->isRunning();
  const bool canRun = document_ && document_->hasTrial() && document_->skeletonTemplate() &&
                      document_->markerSet() &&
                      (stages() != FitStages::kGlobal ||
                       (document_->fitSolution() && !document_->fitSolution()->restored));
  runButton_->setEnabled(!running && canRun);
  cancelButton_->setEnabled(running);
  stagesCombo_->setEnabled(!running);
}

void SolverPanel::updateResults() {
  bones_->setRowCount(0);
  joints_->setRowCount(0);
  markers_->setRowCount(0);
  updateActions();
  // A fit run here; a reopened project's fit (restored) shows its saved results, as stored.
  std::shared_ptr<const FitSolution> solution = document_ ? document_->fitSolution() : nullptr;
  if (solution && solution->restored) solution.reset();
  // Without a fit run here, the results an opened project stores.
  const ProjectResults* stored =
      document_ && document_->results() ? &*document_->results() : nullptr;
  if (!solution && !stored) {
    summary_->setText(tr("No fit yet."));
    updateQuality();
    return;
  }
  const ProjectResults& results = solution ? solution->results : *stored;
  const SkeletonTemplate* skeleton =
      solution ? &solution->skeleton() : (results.skeleton ? &*results.skeleton : nullptr);

  // Bones, in template order (in name order without a skeleton).
  auto addBone = [this](const std::string& name, double length, double deviation) {
    const int row = bones_->rowCount();
    bones_->insertRow(row);
    bones_->setItem(row, kBoneName, textItem(QString::fromStdString(name)));
    bones_->setItem(row, kBoneLength, numberItem(length, 1));
    bones_->setItem(row, kBoneDeviation, numberItem(deviation, 2));
  };
  if (skeleton) {
    for (const Articulation& a : skeleton->articulations()) {
      if (a.parent < 0) continue;
      const std::string name = skeleton->articulation(a.parent).name + "-" + a.name;
      const auto found = results.bones.find(name);
      if (found == results.bones.end()) continue;
      double deviation = found->second.standardDeviation;
      if (solution && !solution->global) {
        for (const BoneEstimate& bone : solution->local.bones) {
          if (bone.name == name && bone.frames > 0) deviation = bone.deviation;
        }
      }
      addBone(name, found->second.length, deviation);
    }
  } else {
    for (const auto& [name, bone] : results.bones) {
      addBone(name, bone.length, bone.standardDeviation);
    }
  }

  // Joints, with the warnings about them (a fit's; a project does not store them).
  const std::vector<std::string> warnings =
      solution ? solution->warnings() : std::vector<std::string>();
  auto addJoint = [&](const std::string& name, const JointRecord& record) {
    QStringList jointWarnings;
    const std::string prefix = "joint " + name + ":";
    for (const std::string& warning : warnings) {
      if (warning.rfind(prefix, 0) == 0) {
        jointWarnings << QString::fromStdString(warning.substr(prefix.size() + 1));
      }
    }
    const int row = joints_->rowCount();
    joints_->insertRow(row);
    joints_->setItem(row, kJointName, textItem(QString::fromStdString(name)));
    joints_->setItem(row, kJointCoverage, numberItem(100.0 * record.coverage, 1));
    joints_->setItem(row, kJointPrecision, numberItem(record.precision, 2));
    joints_->setItem(row, kJointSpread, numberItem(record.rmsSpread, 2));
    joints_->setItem(row, kJointArc, numberItem(record.arcDegrees, 1));
    joints_->setItem(row, kJointHinge, textItem(record.hinge ? tr("yes") : QString()));
    joints_->setItem(row, kJointWarning, textItem(jointWarnings.join(QStringLiteral("; "))));
    if (!jointWarnings.isEmpty()) {
      for (int c = 0; c < kJointColumnCount; ++c) {
        joints_->item(row, c)->setForeground(QColor(200, 120, 0));
      }
    }
  };
  std::vector<std::string> jointNames;
  if (solution) {
    for (const JointEstimate& joint : solution->local.joints) jointNames.push_back(joint.name);
  } else if (skeleton) {
    for (const Articulation& a : skeleton->articulations()) jointNames.push_back(a.name);
  } else {
    for (const auto& [name, record] : results.joints) jointNames.push_back(name);
  }
  for (const std::string& name : jointNames) {
    const auto found = results.joints.find(name);
    if (found != results.joints.end()) addJoint(name, found->second);
  }

  // Markers with their residuals (the global stage's), in trial order.
  auto addMarker = [this, &results](const std::string& label, const QString& segment) {
    const auto found = results.markerRms.find(label);
    const double rms = found != results.markerRms.end() ? found->second : std::nan("");
    const int row = markers_->rowCount();
    markers_->insertRow(row);
    markers_->setItem(row, kMarkerLabel, textItem(QString::fromStdString(label)));
    markers_->setItem(row, kMarkerSegment, textItem(segment));
    markers_->setItem(row, kMarkerResidual, numberItem(rms, 2));
  };
  if (solution) {
    for (const MarkerReport& marker : solution->local.markers) {
      addMarker(marker.label, QString::fromStdString(marker.segment));
    }
  } else {
    for (const auto& [label, rms] : results.markerRms) {
      addMarker(label, document_->segmentNameOfMarker(document_->markerOfLabel(label)));
    }
  }
  for (QTableWidget* table : {bones_, joints_, markers_}) table->resizeColumnsToContents();

  QString text;
  const bool global = solution ? solution->global.has_value() : results.stage == "global";
  if (solution) {
    const int frames = static_cast<int>(solution->poses().size());
    const int posed = solution->motion ? solution->motion->posedFrames : 0;
    text = tr("%1 stage: %2 of %3 frames solved")
               .arg(global ? tr("Global") : tr("Local"))
               .arg(posed)
               .arg(frames);
  } else {
    text = tr("Saved results of the %1 stage").arg(global ? tr("global") : tr("local"));
  }
  if (std::isfinite(results.residualRms)) {
    text += tr(", marker residual %1 mm RMS").arg(results.residualRms, 0, 'f', 2);
  } else if (solution && solution->local.adjustment.done) {
    text += tr(", joint residual %1 mm RMS").arg(solution->local.adjustment.rmsResidual, 0, 'f', 2);
  }
  text += solution ? tr(", %n warning(s).", nullptr, static_cast<int>(warnings.size()))
                   : QStringLiteral(".");
  updateQuality();
  if (quality_) {
    text += QLatin1Char(' ') + tr("Quality: %1.").arg(quality_->word());
    if (!quality_->reasons.isEmpty()) text += QLatin1Char(' ') + quality_->reasons.front() + '.';
    if (!quality_->advice.isEmpty()) text += QLatin1Char('\n') + quality_->advice;
  }
  summary_->setText(text);
  summary_->setToolTip(quality_ ? quality_->toolTip() : QString());
}

void SolverPanel::updateQuality() {
  if (runner_->isRunning()) return;
  const ProjectResults* results =
      document_ && document_->results() ? &*document_->results() : nullptr;
  if (!results) {
    quality_.reset();
    doneText_.clear();
    progress_->setValue(0);
    showState(tr("Idle"), std::nullopt);
    return;
  }
  const std::optional<SkeletonTemplate>& nominal = document_->skeletonTemplate();
  quality_ = assessFit(*results, nominal ? &*nominal : nullptr,
                       document_->solverSettings().quality);
  progress_->setValue(progress_->maximum());
  const QString before = doneText_.isEmpty() ? tr("Saved fit") : doneText_;
  showState(tr("%1 \u2014 %2: %3").arg(before, quality_->word(), quality_->headline), quality_);
}

void SolverPanel::showState(const QString& text, const std::optional<QualityAssessment>& quality) {
  progress_->setFormat(text);
  progress_->setProperty("quality", quality ? quality->word() : QString());
  progress_->setToolTip(quality ? quality->toolTip() : QString());
  if (!quality) {
    progress_->setStyleSheet(QString());
    return;
  }
  progress_->setStyleSheet(QStringLiteral("QProgressBar { text-align: center; }"
                                          "QProgressBar::chunk { background-color: %1; }")
                               .arg(qualityColor(quality->quality).name()));
}

void SolverPanel::log(const QString& line) {
  log_->appendPlainText(QTime::currentTime().toString(QStringLiteral("HH:mm:ss  ")) + line);
}

}  // namespace skelfit::app
