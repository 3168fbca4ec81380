#include "skelfit/app/panels/MainWindow.h"

#include <QActionGroup>
#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QHeaderView>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QSignalBlocker>
#include <QStatusBar>
#include <QStyle>
#include <QAbstractItemView>
#include <QAbstractSpinBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QKeyEvent>
#include <QLineEdit>
#include <QPlainTextEdit>
#include <QResizeEvent>
#include <QSaveFile>
#include <QStyledItemDelegate>
#include <QTableWidget>
#include <QTextEdit>
#include <QTimer>
#include <QToolBar>
#include <QVBoxLayout>
#include <QUndoStack>
#include <algorithm>
#include <filesystem>
#include <functional>
#include <utility>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/panels/EnvelopeToolBar.h"
#include "skelfit/app/jobs/Exporter.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/jobs/JointPreview.h"
#include "skelfit/app/models/MarkerListModel.h"
#include "skelfit/app/panels/MarkerWeightsPanel.h"
#include "skelfit/app/panels/PartitionPanel.h"
#include "skelfit/app/panels/PlotsPanel.h"
#include "skelfit/app/document/RecentFiles.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/panels/SolverPanel.h"
#include "skelfit/app/panels/SolverSettingsPanel.h"
#include "skelfit/app/panels/TemplatePanel.h"
#include "skelfit/app/view/TimelineWidget.h"
#include "skelfit/app/document/TrialLoader.h"
#include "skelfit/app/panels/TrialsPanel.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/app/view/ViewSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Error.h"
#include "ui_MainWindow.h"

