#include "skelfit/app/MainWindow.h"

#include <QActionGroup>
#include <QApplication>
#include <QCloseEvent>
#include <QDragEnterEvent>
#include <QDockWidget>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QHeaderView>
#include <QMessageBox>
#include <QMimeData>
#include <QSettings>
#include <QStatusBar>
#include <QStyle>

#include "skelfit/app/Document.h"
#include "skelfit/app/EnvelopeToolBar.h"
#include "skelfit/app/Exporter.h"
#include "skelfit/app/MarkerListModel.h"
#include "skelfit/app/PlotsPanel.h"
#include "skelfit/app/RecentFiles.h"
#include "skelfit/app/SceneView.h"
#include "skelfit/app/SolverPanel.h"
#include "skelfit/app/TimelineWidget.h"
#include "skelfit/app/TrialLoader.h"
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
}

// Fitting ------------------------------------------------------------------------------------

void MainWindow::setUpFitting() {
  solverPanel_ = new SolverPanel(this);
  solverPanel_->setDocument(document_);
  auto* solverDock = new QDockWidget(tr("Solver"), this);
  solverDock->setObjectName("solverDock");
  solverDock->setWidget(solverPanel_);
  addDockWidget(Qt::RightDockWidgetArea, solverDock);

  plotsPanel_ = new PlotsPanel(this);
  plotsPanel_->setDocument(document_);
  auto* plotsDock = new QDockWidget(tr("Plots"), this);
  plotsDock->setObjectName("plotsDock");
  plotsDock->setWidget(plotsPanel_);
  addDockWidget(Qt::RightDockWidgetArea, plotsDock);
  tabifyDockWidget(solverDock, plotsDock);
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
    statusBar()->showMessage(ok ? tr("Fit done") : tr("Fit not applied: %1").arg(message));
  });
}

void MainWindow::setUpMarkerList() {
  markerModel_->setDocument(document_);
  QTreeView* list = ui_->markerView;
  list->setModel(markerModel_);
  list->header()->setStretchLastSection(false);
  list->header()->setSectionResizeMode(MarkerListModel::kLabelColumn, QHeaderView::Stretch);
  list->header()->setSectionResizeMode(MarkerListModel::kSegmentColumn,
                                       QHeaderView::ResizeToContents);
  list->header()->setSectionResizeMode(MarkerListModel::kSeenColumn, QHeaderView::ResizeToContents);
  connect(list->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          [this](const QModelIndex& current) {
            document_->setSelectedMarker(current.isValid() ? current.row() : -1);
          });
}

void MainWindow::syncListSelection(int marker) {
  QTreeView* list = ui_->markerView;
  const QModelIndex current = list->selectionModel()->currentIndex();
  if (current.isValid() && current.row() == marker) return;
  if (marker < 0) {
    list->selectionModel()->clear();
    return;
  }
  const QModelIndex index = markerModel_->index(marker, 0);
  list->selectionModel()->setCurrentIndex(
      index, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  list->scrollTo(index);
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
  document_->setResults(result.results);
  if (recordsRecentFiles_) {
    RecentFiles::add(opened);
    updateRecentMenu();
  }

  const MarkerTrial& trial = *result.trial;
  QString message = result.warning.isEmpty() ? QString() : tr("Warning: %1. ").arg(result.warning);
  message += tr("Opened %1: %2 markers, %3 frames at %4 Hz")
                 .arg(project ? QFileInfo(opened).fileName() + QStringLiteral(" (") +
                                    QFileInfo(result.path).fileName() + QStringLiteral(")")
                              : document_->displayName())
                 .arg(trial.markerCount())
                 .arg(trial.frameCount())
                 .arg(trial.rate());
  if (result.markerSet) {
    message += tr("; %1 of %2 markers assigned by marker set %3")
                   .arg(document_->assignedMarkerCount())
                   .arg(trial.markerCount())
                   .arg(QString::fromStdString(result.markerSet->name()));
  } else {
    message += tr("; no bundled marker set matches its labels");
  }
  if (result.skeletonMotion) {
    message += tr("; fitted skeleton posed in %1 of %2 frames")
                   .arg(result.skeletonMotion->posedFrames)
                   .arg(trial.frameCount());
  } else if (project) {
    message += tr("; the project has no fitted skeleton yet");
  }
  statusBar()->showMessage(message);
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

bool MainWindow::applyMarkerSetFile(const QString& path, QString* why) {
  if (path.isEmpty()) {
    document_->setMarkerSet(std::nullopt);
    document_->setSkeletonTemplate(std::nullopt);
    statusBar()->showMessage(tr("No marker set: every marker is unassigned"));
    return true;
  }
  try {
    auto [markerSet, skeleton] = loadMarkerSetWithTemplate(path);
    const QString name = QString::fromStdString(markerSet.name());
    document_->setSkeletonTemplate(std::move(skeleton));
    document_->setMarkerSet(std::move(markerSet));
    const int markers = document_->hasTrial() ? document_->trial()->markerCount() : 0;
    statusBar()->showMessage(tr("%1 of %2 markers assigned by marker set %3")
                                 .arg(document_->assignedMarkerCount())
                                 .arg(markers)
                                 .arg(name));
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
  if (document_->isModified() && interactive_) {
    const auto answer = QMessageBox::question(
        this, tr("Discard Changes?"),
        tr("%1 has changes that are not saved. Close anyway?").arg(document_->displayName()),
        QMessageBox::Discard | QMessageBox::Cancel, QMessageBox::Cancel);
    if (answer != QMessageBox::Discard) {
      event->ignore();
      return;
    }
  }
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

}  // namespace skelfit::app