namespace skelfit::app {

namespace {

const char* const kGeometryKey = "mainWindow/geometry";
const char* const kStateKey = "mainWindow/state";
const char* const kLastDirectoryKey = "mainWindow/lastDirectory";

}  // namespace

MainWindow::MainWindow(QWidget* parent)
    : QMainWindow(parent),
      ui_(std::make_unique<Ui::MainWindow>()),
      document_(new Document(this)),
      loader_(new TrialLoader(this)),
      markerModel_(new MarkerListModel(this)) {
  ui_->setupUi(this);
  setAcceptDrops(true);
  ui_->sceneView->setDocument(document_);
  ui_->timeline->setDocument(document_);
  setUpMarkerList();
  setUpActions();
  setUpFitting();
  setUpTrials();
  setUpEditing();
  setUpAnalysis();

  connect(loader_, &TrialLoader::finished, this, &MainWindow::onLoadFinished);
  connect(loader_, &TrialLoader::busyChanged, this, [this](bool busy) {
    if (busy && interactive_) {
      QApplication::setOverrideCursor(Qt::BusyCursor);
    } else if (!busy && interactive_) {
      QApplication::restoreOverrideCursor();
    }
  });
  connect(document_, &Document::trialChanged, this, &MainWindow::updateTitle);
  connect(document_, &Document::trialChanged, this, &MainWindow::updateUpAxisActions);
  connect(document_, &Document::modifiedChanged, this, &MainWindow::updateTitle);
  connect(document_, &Document::projectChanged, this, &MainWindow::updateTitle);
  connect(document_, &Document::selectedMarkerChanged, this, &MainWindow::syncListSelection);

  finishMenus();
  ui_->markersDock->raise();
  if (auto* solverDock = findChild<QDockWidget*>(QStringLiteral("solverDock"))) solverDock->raise();
  qApp->installEventFilter(this);
  defaultState_ = saveState();
  resizeDocks({ui_->markersDock}, {defaultDockWidth(width())}, Qt::Horizontal);

  updateTitle();
  updateRecentMenu();
  updateUpAxisActions();
  statusBar()->showMessage(
      tr("Open a marker trial or a project (File > Open Trial or Project…) to start."));
}

MainWindow::~MainWindow() = default;

void MainWindow::restoreLayout() {
  QSettings settings;
  restoreGeometry(settings.value(kGeometryKey).toByteArray());
  restoreState(settings.value(kStateKey).toByteArray());
  fitDocksToWidth();
}

int MainWindow::defaultDockWidth(int windowWidth) {
  return std::clamp(windowWidth * 3 / 10, 260, 420);
}

void MainWindow::resetLayout() {
  restoreState(defaultState_);
  for (QDockWidget* dock : findChildren<QDockWidget*>()) {
    dock->setFloating(false);
    dock->show();
  }
  for (QToolBar* bar : findChildren<QToolBar*>()) bar->show();
  ui_->markersDock->raise();
  if (auto* solver = findChild<QDockWidget*>(QStringLiteral("solverDock"))) solver->raise();
  resizeDocks({ui_->markersDock}, {defaultDockWidth(width())}, Qt::Horizontal);
}

void MainWindow::fitDocksToWidth() {
  QDockWidget* dock = ui_->markersDock;
  if (!dock->isVisible() || dock->isFloating()) return;
  const int limit = width() * 45 / 100;
  if (dock->width() > limit) {
    resizeDocks({dock}, {std::min(limit, defaultDockWidth(width()))}, Qt::Horizontal);
  }
}

void MainWindow::resizeEvent(QResizeEvent* event) {
  QMainWindow::resizeEvent(event);
  fitDocksToWidth();
}

bool MainWindow::eventFilter(QObject* watched, QEvent* event) {
  if (event->type() == QEvent::ShortcutOverride && watched->isWidgetType()) {
    auto* widget = static_cast<QWidget*>(watched);
    const auto* key = static_cast<QKeyEvent*>(event);
    const Qt::KeyboardModifiers modifiers =
        key->modifiers() & ~(Qt::ShiftModifier | Qt::KeypadModifier);
    // A key without Ctrl, Alt or Meta that types something (or Space) belongs to the editor.
    const bool typing = modifiers == Qt::NoModifier &&
                        (!key->text().isEmpty() && key->text().at(0).isPrint());
    if (typing && widget->window() == this) {
      for (QWidget* w = widget; w && w != this; w = w->parentWidget()) {
        if (qobject_cast<QLineEdit*>(w) || qobject_cast<QAbstractSpinBox*>(w) ||
            qobject_cast<QComboBox*>(w) || qobject_cast<QTextEdit*>(w) ||
            qobject_cast<QPlainTextEdit*>(w)) {
          event->accept();
          return true;
        }
        // An item view's editor (a line edit or combo box inside the view) is caught above.
        if (qobject_cast<QAbstractItemView*>(w)) break;
      }
    }
  }
  return QMainWindow::eventFilter(watched, event);
}

void MainWindow::finishMenus() {
  // View: the docks, then the toolbars in a submenu (the Envelope toolbar and the envelope's
  // visibility are different things), then Reset Layout.
  QMenu* view = ui_->menuView;
  QMenu* toolbars = new QMenu(tr("&Toolbars"), view);
  toolbars->setObjectName(QStringLiteral("menuToolbars"));
  for (QToolBar* bar : findChildren<QToolBar*>()) {
    view->removeAction(bar->toggleViewAction());
    QAction* toggle = bar->toggleViewAction();
    toggle->setText(bar->windowTitle());
    toolbars->addAction(toggle);
  }
  view->addSeparator();
  view->addMenu(toolbars);
  QAction* reset = view->addAction(tr("&Reset Layout"));
  reset->setObjectName(QStringLiteral("actionResetLayout"));
  reset->setStatusTip(tr("Put every panel and toolbar back where it starts"));
  connect(reset, &QAction::triggered, this, &MainWindow::resetLayout);

  // File: the marker set as the document uses it, out and in.
  auto* importSet = new QAction(tr("&Import Marker Set\u2026"), this);
  importSet->setObjectName(QStringLiteral("actionImportMarkerSet"));
  importSet->setStatusTip(
      tr("See the trial through a marker set file (.json) or a Vicon subject (.vsk, .vst)"));
  auto* exportSet = new QAction(tr("Export &Marker Set\u2026"), this);
  exportSet->setObjectName(QStringLiteral("actionExportMarkerSet"));
  exportSet->setStatusTip(
      tr("Write the marker set with the segments, weights and flags set by hand (.json)"));
  ui_->menuFile->insertAction(ui_->menuRecent->menuAction(), importSet);
  ui_->menuFile->insertAction(ui_->menuRecent->menuAction(), exportSet);
  ui_->menuFile->insertSeparator(ui_->menuRecent->menuAction());
  connect(importSet, &QAction::triggered, this, [this] {
    QSettings settings;
    const QString path = QFileDialog::getOpenFileName(
        this, tr("Import Marker Set"), settings.value(kLastDirectoryKey).toString(),
        tr("Marker sets (*.json *.vsk *.vst);;All files (*)"));
    if (path.isEmpty()) return;
    QString why;
    if (!applyMarkerSetFile(path, &why) && interactive_) {
      QMessageBox::warning(this, tr("Cannot Use Marker Set"), why);
    }
  });
  connect(exportSet, &QAction::triggered, this, [this] {
    if (!document_->markerSet()) return;
    const QString directory = document_->projectPath().isEmpty()
                                  ? QFileInfo(document_->gymTrialPath()).absolutePath()
                                  : QFileInfo(document_->projectPath()).absolutePath();
    const QString path = QFileDialog::getSaveFileName(
        this, tr("Export Marker Set"),
        QDir(directory).filePath(QString::fromStdString(document_->markerSet()->name()) +
                                 ".json"),
        tr("Marker sets (*.json)"));
    if (path.isEmpty()) return;
    QString why;
    if (!exportMarkerSet(path, &why) && interactive_) {
      QMessageBox::warning(this, tr("Cannot Export Marker Set"), why);
    }
  });
  auto updateMarkerSetActions = [this, importSet, exportSet] {
    importSet->setEnabled(document_->hasTrial());
    exportSet->setEnabled(document_->hasTrial() && document_->markerSet().has_value());
  };
  connect(document_, &Document::trialChanged, this, updateMarkerSetActions);
  connect(document_, &Document::assignmentChanged, this, updateMarkerSetActions);
  updateMarkerSetActions();

  // View: labels with or without their subject prefix, in every list.
  QAction* hidePrefixes = view->addAction(tr("Hide Subject &Prefixes"));
  hidePrefixes->setObjectName(QStringLiteral("actionHideSubjectPrefixes"));
  hidePrefixes->setCheckable(true);
  hidePrefixes->setChecked(LabelDisplay::instance()->hidesSubjectPrefixes());
  hidePrefixes->setStatusTip(tr("Show \"LFHD\" for \"Bastia:LFHD\" in the lists"));
  connect(hidePrefixes, &QAction::toggled, LabelDisplay::instance(),
          &LabelDisplay::setHidesSubjectPrefixes);

  // Playback: the selected marker's gaps, one after another.
  ui_->menuPlayback->addSeparator();
  auto* nextGap = ui_->menuPlayback->addAction(tr("&Next Gap"));
  nextGap->setObjectName(QStringLiteral("actionNextGap"));
  nextGap->setShortcut(QKeySequence(QStringLiteral("Ctrl+Right")));
  nextGap->setStatusTip(tr("Go to the start of the selected marker's next gap"));
  auto* previousGap = ui_->menuPlayback->addAction(tr("Pre&vious Gap"));
  previousGap->setObjectName(QStringLiteral("actionPreviousGap"));
  previousGap->setShortcut(QKeySequence(QStringLiteral("Ctrl+Left")));
  previousGap->setStatusTip(tr("Go to the start of the selected marker's previous gap"));
  auto reportGap = [this](bool moved, const QString& direction) {
    const int marker = document_->selectedMarker();
    if (marker < 0) {
      statusBar()->showMessage(tr("Select a marker to go to its gaps"));
    } else if (!moved) {
      statusBar()->showMessage(
          tr("%1 has no gap %2 frame %3")
              .arg(LabelDisplay::instance()->label(document_->trial()->labels()[marker]),
                   direction)
              .arg(document_->currentFrame()));
    } else {
      statusBar()->showMessage(
          tr("%1 missing from frame %2")
              .arg(LabelDisplay::instance()->label(document_->trial()->labels()[marker]))
              .arg(document_->currentFrame()));
    }
  };
  connect(nextGap, &QAction::triggered, this,
          [this, reportGap] { reportGap(ui_->timeline->goToNextGap(), tr("after")); });
  connect(previousGap, &QAction::triggered, this,
          [this, reportGap] { reportGap(ui_->timeline->goToPreviousGap(), tr("before")); });

  // File: Quit last.
  ui_->menuFile->removeAction(ui_->actionQuit);
  ui_->menuFile->addSeparator();
  ui_->menuFile->addAction(ui_->actionQuit);

  // Help: the keyboard shortcuts, first.
  auto* shortcuts = new QAction(tr("&Keyboard Shortcuts"), this);
  shortcuts->setObjectName(QStringLiteral("actionKeyboardShortcuts"));
  shortcuts->setShortcuts(QKeySequence::HelpContents);
  connect(shortcuts, &QAction::triggered, this, &MainWindow::showKeyboardShortcuts);
  ui_->menuHelp->insertAction(ui_->menuHelp->actions().value(0), shortcuts);
  ui_->menuHelp->insertSeparator(ui_->actionAbout);
}

QStringList MainWindow::keyboardShortcuts() const {
  QStringList lines;
  std::function<void(const QMenu*)> walk = [&](const QMenu* menu) {
    for (QAction* action : menu->actions()) {
      if (action->menu()) {
        walk(action->menu());
        continue;
      }
      if (action->shortcuts().isEmpty()) continue;
      QStringList keys;
      for (const QKeySequence& key : action->shortcuts()) {
        keys << key.toString(QKeySequence::NativeText);
      }
      QString text = action->text();
      text.remove(QLatin1Char('&'));
      lines << keys.join(QStringLiteral(", ")) + QLatin1Char('\t') + text;
    }
  };
  for (QAction* action : menuBar()->actions()) {
    if (action->menu()) walk(action->menu());
  }
  lines.removeDuplicates();
  return lines;
}

void MainWindow::showKeyboardShortcuts() {
  QDialog dialog(this);
  dialog.setWindowTitle(tr("Keyboard Shortcuts"));
  auto* layout = new QVBoxLayout(&dialog);
  const QStringList lines = keyboardShortcuts();
  auto* table = new QTableWidget(lines.size(), 2, &dialog);
  table->setHorizontalHeaderLabels({tr("Keys"), tr("Action")});
  table->verticalHeader()->hide();
  table->setEditTriggers(QAbstractItemView::NoEditTriggers);
  for (int row = 0; row < lines.size(); ++row) {
    const QStringList parts = lines[row].split(QLatin1Char('\t'));
    table->setItem(row, 0, new QTableWidgetItem(parts.value(0)));
    table->setItem(row, 1, new QTableWidgetItem(parts.value(1)));
  }
  table->resizeColumnsToContents();
  table->horizontalHeader()->setStretchLastSection(true);
  layout->addWidget(new QLabel(tr("Single keys do not act while typing in a field or a list's "
                                  "editor."),
                               &dialog));
  layout->addWidget(table);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Close, &dialog);
  connect(buttons, &QDialogButtonBox::rejected, &dialog, &QDialog::reject);
  layout->addWidget(buttons);
  dialog.resize(520, 480);
  dialog.exec();
}

SceneView* MainWindow::sceneView() const { return ui_->sceneView; }
TimelineWidget* MainWindow::timeline() const { return ui_->timeline; }

void MainWindow::setUpActions() {
  ui_->actionOpen->setIcon(style()->standardIcon(QStyle::SP_DialogOpenButton));
  ui_->actionQuit->setMenuRole(QAction::QuitRole);
  ui_->actionAbout->setMenuRole(QAction::AboutRole);
  ui_->actionPlay->setIcon(style()->standardIcon(QStyle::SP_MediaPlay));

  connect(ui_->actionOpen, &QAction::triggered, this, &MainWindow::chooseAndOpenFile);
  connect(ui_->actionQuit, &QAction::triggered, this, &QWidget::close);
  connect(ui_->actionClearRecent, &QAction::triggered, this, [this] {
    RecentFiles::clear();
    updateRecentMenu();
  });
  connect(ui_->menuRecent, &QMenu::aboutToShow, this, &MainWindow::updateRecentMenu);
  connect(ui_->menuMarkerSet, &QMenu::aboutToShow, this, &MainWindow::updateMarkerSetMenu);

  SceneView* view = ui_->sceneView;
  connect(ui_->actionViewPerspective, &QAction::triggered, this,
          [view] { view->applyCameraPreset(viz::CameraPreset::kPerspective); });
  connect(ui_->actionViewFront, &QAction::triggered, this,
          [view] { view->applyCameraPreset(viz::CameraPreset::kFront); });
  connect(ui_->actionViewSide, &QAction::triggered, this,
          [view] { view->applyCameraPreset(viz::CameraPreset::kSide); });
  connect(ui_->actionViewTop, &QAction::triggered, this,
          [view] { view->applyCameraPreset(viz::CameraPreset::kTop); });
  connect(ui_->actionFitAll, &QAction::triggered, view, &SceneView::fitAll);
  connect(ui_->actionShowLabels, &QAction::toggled, view, &SceneView::setLabelsVisible);
  connect(ui_->actionShowTrajectory, &QAction::toggled, view, &SceneView::setTrajectoryVisible);
  connect(ui_->actionShowGrid, &QAction::toggled, view, &SceneView::setGridVisible);
  view->setLabelsVisible(ui_->actionShowLabels->isChecked());
  view->setTrajectoryVisible(ui_->actionShowTrajectory->isChecked());

  auto* upGroup = new QActionGroup(this);
  upGroup->addAction(ui_->actionUpY);
  upGroup->addAction(ui_->actionUpZ);
  upGroup->setExclusive(true);
  connect(ui_->actionUpY, &QAction::triggered, this, [view] { view->setUpAxis(viz::UpAxis::kY); });
  connect(ui_->actionUpZ, &QAction::triggered, this, [view] { view->setUpAxis(viz::UpAxis::kZ); });

  ui_->menuView->addAction(ui_->markersDock->toggleViewAction());
  ui_->menuView->addAction(ui_->timelineDock->toggleViewAction());
  ui_->menuView->addAction(ui_->mainToolBar->toggleViewAction());

  TimelineWidget* timeline = ui_->timeline;
  connect(ui_->actionPlay, &QAction::triggered, timeline, [timeline](bool checked) {
    if (checked) {
      timeline->play();
    } else {
      timeline->pause();
    }
  });
  connect(timeline, &TimelineWidget::playingChanged, this, [this](bool playing) {
    ui_->actionPlay->setChecked(playing);
    ui_->actionPlay->setIcon(
        style()->standardIcon(playing ? QStyle::SP_MediaPause : QStyle::SP_MediaPlay));
  });
  connect(ui_->actionFirstFrame, &QAction::triggered, timeline, &TimelineWidget::goToFirst);
  connect(ui_->actionPreviousFrame, &QAction::triggered, timeline, &TimelineWidget::stepBackward);
  connect(ui_->actionNextFrame, &QAction::triggered, timeline, &TimelineWidget::stepForward);
  connect(ui_->actionLastFrame, &QAction::triggered, timeline, &TimelineWidget::goToLast);

  connect(ui_->actionAbout, &QAction::triggered, this, &MainWindow::showAbout);
  connect(ui_->actionAboutQt, &QAction::triggered, qApp, &QApplication::aboutQt);
}

void MainWindow::setInteractive(bool interactive) {
  interactive_ = interactive;
  exporter_->setInteractive(interactive);
  trialsPanel_->setInteractive(interactive);
}

// Fitting ------------------------------------------------------------------------------------

void MainWindow::setUpFitting() {
  solverPanel_ = new SolverPanel(this);
  solverPanel_->setDocument(document_);
  auto* solverDock = new QDockWidget(tr("Solver"), this);
  solverDock->setObjectName("solverDock");
  solverDock->setWidget(solverPanel_);
  // Below the marker list, in the same column: the fitting panels are tabbed here, the editing
  // ones with the marker list, so that neither tab bar cuts its names and the 3D view keeps the
  // window's width.
  addDockWidget(dockWidgetArea(ui_->markersDock), solverDock);
  splitDockWidget(ui_->markersDock, solverDock, Qt::Vertical);

  plotsPanel_ = new PlotsPanel(this);
  plotsPanel_->setDocument(document_);
  auto* plotsDock = new QDockWidget(tr("Plots"), this);
  plotsDock->setObjectName("plotsDock");
  plotsDock->setWidget(plotsPanel_);
  addDockWidget(dockWidgetArea(ui_->markersDock), plotsDock);
  tabifyDockWidget(solverDock, plotsDock);
  ui_->markersDock->raise();
  solverDock->raise();

  exporter_ = new Exporter(document_, this);
  exporter_->setInteractive(interactive_);
  ui_->menuFile->insertMenu(ui_->actionQuit, exporter_->menu());
  ui_->menuFile->insertSeparator(ui_->actionQuit);

  envelopeToolBar_ = new EnvelopeToolBar(document_, ui_->sceneView, this);
  addToolBar(Qt::TopToolBarArea, envelopeToolBar_);

  ui_->menuView->addSeparator();
  QAction* showCentres = ui_->menuView->addAction(tr("Fitted &Centres of Rotation"));
  showCentres->setObjectName("actionShowCentres");
  showCentres->setCheckable(true);
  showCentres->setChecked(true);
  showCentres->setStatusTip(tr("Show the local stage's joint centres in the current frame"));
  connect(showCentres, &QAction::toggled, ui_->sceneView, &SceneView::setCentresVisible);
  ui_->menuView->addAction(envelopeToolBar_->showAction());
  ui_->menuView->addAction(solverDock->toggleViewAction());
  ui_->menuView->addAction(plotsDock->toggleViewAction());
  ui_->menuView->addAction(envelopeToolBar_->toggleViewAction());

  auto showStatus = [this](const QString& message) { statusBar()->showMessage(message); };
  connect(exporter_, &Exporter::statusMessage, this, showStatus);
  connect(envelopeToolBar_, &EnvelopeToolBar::statusMessage, this, showStatus);
  connect(solverPanel_, &SolverPanel::fitFinished, this, [this](bool ok, const QString& message) {
    if (!ok) {
      statusBar()->showMessage(tr("Fit not applied: %1").arg(message));
    } else if (const auto& quality = solverPanel_->quality()) {
      statusBar()->showMessage(tr("Fit done: %1, %2%3")
                                   .arg(quality->word(), quality->headline,
                                        quality->reasons.isEmpty()
                                            ? QString()
                                            : QStringLiteral("; ") + quality->reasons.front()));
    } else {
      statusBar()->showMessage(tr("Fit done"));
    }
  });
}

// Session trials -----------------------------------------------------------------------------

void MainWindow::setUpTrials() {
  trialsPanel_ = new TrialsPanel(this);
  trialsPanel_->setDocument(document_);
  trialsPanel_->setInteractive(interactive_);
  auto* trialsDock = new QDockWidget(tr("Trials"), this);
  trialsDock->setObjectName("trialsDock");
  trialsDock->setWidget(trialsPanel_);
  // Tabbed with the solver, so the 3D view keeps the window's width.
  QDockWidget* solverDock = findChild<QDockWidget*>("solverDock");
  addDockWidget(dockWidgetArea(solverDock), trialsDock);
  tabifyDockWidget(solverDock, trialsDock);
  ui_->markersDock->raise();
  ui_->menuView->addAction(trialsDock->toggleViewAction());
  connect(trialsPanel_, &TrialsPanel::statusMessage, this,
          [this](const QString& message) { statusBar()->showMessage(message); });
  // A fit runs on the gym: not while a session trial is shown in its place.
  connect(document_, &Document::viewedTrialChanged, this, [this] {
    solverPanel_->setEnabled(document_->viewedSessionTrial().empty());
    updateTitle();
  });
}

namespace {

// The Markers list's segment editor: a combo box of the template's segments (and "unassigned");
// the choice goes to every selected marker at once.
class SegmentDelegate : public QStyledItemDelegate {
 public:
  SegmentDelegate(MarkerListModel* model, QTreeView* view)
      : QStyledItemDelegate(view), model_(model), view_(view) {}

  QWidget* createEditor(QWidget* parent, const QStyleOptionViewItem& option,
                        const QModelIndex& index) const override {
    if (index.column() != MarkerListModel::kSegmentColumn) {
      return QStyledItemDelegate::createEditor(parent, option, index);
    }
    auto* combo = new QComboBox(parent);
    combo->setObjectName(QStringLiteral("segmentEditor"));
    combo->addItem(MarkerListModel::tr("unassigned"), QString());
    for (const QString& segment : model_->segmentChoices()) combo->addItem(segment, segment);
    return combo;
  }
  void setEditorData(QWidget* editor, const QModelIndex& index) const override {
    auto* combo = qobject_cast<QComboBox*>(editor);
    if (!combo) return QStyledItemDelegate::setEditorData(editor, index);
    combo->setCurrentIndex(std::max(0, combo->findData(index.data(Qt::EditRole).toString())));
  }
  void setModelData(QWidget* editor, QAbstractItemModel* model,
                    const QModelIndex& index) const override {
    auto* combo = qobject_cast<QComboBox*>(editor);
    if (!combo) return QStyledItemDelegate::setModelData(editor, model, index);
    std::vector<int> markers;
    for (const QModelIndex& row : view_->selectionModel()->selectedRows()) {
      markers.push_back(row.row());
    }
    if (std::find(markers.begin(), markers.end(), index.row()) == markers.end()) {
      markers.assign(1, index.row());
    }
    std::sort(markers.begin(), markers.end());
    model_->assignSegment(markers, combo->currentData().toString());
  }

 private:
  MarkerListModel* model_;
  QTreeView* view_;
};

}  // namespace

void MainWindow::setUpMarkerList() {
  markerModel_->setDocument(document_);
  QTreeView* list = ui_->markerView;
  list->setModel(markerModel_);
  // The segment, weight and noisy flag are edited in place; several markers can be selected
  // and put on a segment at once.
  list->setSelectionMode(QAbstractItemView::ExtendedSelection);
  list->setEditTriggers(QAbstractItemView::DoubleClicked | QAbstractItemView::SelectedClicked |
                        QAbstractItemView::EditKeyPressed);
  list->setItemDelegate(new SegmentDelegate(markerModel_, list));
  connect(markerModel_, &MarkerListModel::message, this, [this](const QString& text) {
    statusBar()->showMessage(text + QStringLiteral("; ") + assignmentSummary());
  });
  list->header()->setStretchLastSection(false);
  list->header()->setSectionResizeMode(MarkerListModel::kLabelColumn, QHeaderView::Stretch);
  list->header()->setSectionResizeMode(MarkerListModel::kSegmentColumn,
                                       QHeaderView::ResizeToContents);
  list->header()->setSectionResizeMode(MarkerListModel::kSeenColumn, QHeaderView::ResizeToContents);
  list->header()->setSectionResizeMode(MarkerListModel::kWeightColumn,
                                       QHeaderView::ResizeToContents);
  list->header()->setSectionResizeMode(MarkerListModel::kNoisyColumn,
                                       QHeaderView::ResizeToContents);
  connect(list->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          [this](const QModelIndex& current) {
            document_->setSelectedMarker(current.isValid() ? current.row() : -1);
          });
}

void MainWindow::syncListSelection(int marker) {
  QTreeView* list = ui_->markerView;
  const QModelIndex current = list->selectionModel()->currentIndex();
  if (current.isValid() && current.row() == marker) return;
  showCurrentRow(list, markerModel_->index(marker, 0));
}

void MainWindow::chooseAndOpenFile() {
  QSettings settings;
  const QString path = QFileDialog::getOpenFileName(
      this, tr("Open Trial or Project"), settings.value(kLastDirectoryKey).toString(),
      tr("Trials and projects (*.c3d *.C3D *.trc *.TRC *.skelfit);;"
         "Marker trials (*.c3d *.C3D *.trc *.TRC);;SkelFit projects (*.skelfit);;"
         "C3D files (*.c3d *.C3D);;TRC files (*.trc *.TRC);;All files (*)"));
  if (path.isEmpty()) return;
  settings.setValue(kLastDirectoryKey, QFileInfo(path).absolutePath());
  openFile(path);
}

void MainWindow::openFile(const QString& path) {
  // The open document's unsaved changes are saved or given up first (asked when interactive).
  if (!maybeSave()) return;
  statusBar()->showMessage(tr("Reading %1…").arg(QFileInfo(path).fileName()));
  loader_->load(path);
}

bool MainWindow::isLoading() const { return loader_->isBusy(); }

void MainWindow::waitForLoad() { loader_->waitForFinished(); }

void MainWindow::onLoadFinished(const LoadedTrial& result) {
  const bool project = !result.projectPath.isEmpty();
  const QString opened = project ? result.projectPath : result.path;
  if (!result.ok()) {
    const QString message =
        result.error.isEmpty() ? opened + ": " + tr("no trial was read") : result.error;
    if (!QFileInfo::exists(opened)) RecentFiles::remove(opened);
    if (project && offerToLocateTrial(result)) return;
    statusBar()->showMessage(tr("Could not open %1").arg(QFileInfo(opened).fileName()));
    if (interactive_) {
      QMessageBox box(
          QMessageBox::Warning, project ? tr("Cannot Open Project") : tr("Cannot Open Trial"),
          project ? tr("The project could not be opened.") : tr("The trial could not be opened."),
          QMessageBox::Ok, this);
      box.setInformativeText(message);
      box.exec();
    }
    emit loadFinished(false, message);
    return;
  }

  document_->setSkeletonTemplate(result.skeletonTemplate);
  document_->setMarkerSet(result.markerSet);
  document_->setProjectPath(result.projectPath);
  document_->setTrial(result.trial, result.path);
  document_->setSkeletonMotion(result.skeletonMotion);
  const QString recordProblem = applyProjectRecord(result);
  document_->setResults(result.results);
  // The saved fit, live again: exports, plots and the envelope work as after a fit.
  if (result.fit) document_->restoreFitSolution(result.fit);
  if (recordsRecentFiles_) {
    RecentFiles::add(opened);
    updateRecentMenu();
  }

  const MarkerTrial& trial = *result.trial;
  QString message = result.warning.isEmpty() ? QString() : tr("Warning: %1. ").arg(result.warning);
  if (!recordProblem.isEmpty()) message += tr("Warning: %1. ").arg(recordProblem);
  message += tr("Opened %1: %2 markers, %3 frames at %4 Hz")
                 .arg(project ? QFileInfo(opened).fileName() + QStringLiteral(" (") +
                                    QFileInfo(result.path).fileName() + QStringLiteral(")")
                              : document_->displayName())
                 .arg(trial.markerCount())
                 .arg(trial.frameCount())
                 .arg(trial.rate());
  if (result.markerSet) {
    message += QStringLiteral("; ") + assignmentSummary();
  } else {
    message += tr("; no bundled marker set matches its labels");
  }
  if (!result.subjectFile.isEmpty()) {
    message += tr("; its subject's Vicon calibration %1 is beside it: File > Import Marker Set "
                  "to fit with its markers")
                   .arg(QFileInfo(result.subjectFile).fileName());
  }
  if (result.skeletonMotion) {
    message += tr("; fitted skeleton posed in %1 of %2 frames")
                   .arg(result.skeletonMotion->posedFrames)
                   .arg(trial.frameCount());
  } else if (project) {
    message += tr("; the project has no fitted skeleton yet");
  }
  if (!result.relinkedTrial.isEmpty()) {
    message += tr("; its gym trial was relinked to %1 (save the project to keep it)")
                   .arg(result.relinkedTrial);
  }
  statusBar()->showMessage(message);
  offerRecovery(result.projectPath);
  if (project && result.trialStatus == TrialStatus::kChanged && interactive_) {
    offerToLocateTrial(result);
  }
  emit loadFinished(true, QString());
}

void MainWindow::updateTitle() {
  if (document_->hasTrial()) {
    setWindowTitle(tr("%1[*] \u2014 SkelFit Studio").arg(document_->displayName()));
  } else {
    setWindowTitle(tr("SkelFit Studio[*]"));
  }
  setWindowModified(document_->isModified());
}

void MainWindow::updateRecentMenu() {
  QMenu* menu = ui_->menuRecent;
  menu->clear();
  const QStringList files = RecentFiles::list();
  int number = 1;
  for (const QString& file : files) {
    const QString text = number < 10 ? tr("&%1 %2").arg(number).arg(QFileInfo(file).fileName())
                                     : QFileInfo(file).fileName();
    QAction* action = menu->addAction(text);
    action->setToolTip(file);
    action->setStatusTip(file);
    connect(action, &QAction::triggered, this, [this, file] { openFile(file); });
    ++number;
  }
  if (!files.isEmpty()) menu->addSeparator();
  menu->addAction(ui_->actionClearRecent);
  ui_->actionClearRecent->setEnabled(!files.isEmpty());
}

void MainWindow::updateMarkerSetMenu() {
  QMenu* menu = ui_->menuMarkerSet;
  menu->clear();
  auto* group = new QActionGroup(menu);
  const QString current =
      document_->markerSet() ? QString::fromStdString(document_->markerSet()->name()) : QString();
  QAction* none = menu->addAction(tr("&None"));
  none->setCheckable(true);
  none->setChecked(!document_->markerSet());
  group->addAction(none);
  connect(none, &QAction::triggered, this, [this] { applyMarkerSetFile(QString()); });
  menu->addSeparator();
  for (const QString& file : bundledMarkerSetFiles()) {
    const QString name = QFileInfo(file).completeBaseName();
    QAction* action = menu->addAction(name);
    action->setCheckable(true);
    action->setChecked(name == current);
    action->setStatusTip(file);
    group->addAction(action);
    connect(action, &QAction::triggered, this, [this, file] {
      QString why;
      if (!applyMarkerSetFile(file, &why) && interactive_) {
        QMessageBox::warning(this, tr("Cannot Use Marker Set"), why);
      }
    });
  }
  menu->setEnabled(document_->hasTrial());
}

QString MainWindow::assignmentSummary() const {
  if (!document_->hasTrial()) return {};
  const MarkerTrial& trial = *document_->trial();
  int byHand = 0;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const MarkerAssociation* association = document_->associationOfMarker(m);
    if (!association || document_->segmentOfMarker(m) < 0) continue;
    const MarkerSetEntry* entry = document_->markerSetEntryOfMarker(m);
    if (!entry || entry->segment != association->segment) ++byHand;
  }
  int byRigidSet = 0;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (document_->segmentOfMarker(m) < 0 && !markerModel_->segmentByRigidSet(m).isEmpty()) {
      ++byRigidSet;
    }
  }
  const QString rigid =
      byRigidSet == 0
          ? QString()
          : tr("; the next fit also puts %n marker(s) on segments through their rigid sets "
               "(in italics in the lists)",
               nullptr, byRigidSet);
  const int assigned = document_->assignedMarkerCount();
  const QString name = document_->markerSet()
                           ? QString::fromStdString(document_->markerSet()->name())
                           : tr("(none)");
  if (byHand == 0) {
    return tr("%1 of %2 markers assigned by marker set %3")
               .arg(assigned)
               .arg(trial.markerCount())
               .arg(name) +
           rigid;
  }
  return tr("%1 of %2 markers assigned (%3 by marker set %4, %5 by hand)")
             .arg(assigned)
             .arg(trial.markerCount())
             .arg(assigned - byHand)
             .arg(name)
             .arg(byHand) +
         rigid;
}

std::optional<MarkerSet> MainWindow::effectiveMarkerSet() const {
  if (!document_->hasTrial() || !document_->markerSet()) return std::nullopt;
  const MarkerSet& base = *document_->markerSet();
  const MarkerTrial& trial = *document_->trial();
  MarkerSet result;
  result.setName(base.name());
  result.setTemplateName(document_->skeletonTemplate() ? document_->skeletonTemplate()->name()
                                                       : base.templateName());
  result.setDescription(base.description());
  // The trial's markers as the document assigns them; the set's entries the trial lacks as
  // they are.
  std::vector<bool> written(base.entries().size(), false);
  for (int m = 0; m < trial.markerCount(); ++m) {
    const MarkerSetEntry* known = document_->markerSetEntryOfMarker(m);
    if (known) written[static_cast<size_t>(known - base.entries().data())] = true;
    const QString segment = document_->segmentNameOfMarker(m);
    if (segment.isEmpty()) continue;
    MarkerSetEntry entry;
    if (known) entry = *known;
    entry.label = MarkerSet::stripSubject(trial.labels()[static_cast<size_t>(m)]);
    if (known && known->segment != segment.toStdString()) entry.localPosition.reset();
    entry.segment = segment.toStdString();
    entry.weight = document_->weightOfMarker(m);
    entry.noisy = document_->isMarkerNoisy(m);
    result.addEntry(std::move(entry));
  }
  for (size_t e = 0; e < base.entries().size(); ++e) {
    if (!written[e]) result.addEntry(base.entries()[e]);
  }
  // The protocol's derived points, but those the document put on a segment (now markers).
  for (const std::string& point : base.derivedPoints()) {
    if (result.find(point) < 0) result.addDerivedPoint(point);
  }
  return result;
}

bool MainWindow::exportMarkerSet(const QString& path, QString* why) {
  auto fail = [&](const QString& problem) {
    if (why) *why = path + QStringLiteral(": ") + problem;
    statusBar()->showMessage(path + QStringLiteral(": ") + problem);
    return false;
  };
  std::optional<MarkerSet> markerSet;
  try {
    markerSet = effectiveMarkerSet();
  } catch (const std::exception& error) {
    return fail(QString::fromLocal8Bit(error.what()));
  }
  if (!markerSet) return fail(tr("there is no marker set to export"));
  QSaveFile file(path);
  const QByteArray text = QByteArray::fromStdString(markerSetToJson(*markerSet));
  if (!file.open(QIODevice::WriteOnly) || file.write(text) != text.size() || !file.commit()) {
    return fail(file.errorString());
  }
  statusBar()->showMessage(tr("Exported marker set %1 (%2 markers) to %3")
                               .arg(QString::fromStdString(markerSet->name()))
                               .arg(markerSet->size())
                               .arg(path));
  return true;
}

bool MainWindow::applyMarkerSetFile(const QString& path, QString* why) {
  // One undoable edit: the marker set and the template it names.
  auto replace = [this](std::optional<MarkerSet> markerSet,
                        std::optional<SkeletonTemplate> skeleton, const QString& text) {
    auto command = std::make_unique<QUndoCommand>(text);
    new MarkerSetEditCommand(document_, std::move(markerSet), text, command.get());
    new TemplateEditCommand(document_, std::move(skeleton), text, command.get());
    document_->undoStack()->push(command.release());
  };
  if (path.isEmpty()) {
    replace(std::nullopt, std::nullopt, tr("Use no marker set"));
    statusBar()->showMessage(tr("No marker set: every marker is unassigned"));
    return true;
  }
  try {
    auto [markerSet, skeleton] = loadMarkerSetWithTemplate(path);
    const QString name = QString::fromStdString(markerSet.name());
    replace(std::move(markerSet), std::move(skeleton), tr("Use marker set %1").arg(name));
    document_->recordMarkerSetFile(std::filesystem::path(path.toStdString()));
    const int markers = document_->hasTrial() ? document_->trial()->markerCount() : 0;
    Q_UNUSED(markers);
    statusBar()->showMessage(assignmentSummary());
    return true;
  } catch (const std::exception& error) {
    const QString message = QString::fromLocal8Bit(error.what());
    statusBar()->showMessage(message);
    if (why) *why = message;
    return false;
  }
}

void MainWindow::updateUpAxisActions() {
  const bool yUp = ui_->sceneView->upAxis() == viz::UpAxis::kY;
  ui_->actionUpY->setChecked(yUp);
  ui_->actionUpZ->setChecked(!yUp);
}

void MainWindow::showAbout() {
  QMessageBox::about(
      this, tr("About SkelFit Studio"),
      tr("<h3>SkelFit Studio %1</h3>"
         "<p>Fits an actor's anatomical skeleton to optical motion-capture marker data.</p>"
         "<p>Built with Qt %2 and %3.</p>")
          .arg(QApplication::applicationVersion(), QString::fromLatin1(qVersion()),
               SceneView::vtkVersionText()));
}

void MainWindow::closeEvent(QCloseEvent* event) {
  bool discarded = false;
  if (!maybeSave(&discarded)) {
    event->ignore();
    return;
  }
  // Discarded on purpose: the autosave of these changes is not offered back.
  if (discarded) discardRecovery(document_->projectPath().toStdString());
  ui_->timeline->pause();
  QSettings settings;
  settings.setValue(kGeometryKey, saveGeometry());
  settings.setValue(kStateKey, saveState());
  event->accept();
}

void MainWindow::dragEnterEvent(QDragEnterEvent* event) {
  const QList<QUrl> urls = event->mimeData()->urls();
  if (urls.size() == 1 && urls.front().isLocalFile()) event->acceptProposedAction();
}

void MainWindow::dropEvent(QDropEvent* event) {
  const QList<QUrl> urls = event->mimeData()->urls();
  if (urls.size() != 1 || !urls.front().isLocalFile()) return;
  event->acceptProposedAction();
  openFile(urls.front().toLocalFile());
}

// --- Editing and saving ---------------------------------------------------------------------

namespace {

const char* const kProjectFilter = QT_TRANSLATE_NOOP("MainWindow", "SkelFit projects (*.skelfit)");

// A dock holding a panel, named for the saved layout, tabbed behind `beside`. The panel scrolls
// inside its dock, so that its size does not widen the dock area (and shrink the 3D view).
QDockWidget* addPanelDock(QMainWindow* window, QWidget* panel, const QString& title,
                          const QString& objectName, QDockWidget* beside) {
  auto* dock = new QDockWidget(title, window);
  dock->setObjectName(objectName);
  auto* scroll = new QScrollArea(dock);
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  scroll->setWidget(panel);
  dock->setWidget(scroll);
  window->addDockWidget(window->dockWidgetArea(beside), dock);
  window->tabifyDockWidget(beside, dock);
  return dock;
}

}  // namespace

void MainWindow::setUpEditing() {
  QUndoStack* stack = document_->undoStack();
  QAction* undo = stack->createUndoAction(this, tr("&Undo"));
  undo->setShortcuts(QKeySequence::Undo);
  QAction* redo = stack->createRedoAction(this, tr("&Redo"));
  redo->setShortcuts(QKeySequence::Redo);
  auto* edit = new QMenu(tr("&Edit"), this);
  edit->setObjectName(QStringLiteral("menuEdit"));
  edit->addAction(undo);
  edit->addAction(redo);
  menuBar()->insertMenu(ui_->menuView->menuAction(), edit);

  auto* save = new QAction(tr("&Save Project"), this);
  save->setObjectName(QStringLiteral("actionSave"));
  save->setShortcuts(QKeySequence::Save);
  save->setIcon(style()->standardIcon(QStyle::SP_DialogSaveButton));
  auto* saveAsAction = new QAction(tr("Save Project &As\u2026"), this);
  saveAsAction->setObjectName(QStringLiteral("actionSaveAs"));
  saveAsAction->setShortcuts(QKeySequence::SaveAs);
  ui_->menuFile->insertAction(ui_->menuRecent->menuAction(), save);
  ui_->menuFile->insertAction(ui_->menuRecent->menuAction(), saveAsAction);
  ui_->menuFile->insertSeparator(ui_->menuRecent->menuAction());
  connect(save, &QAction::triggered, this, &MainWindow::save);
  connect(saveAsAction, &QAction::triggered, this, &MainWindow::chooseAndSaveAs);
  auto updateSaveActions = [this, save, saveAsAction] {
    save->setEnabled(document_->hasTrial());
    saveAsAction->setEnabled(document_->hasTrial());
  };
  connect(document_, &Document::trialChanged, this, updateSaveActions);
  updateSaveActions();

  templatePanel_ = new TemplatePanel(this);
  partitionPanel_ = new PartitionPanel(this);
  markerWeightsPanel_ = new MarkerWeightsPanel(this);
  templatePanel_->setDocument(document_);
  partitionPanel_->setDocument(document_);
  partitionPanel_->setSceneView(ui_->sceneView);
  markerWeightsPanel_->setDocument(document_);
  // Tabbed with the marker list, which stays in front.
  QDockWidget* templateDock = addPanelDock(this, templatePanel_, tr("Skeleton Template"),
                                           QStringLiteral("templateDock"), ui_->markersDock);
  QDockWidget* partitionDock = addPanelDock(this, partitionPanel_, tr("Partition"),
                                            QStringLiteral("partitionDock"), templateDock);
  QDockWidget* weightsDock = addPanelDock(this, markerWeightsPanel_, tr("Marker Weights"),
                                          QStringLiteral("markerWeightsDock"), partitionDock);
  ui_->markersDock->raise();
  for (QDockWidget* dock : {templateDock, partitionDock, weightsDock}) {
    ui_->menuView->addAction(dock->toggleViewAction());
  }
  auto show = [this](const QString& text) { statusBar()->showMessage(text); };
  connect(templatePanel_, &TemplatePanel::message, this, show);
  connect(partitionPanel_, &PartitionPanel::message, this, show);
  connect(markerWeightsPanel_, &MarkerWeightsPanel::message, this, show);

  autosaveTimer_ = new QTimer(this);
  connect(autosaveTimer_, &QTimer::timeout, this, [this] {
    QString why;
    if (!autosaveNow(&why)) statusBar()->showMessage(tr("Autosave failed: %1").arg(why));
  });
  setAutosaveInterval(60000);
}

// Analysis: solver settings ------------------------------------------------------------------

void MainWindow::setUpAnalysis() {
  solverSettingsPanel_ = new SolverSettingsPanel(this);
  solverSettingsPanel_->setDocument(document_);
  QDockWidget* settingsDock =
      addPanelDock(this, solverSettingsPanel_, tr("Solver Settings"),
                   QStringLiteral("solverSettingsDock"), findChild<QDockWidget*>("solverDock"));
  ui_->markersDock->raise();
  ui_->menuView->addAction(settingsDock->toggleViewAction());
  connect(solverSettingsPanel_, &SolverSettingsPanel::message, this,
          [this](const QString& text) { statusBar()->showMessage(text); });

  // The selected marker's trajectory in the lab or in a segment's referential.
  auto* trajectoryBar = addToolBar(tr("Trajectory"));
  trajectoryBar->setObjectName(QStringLiteral("trajectoryToolBar"));
  trajectoryBar->addWidget(new QLabel(tr(" Trajectory in: "), trajectoryBar));
  referentialCombo_ = new QComboBox(trajectoryBar);
  referentialCombo_->setObjectName(QStringLiteral("trajectoryReferentialCombo"));
  referentialCombo_->setToolTip(
      tr("Draw the selected marker's trajectory in the lab, or in a segment's referential "
         "carried by the segment, with the sphere or circle the last local fit fitted to it"));
  referentialCombo_->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  trajectoryBar->addWidget(referentialCombo_);
  ui_->menuView->addAction(trajectoryBar->toggleViewAction());
  connect(referentialCombo_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] {
    ui_->sceneView->setTrajectoryReferential(referentialCombo_->currentData().toInt());
    const QString problem = ui_->sceneView->referentialProblem();
    if (!problem.isEmpty()) statusBar()->showMessage(tr("Trajectory not drawn: %1").arg(problem));
  });
  connect(document_, &Document::assignmentChanged, this, &MainWindow::updateReferentialChoices);
  connect(document_, &Document::trialChanged, this, &MainWindow::updateReferentialChoices);
  updateReferentialChoices();

  // The joints re-estimated when a weight or noisy flag is edited, drawn as the centres.
  jointPreview_ = new JointPreview(this);
  jointPreview_->setDocument(document_);
  connect(jointPreview_, &JointPreview::previewChanged, this, [this, previewed = false]() mutable {
    ui_->sceneView->setPreviewJoints(jointPreview_->joints());
    const bool wasPreviewed = std::exchange(previewed, jointPreview_->joints() != nullptr);
    // How far the edit moved the centres: the joint that moved most, mean over frames.
    const std::shared_ptr<const FitSolution>& fit = document_->fitSolution();
    const auto& preview = jointPreview_->joints();
    if (!fit) return;
    if (!preview) {
      if (wasPreviewed) statusBar()->showMessage(tr("Centres of rotation back at the fit's"));
      return;
    }
    double largest = 0.0;
    QString moved;
    for (const JointEstimate& joint : *preview) {
      for (const JointEstimate& before : fit->local.joints) {
        if (before.articulation != joint.articulation) continue;
        double sum = 0.0;
        int count = 0;
        for (size_t f = 0; f < joint.positions.size() && f < before.positions.size(); ++f) {
          if (!joint.positions[f].allFinite() || !before.positions[f].allFinite()) continue;
          sum += (joint.positions[f] - before.positions[f]).norm();
          ++count;
        }
        if (count > 0 && sum / count > largest) {
          largest = sum / count;
          moved = QString::fromStdString(joint.name);
        }
      }
    }
    if (moved.isEmpty()) return;
    statusBar()->showMessage(
        tr("Centre of %1 moved %2 mm (its mean move over the frames, the largest of the "
           "joints)")
            .arg(moved)
            .arg(largest, 0, 'f', 1));
  });
}

void MainWindow::updateReferentialChoices() {
  const int current =
      referentialCombo_->currentData().isValid() ? referentialCombo_->currentData().toInt() : -1;
  QSignalBlocker blocker(referentialCombo_);
  referentialCombo_->clear();
  referentialCombo_->addItem(tr("World"), -1);
  if (document_->skeletonTemplate()) {
    const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
    for (int a = 0; a < skeleton.articulationCount(); ++a) {
      referentialCombo_->addItem(QString::fromStdString(skeleton.articulation(a).name), a);
    }
  }
  const int index = std::max(0, referentialCombo_->findData(current));
  referentialCombo_->setCurrentIndex(index);
  ui_->sceneView->setTrajectoryReferential(referentialCombo_->currentData().toInt());
}

void MainWindow::setAutosaveInterval(int milliseconds) {
  autosaveTimer_->stop();
  if (milliseconds > 0) autosaveTimer_->start(milliseconds);
}

QString MainWindow::applyProjectRecord(const LoadedTrial& result) {
  if (!result.project) return {};
  document_->setProjectRecord(*result.project);
  document_->setPartition(result.project->partition);
  document_->setAssociations(result.project->associations);
  QString problem;
  try {
    document_->loadSolverSettings(*result.project);
  } catch (const std::exception& error) {
    problem =
        tr("%1; the solver settings are the defaults").arg(QString::fromLocal8Bit(error.what()));
  }
  // A relinked gym is an unsaved change of the project.
  if (!result.relinkedTrial.isEmpty()) document_->setModified(true);
  return problem;
}

bool MainWindow::offerToLocateTrial(const LoadedTrial& result) {
  const QString project = result.projectPath;
  // Without a user to ask nothing is relinked: a batch run must not change what a project points
  // at (the error names the candidate; openProjectWithTrial() relinks on request).
  if (!interactive_) return false;
  QMessageBox box(QMessageBox::Warning, tr("Gym Trial Not Found"),
                  result.trialStatus == TrialStatus::kChanged
                      ? tr("The gym trial of %1 has changed since the project was saved.")
                            .arg(QFileInfo(project).fileName())
                      : tr("The gym trial of %1 is not where the project says.")
                            .arg(QFileInfo(project).fileName()),
                  QMessageBox::NoButton, this);
  box.setInformativeText(result.trialStatus == TrialStatus::kChanged ? result.warning
                                                                     : result.error);
  QPushButton* locate = box.addButton(tr("Locate\u2026"), QMessageBox::AcceptRole);
  box.addButton(result.trialStatus == TrialStatus::kChanged ? tr("Keep This File") : tr("Cancel"),
                QMessageBox::RejectRole);
  box.exec();
  if (box.clickedButton() != locate) return false;
  const QString start = result.trialCandidates.isEmpty() ? QFileInfo(project).absolutePath()
                                                         : result.trialCandidates.front();
  const QString chosen = QFileDialog::getOpenFileName(
      this, tr("Locate the Gym Trial"), start, tr("Marker trials (*.c3d *.C3D *.trc *.TRC)"));
  if (chosen.isEmpty()) return false;
  openProjectWithTrial(project, chosen);
  return true;
}

void MainWindow::openProjectWithTrial(const QString& project, const QString& trial) {
  statusBar()->showMessage(tr("Reading %1 with %2\u2026")
                               .arg(QFileInfo(project).fileName(), QFileInfo(trial).fileName()));
  loader_->load(project, trial);
}

void MainWindow::offerRecovery(const QString& projectPath) {
  const std::filesystem::path file = projectPath.toStdString();
  if (!findRecovery(file)) return;
  if (projectPath.isEmpty()) {
    // The autosave of an untitled document belongs to the trial it was made on.
    try {
      const Project recovered = loadRecovery(file);
      std::error_code error;
      if (!recovered.gym || !std::filesystem::equivalent(
                                recovered.gym->path, document_->trialPath().toStdString(), error)) {
        return;
      }
    } catch (const std::exception&) {
      return;  // an unreadable untitled autosave is not offered
    }
  }
  const QString name = document_->displayName();
  RecoveryChoice choice = recoveryDefault_;
  if (interactive_) {
    QMessageBox box(QMessageBox::Question, tr("Restore Autosaved Changes?"),
                    tr("%1 has autosaved changes that were not saved (the studio may have "
                       "stopped before they were saved).")
                        .arg(name),
                    QMessageBox::NoButton, this);
    QPushButton* restore = box.addButton(tr("Restore"), QMessageBox::AcceptRole);
    QPushButton* discard = box.addButton(tr("Discard"), QMessageBox::DestructiveRole);
    box.addButton(tr("Not Now"), QMessageBox::RejectRole);
    box.setDefaultButton(restore);
    box.exec();
    choice = box.clickedButton() == restore   ? RecoveryChoice::kRestore
             : box.clickedButton() == discard ? RecoveryChoice::kDiscard
                                              : RecoveryChoice::kKeep;
  }
  switch (choice) {
    case RecoveryChoice::kRestore:
      try {
        const Project recovered = loadRecovery(file);
        document_->undoStack()->push(
            makeRestoreCommand(document_, recovered, tr("Restore autosaved changes")).release());
        statusBar()->showMessage(tr("Autosaved changes of %1 restored (not saved yet)").arg(name));
      } catch (const std::exception& error) {
        const QString message = QString::fromLocal8Bit(error.what());
        statusBar()->showMessage(message);
        if (interactive_) QMessageBox::warning(this, tr("Cannot Restore"), message);
      }
      break;
    case RecoveryChoice::kDiscard:
      discardRecovery(file);
      break;
    case RecoveryChoice::kKeep:
      break;
  }
}

bool MainWindow::save() {
  if (!document_->projectPath().isEmpty()) {
    QString why;
    if (saveAs(document_->projectPath(), &why)) return true;
    if (interactive_) QMessageBox::warning(this, tr("Cannot Save Project"), why);
    return false;
  }
  if (!interactive_) return false;
  chooseAndSaveAs();
  return !document_->isModified() && !document_->projectPath().isEmpty();
}

void MainWindow::chooseAndSaveAs() {
  if (!document_->hasTrial()) return;
  QSettings settings;
  QString start = document_->projectPath();
  if (start.isEmpty()) {
    const QFileInfo trial(document_->gymTrialPath());
    start = trial.absolutePath() + QLatin1Char('/') + trial.completeBaseName() +
            QStringLiteral(".skelfit");
  }
  QString path = QFileDialog::getSaveFileName(this, tr("Save Project"), start, tr(kProjectFilter));
  if (path.isEmpty()) return;
  if (QFileInfo(path).suffix().isEmpty()) path += QStringLiteral(".skelfit");
  QString why;
  if (!saveAs(path, &why)) QMessageBox::warning(this, tr("Cannot Save Project"), why);
}

bool MainWindow::saveAs(const QString& path, QString* why) {
  if (!document_->hasTrial()) {
    if (why) *why = tr("There is nothing to save: no trial is open.");
    return false;
  }
  try {
    Project project = document_->projectForSaving();
    if (!project.gym && !document_->gymTrialPath().isEmpty()) {
      project.gym = referenceTrialFile(document_->gymTrialPath().toStdString());
    }
    const std::filesystem::path file = path.toStdString();
    saveProject(project, file);
    const QString previous = document_->projectPath();
    project.file = std::filesystem::absolute(file).lexically_normal();
    document_->setProjectRecord(project);
    document_->setProjectPath(QString::fromStdString(project.file.string()));
    document_->setModified(false);
    discardRecovery(file);
    if (previous != document_->projectPath()) discardRecovery(previous.toStdString());
    if (recordsRecentFiles_) {
      RecentFiles::add(document_->projectPath());
      updateRecentMenu();
    }
    statusBar()->showMessage(tr("Saved %1").arg(document_->projectPath()));
    return true;
  } catch (const std::exception& error) {
    const QString message = QString::fromLocal8Bit(error.what());
    statusBar()->showMessage(tr("Could not save %1").arg(path));
    if (why) *why = message;
    return false;
  }
}

bool MainWindow::autosaveNow(QString* why) {
  if (!document_->hasTrial() || !document_->isModified()) return true;
  try {
    Project project = document_->projectForSaving();
    if (!project.gym && !document_->gymTrialPath().isEmpty()) {
      project.gym = referenceTrialFile(document_->gymTrialPath().toStdString());
      // Referenced once: later autosaves and the save reuse the digest.
      Project record = document_->projectRecord();
      record.gym = project.gym;
      document_->setProjectRecord(std::move(record));
    }
    saveRecovery(project);
    statusBar()->showMessage(
        tr("Autosaved to %1").arg(QString::fromStdString(recoveryPathFor(project.file).string())),
        3000);
    return true;
  } catch (const std::exception& error) {
    if (why) *why = QString::fromLocal8Bit(error.what());
    return false;
  }
}

bool MainWindow::maybeSave(bool* discarded) {
  if (discarded) *discarded = false;
  if (!document_->isModified() || !interactive_) return true;
  // The project is what is saved, also while one of its session trials is viewed.
  const QString what =
      document_->projectPath().isEmpty()
          ? tr("The new project on %1").arg(QFileInfo(document_->gymTrialPath()).fileName())
          : tr("The project %1").arg(QFileInfo(document_->projectPath()).fileName());
  const auto answer = QMessageBox::warning(
      this, tr("Save Changes?"),
      tr("%1 has changes that are not saved. Save them before closing?").arg(what),
      QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel, QMessageBox::Save);
  if (answer == QMessageBox::Cancel) return false;
  if (answer == QMessageBox::Save) return save();
  if (discarded) *discarded = true;
  return true;
}

}  // namespace skelfit::app
