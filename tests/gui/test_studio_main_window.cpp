// The studio's main window: loading trials, the timeline, playback, selection, camera presets.
// Runs against an X server (xvfb-run) so that the 3D view really renders.

#include <cmath>

#include <QApplication>
#include <QComboBox>
#include <QDockWidget>
#include <QLabel>
#include <QMenuBar>
#include <QTabBar>
#include <QMenu>
#include <QMessageBox>
#include <QSignalSpy>
#include <QSlider>
#include <QSpinBox>
#include <QToolButton>
#include <QTreeView>
#include <QtTest>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/view/MissingStrip.h"
#include "skelfit/app/document/RecentFiles.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/view/Screenshot.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/app/models/MarkerListModel.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/app/panels/MarkerWeightsPanel.h"
#include "skelfit/core/Resources.h"
#include <QStatusBar>
#include <QUndoStack>
#include "skelfit/app/panels/PlotsPanel.h"
#include "skelfit/app/panels/SolverPanel.h"
#include <QProgressBar>
#include "skelfit/app/view/TimelineWidget.h"
#include "skelfit/app/document/TrialLoader.h"

using skelfit::app::Document;
using skelfit::app::MainWindow;
using skelfit::app::RecentFiles;
using skelfit::app::TimelineWidget;

class MainWindowTest : public QObject {
  Q_OBJECT

 private:
  QString trialPath_;
  skelfit::test::StudioTrialOptions options_;

  // A shown window with the test trial open.
  std::unique_ptr<MainWindow> openWindow() {
    auto window = std::make_unique<MainWindow>();
    window->setInteractive(false);
    window->resize(1200, 800);
    window->show();
    if (!QTest::qWaitForWindowExposed(window.get())) return nullptr;
    QSignalSpy finished(window.get(), &MainWindow::loadFinished);
    window->openFile(trialPath_);
    window->waitForLoad();
    if (finished.count() != 1 || !finished.front().front().toBool()) return nullptr;
    return window;
  }

 private slots:
  void initTestCase() {
    RecentFiles::clear();
    const QString directory = skelfit::test::guiScratchDirectory("main-window");
    trialPath_ = directory + "/sway.c3d";
    options_.frames = 150;
    options_.rate = 100.0;
    skelfit::test::writeStudioTrial(trialPath_.toStdString(), options_);
  }

  void openingATrialShowsItsNameInTheTitleWithAModifiedHook() {
    auto window = openWindow();
    QVERIFY(window);
    QVERIFY(window->document()->hasTrial());
    QCOMPARE(window->document()->frameCount(), 150);
    QVERIFY2(window->windowTitle().contains("sway.c3d"), qPrintable(window->windowTitle()));
    QVERIFY(window->windowTitle().contains("[*]"));
    QVERIFY(!window->isWindowModified());
    window->document()->setModified(true);
    QVERIFY(window->isWindowModified());
    window->document()->setModified(false);
  }

  void openedTrialGoesToTheRecentFiles() {
    auto window = openWindow();
    QVERIFY(window);
    QVERIFY(!RecentFiles::list().isEmpty());
    QCOMPARE(RecentFiles::list().front(), QFileInfo(trialPath_).absoluteFilePath());
    auto* menu = window->findChild<QMenu*>("menuRecent");
    QVERIFY(menu);
    emit menu->aboutToShow();
    bool listed = false;
    for (QAction* action : menu->actions()) listed |= action->text().contains("sway.c3d");
    QVERIFY(listed);
  }

  void timelineSliderChangesTheFrame() {
    auto window = openWindow();
    QVERIFY(window);
    TimelineWidget* timeline = window->timeline();
    QCOMPARE(timeline->slider()->maximum(), 149);
    timeline->slider()->setValue(42);
    QCOMPARE(window->document()->currentFrame(), 42);
    QTest::keyClick(timeline->slider(), Qt::Key_Right);
    QCOMPARE(window->document()->currentFrame(), 43);
    // The C3D numbers frames from 1.
    QCOMPARE(timeline->frameSpinBox()->value(), 44);
    QVERIFY2(timeline->timeLabel()->text().startsWith("0.430 s"),
             qPrintable(timeline->timeLabel()->text()));
  }

  void documentFrameMovesTheSliderAndSpinBox() {
    auto window = openWindow();
    QVERIFY(window);
    window->document()->setCurrentFrame(100);
    QCOMPARE(window->timeline()->slider()->value(), 100);
    QCOMPARE(window->timeline()->frameSpinBox()->value(), 101);
    window->timeline()->frameSpinBox()->setValue(11);
    QCOMPARE(window->document()->currentFrame(), 10);
  }

  void playAdvancesTheFrameAndPauseStopsIt() {
    auto window = openWindow();
    QVERIFY(window);
    TimelineWidget* timeline = window->timeline();
    QSignalSpy playing(timeline, &TimelineWidget::playingChanged);
    QTest::mouseClick(timeline->playButton(), Qt::LeftButton);
    QVERIFY(timeline->isPlaying());
    QCOMPARE(playing.count(), 1);
    QTRY_VERIFY_WITH_TIMEOUT(window->document()->currentFrame() >= 10, 10000);
    QTest::mouseClick(timeline->playButton(), Qt::LeftButton);
    QVERIFY(!timeline->isPlaying());
    const int stopped = window->document()->currentFrame();
    QTest::qWait(200);
    QCOMPARE(window->document()->currentFrame(), stopped);
  }

  void playLoopsBackToTheStart() {
    auto window = openWindow();
    QVERIFY(window);
    window->timeline()->setPlaybackSpeed(2.0);
    window->document()->setCurrentFrame(140);
    window->timeline()->play();
    QTRY_VERIFY_WITH_TIMEOUT(window->document()->currentFrame() < 100, 10000);
    window->timeline()->pause();
  }

  void stepButtonsMoveOneFrame() {
    auto window = openWindow();
    QVERIFY(window);
    auto* next = window->timeline()->findChild<QToolButton*>("nextButton");
    auto* previous = window->timeline()->findChild<QToolButton*>("previousButton");
    auto* last = window->timeline()->findChild<QToolButton*>("lastButton");
    QVERIFY(next && previous && last);
    QTest::mouseClick(next, Qt::LeftButton);
    QTest::mouseClick(next, Qt::LeftButton);
    QCOMPARE(window->document()->currentFrame(), 2);
    QTest::mouseClick(previous, Qt::LeftButton);
    QCOMPARE(window->document()->currentFrame(), 1);
    QTest::mouseClick(last, Qt::LeftButton);
    QCOMPARE(window->document()->currentFrame(), 149);
  }

  void missingStripShowsWhereTheSelectedMarkerIsMissing() {
    auto window = openWindow();
    QVERIFY(window);
    skelfit::app::MissingStrip* strip = window->timeline()->missingStrip();
    QVERIFY(strip->runs().empty());
    window->document()->setSelectedMarker(options_.gapMarker);
    QCOMPARE(strip->runs().size(), size_t{1});
    QCOMPARE(strip->runs().front().first, options_.gapBegin);
    QCOMPARE(strip->runs().front().second, options_.gapEnd - 1);
    QVERIFY2(window->timeline()->gapLabel()->text().contains("1 gap"),
             qPrintable(window->timeline()->gapLabel()->text()));
    // Clicking the strip scrubs.
    QTest::mouseClick(strip, Qt::LeftButton, {}, QPoint(strip->width() / 2, strip->height() / 2));
    QVERIFY(std::abs(window->document()->currentFrame() - 75) <= 1);
    window->document()->setSelectedMarker(0);
    QVERIFY(strip->runs().empty());
  }

  void markerListAndDocumentShareTheSelection() {
    auto window = openWindow();
    QVERIFY(window);
    auto* list = window->findChild<QTreeView*>("markerView");
    QVERIFY(list);
    QCOMPARE(list->model()->rowCount(), 41);
    list->setCurrentIndex(list->model()->index(5, 0));
    QCOMPARE(window->document()->selectedMarker(), 5);
    window->document()->setSelectedMarker(9);
    QCOMPARE(list->currentIndex().row(), 9);
  }

  void clickingAMarkerInTheViewSelectsIt() {
    auto window = openWindow();
    QVERIFY(window);
    window->sceneView()->renderNow();
    QTest::qWait(50);
    const int marker = 0;  // LFHD, on the head: not hidden behind other markers
    const auto position = window->sceneView()->projectedMarkerPosition(marker);
    QVERIFY(position.has_value());
    QTest::mouseClick(window->sceneView()->renderWidget(), Qt::LeftButton, {}, position->toPoint());
    QTRY_COMPARE(window->document()->selectedMarker(), marker);
  }

  void cameraPresetsKeepEveryMarkerInView() {
    auto window = openWindow();
    QVERIFY(window);
    window->document()->setCurrentFrame(60);
    QWidget* view = window->sceneView()->renderWidget();
    const QRect area = view->rect();
    for (const char* name : {"actionViewFront", "actionViewSide", "actionViewTop",
                             "actionViewPerspective", "actionFitAll"}) {
      auto* action = window->findChild<QAction*>(name);
      QVERIFY2(action, name);
      action->trigger();
      window->sceneView()->renderNow();
      QTest::qWait(20);
      int inside = 0;
      double left = area.right(), right = area.left();
      for (int m = 0; m < 41; ++m) {
        const auto position = window->sceneView()->projectedMarkerPosition(m);
        if (!position) continue;
        QVERIFY2(area.contains(position->toPoint()), name);
        left = std::min(left, position->x());
        right = std::max(right, position->x());
        ++inside;
      }
      QVERIFY(inside >= 40);
      // Framed, not lost in a corner: the markers spread over a good part of the view.
      const auto top = window->sceneView()->projectedMarkerPosition(0);
      QVERIFY(top.has_value());
      QVERIFY2(right - left > area.width() * 0.08, name);
    }
  }

  void viewDrawsTheSeenMarkers() {
    auto window = openWindow();
    QVERIFY(window);
    window->document()->setCurrentFrame(options_.gapBegin + 1);
    QCOMPARE(window->sceneView()->drawnMarkerCount(), 40);
    window->document()->setCurrentFrame(0);
    QCOMPARE(window->sceneView()->drawnMarkerCount(), 41);
    window->sceneView()->renderNow();
    const QImage image = window->sceneView()->grabView();
    QVERIFY(!image.isNull());
    // The segment colours of the markers appear in the rendered view.
    const auto counts = skelfit::test::segmentColouredPixels(image, image.rect());
    int segments = 0;
    for (int count : counts) segments += count > 15 ? 1 : 0;
    QVERIFY2(segments >= 6, qPrintable(QString::number(segments)));

    // Hiding the markers (a trial without any) takes those colours away.
    auto empty = std::make_shared<skelfit::MarkerTrial>(std::vector<std::string>{}, 10, 100.0);
    window->document()->setTrial(empty);
    window->sceneView()->renderNow();
    const auto emptyCounts =
        skelfit::test::segmentColouredPixels(window->sceneView()->grabView(), image.rect());
    int emptySegments = 0;
    for (int count : emptyCounts) emptySegments += count > 15 ? 1 : 0;
    QVERIFY2(emptySegments <= 1, qPrintable(QString::number(emptySegments)));
  }

  void selectedMarkerTrajectoryIsDrawn() {
    auto window = openWindow();
    QVERIFY(window);
    QCOMPARE(window->sceneView()->trajectorySampleCount(), 0);
    window->document()->setCurrentFrame(75);
    window->document()->setSelectedMarker(0);
    QVERIFY(window->sceneView()->trajectorySampleCount() > 100);
    window->sceneView()->setTrajectoryVisible(false);
    QCOMPARE(window->sceneView()->trajectorySampleCount(), 0);
  }

  void aSkeletonCanBeShownOverTheMarkers() {
    auto window = openWindow();
    QVERIFY(window);
    QCOMPARE(window->sceneView()->skeletonBoneCount(), 0);
    const auto& skeleton = window->document()->skeletonTemplate();
    QVERIFY(skeleton.has_value());
    skelfit::Pose pose;
    pose.dofValues = skeleton->restDofValues();
    std::vector<int> parents;
    for (const auto& articulation : skeleton->articulations()) {
      parents.push_back(articulation.parent);
    }
    window->sceneView()->showSkeleton(skelfit::jointPositions(*skeleton, pose), parents);
    QCOMPARE(window->sceneView()->skeletonBoneCount(), skeleton->articulationCount() - 1);
    window->sceneView()->hideSkeleton();
    QCOMPARE(window->sceneView()->skeletonBoneCount(), 0);
  }

  void aBadFileIsReportedByNameAndKeepsTheOpenTrial() {
    auto window = openWindow();
    QVERIFY(window);
    const QString bad = skelfit::test::guiScratchDirectory("main-window-bad") + "/bad.trc";
    QFile file(bad);
    QVERIFY(file.open(QIODevice::WriteOnly));
    file.write("PathFileType\t4\t(X/Y/Z)\tbad.trc\nnot a trc header at all\n1\t2\n");
    file.close();
    QSignalSpy finished(window.get(), &MainWindow::loadFinished);
    window->openFile(bad);
    window->waitForLoad();
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    const QString message = finished.front().at(1).toString();
    QVERIFY2(message.contains("bad.trc"), qPrintable(message));
    QVERIFY(window->document()->hasTrial());
    QCOMPARE(window->document()->displayName(), QString("sway.c3d"));
  }

  void anInteractiveWindowShowsLoadErrorsInAMessageBox() {
    MainWindow window;
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    QString shown;
    // The box is modal and runs its own event loop: a timer finds it, reads it and closes it.
    QTimer closer;
    closer.setInterval(50);
    connect(&closer, &QTimer::timeout, [&] {
      if (auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget())) {
        shown = box->informativeText();
        box->accept();
      }
    });
    closer.start();
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile("/nonexistent/folder/missing.c3d");
    QVERIFY(finished.wait(20000));
    QVERIFY2(shown.contains("missing.c3d"), qPrintable(shown));
    QVERIFY(!window.document()->hasTrial());
  }

  void aMissingProjectFileIsReportedByName() {
    MainWindow window;
    window.setInteractive(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile("/nonexistent/folder/session.skelfit");
    QVERIFY(finished.wait(20000));
    QCOMPARE(finished.front().at(0).toBool(), false);
    QVERIFY2(finished.front().at(1).toString().contains("session.skelfit"),
             qPrintable(finished.front().at(1).toString()));
    QVERIFY(!window.document()->hasTrial());
  }

  // OpenSim's walk: Y up, and its gait2354 labels are those of the bundled opensim-gait2354 set.
  void aYUpTrcOpensYUpWithTheMarkerSetItsLabelsMatch() {
    MainWindow window;
    window.setInteractive(false);
    window.resize(1000, 700);
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(QStringLiteral(SKELFIT_TEST_DATA_DIR) +
                    "/trc/opensim-gait2354/subject01_walk1.trc");
    window.waitForLoad();
    QCOMPARE(finished.count(), 1);
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    QCOMPARE(window.sceneView()->upAxis(), skelfit::viz::UpAxis::kY);
    QVERIFY(window.findChild<QAction*>("actionUpY")->isChecked());
    QVERIFY(window.document()->markerSet());
    QCOMPARE(window.document()->markerSet()->name(), std::string("opensim-gait2354"));
    QCOMPARE(window.document()->assignedMarkerCount(), 41);
    QVERIFY(window.sceneView()->drawnMarkerCount() > 30);
  }

  void aRealFileWithDuplicateLabelsLoadsWithTheRepeatsRenamed() {
    MainWindow window;
    window.setInteractive(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(QStringLiteral(SKELFIT_TEST_DATA_DIR) +
                    "/c3d/kineticstoolkit/duplicate_labels.c3d");
    window.waitForLoad();
    QCOMPARE(finished.count(), 1);
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    QVERIFY(window.document()->hasTrial());
    const skelfit::MarkerTrial& trial = *window.document()->trial();
    QCOMPARE(trial.markerCount(), 48);
    QCOMPARE(trial.labels()[13], std::string("MTTETE_2"));
    QCOMPARE(trial.warnings().size(), size_t(26));
  }

  void theAboutBoxNamesTheVersionAndToolkits() {
    MainWindow window;
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    QString text;
    QTimer closer;
    closer.setInterval(50);
    connect(&closer, &QTimer::timeout, [&] {
      if (auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget())) {
        text = box->text();
        box->accept();
      }
    });
    closer.start();
    window.findChild<QAction*>("actionAbout")->trigger();
    QVERIFY2(text.contains("SkelFit Studio") && text.contains("VTK") && text.contains("Qt"),
             qPrintable(text));
  }

  void anotherMarkerSetReassignsTheMarkers() {
    auto window = openWindow();
    QVERIFY(window);
    Document* document = window->document();
    QCOMPARE(QString::fromStdString(document->markerSet()->name()), QString("cmu41"));
    QCOMPARE(document->assignedMarkerCount(), 41);
    const QStringList files = skelfit::app::bundledMarkerSetFiles();
    QVERIFY(files.size() >= 2);

    QVERIFY(window->applyMarkerSetFile(QString()));
    QCOMPARE(document->assignedMarkerCount(), 0);
    QVERIFY(!document->markerSet().has_value());

    const QString cmu = files.filter("cmu41").value(0);
    QVERIFY(!cmu.isEmpty());
    QVERIFY(window->applyMarkerSetFile(cmu));
    QCOMPARE(document->assignedMarkerCount(), 41);

    // The menu lists the bundled sets and checks the one in use.
    auto* menu = window->findChild<QMenu*>("menuMarkerSet");
    QVERIFY(menu);
    emit menu->aboutToShow();
    QStringList checked;
    for (QAction* action : menu->actions()) {
      if (action->isChecked()) checked << action->text();
    }
    QCOMPARE(checked, QStringList{"cmu41"});

    const QString bad = skelfit::test::guiScratchDirectory("main-window-set") + "/bad.json";
    QFile file(bad);
    QVERIFY(file.open(QIODevice::WriteOnly));
    file.write("{\"format\": \"skelfit-markerset\", \"markers\": 3}");
    file.close();
    QString why;
    QVERIFY(!window->applyMarkerSetFile(bad, &why));
    QVERIFY2(why.contains("bad.json"), qPrintable(why));
    QCOMPARE(document->assignedMarkerCount(), 41);  // unchanged

    // A Vicon subject as the marker set: its markers on the humanoid's segments.
    const auto [vicon, skeleton] = skelfit::app::loadMarkerSetWithTemplate(
        QString(SKELFIT_TEST_DATA_DIR) + "/vicon/Nick01.vsk");
    QCOMPARE(vicon.size(), 53);
    QVERIFY(skeleton.has_value());
    QCOMPARE(QString::fromStdString(skeleton->name()), QString("humanoid"));
    const int knee = vicon.find("LKNE");
    QVERIFY(knee >= 0);
    QCOMPARE(QString::fromStdString(vicon.entries()[knee].segment), QString("LeftUpLeg"));
    QVERIFY(vicon.isCompatible(*skeleton, nullptr));
  }

  void emptyTrialsOpenWithoutHarm() {
    auto window = openWindow();
    QVERIFY(window);
    window->document()->setSelectedMarker(2);
    for (auto trial :
         {std::make_shared<skelfit::MarkerTrial>(std::vector<std::string>{"A", "B", "C"}, 0, 100.0),
          std::make_shared<skelfit::MarkerTrial>(std::vector<std::string>{}, 5, 100.0),
          std::make_shared<skelfit::MarkerTrial>(std::vector<std::string>{"A"}, 1, 100.0)}) {
      window->document()->setTrial(trial, "/data/empty.c3d");
      window->sceneView()->renderNow();
      QCOMPARE(window->sceneView()->drawnMarkerCount(), 0);
      QCOMPARE(window->timeline()->slider()->isEnabled(), trial->frameCount() > 1);
      window->timeline()->play();
      QTest::qWait(50);
      window->timeline()->pause();
      window->findChild<QAction*>("actionFitAll")->trigger();
      window->findChild<QAction*>("actionViewTop")->trigger();
      window->document()->setSelectedMarker(0);
      window->document()->setCurrentFrame(3);
      QCOMPARE(window->document()->currentFrame(),
               std::max(0, std::min(3, trial->frameCount() - 1)));
    }
  }

  void upAxisIsGuessedFromTheData() {
    auto window = openWindow();
    QVERIFY(window);
    QCOMPARE(window->sceneView()->upAxis(), skelfit::viz::UpAxis::kZ);
    auto* upY = window->findChild<QAction*>("actionUpY");
    QVERIFY(upY);
    upY->trigger();
    QCOMPARE(window->sceneView()->upAxis(), skelfit::viz::UpAxis::kY);
  }

  // Issue 16: at 1024x700 the docks kept about 700 px and the 3D view about 300 px, with tab
  // names cut. The picture is the check: the drawn 3D view is at least half the window's width.
  void atASmallWindowTheViewKeepsHalfTheWidth() {
    auto window = std::make_unique<MainWindow>();
    window->setInteractive(false);
    window->setRecordsRecentFiles(false);
    window->resize(1024, 700);
    window->show();
    QVERIFY(QTest::qWaitForWindowExposed(window.get()));
    window->openFile(trialPath_);
    window->waitForLoad();
    QTest::qWait(200);
    window->sceneView()->renderNow();
    const QImage image = skelfit::app::captureWindow(window.get());
    image.save(skelfit::test::guiScratchDirectory("main-window-small") + "/1024x700.png");
    const QRect view = skelfit::app::regionInWindow(window->sceneView()->renderWidget(), image);
    const QString summary = QStringLiteral("window %1 px wide, 3D view %2 px (%3 %)")
                                .arg(image.width())
                                .arg(view.width())
                                .arg(100.0 * view.width() / image.width(), 0, 'f', 0);
    qInfo().noquote() << summary;
    QCOMPARE(image.width(), 1024);
    QVERIFY2(2 * view.width() >= image.width(), qPrintable(summary));
    QString why;
    QVERIFY2(skelfit::app::looksRendered(image, view, &why), qPrintable(why));
    // Every tab shows its whole name.
    for (QTabBar* bar : window->findChildren<QTabBar*>()) {
      if (!bar->isVisible()) continue;
      for (int i = 0; i < bar->count(); ++i) {
        const int needed = bar->fontMetrics().horizontalAdvance(bar->tabText(i));
        QVERIFY2(bar->tabRect(i).width() > needed,
                 qPrintable(QStringLiteral("tab %1: %2 px for %3 px of text")
                                .arg(bar->tabText(i))
                                .arg(bar->tabRect(i).width())
                                .arg(needed)));
      }
    }

    // View > Reset Layout brings back hidden and floating docks, and the same share.
    auto* solver = window->findChild<QDockWidget*>("solverDock");
    auto* markers = window->findChild<QDockWidget*>("markersDock");
    QVERIFY(solver && markers);
    solver->hide();
    markers->setFloating(true);
    auto* reset = window->findChild<QAction*>("actionResetLayout");
    QVERIFY(reset);
    reset->trigger();
    QTest::qWait(100);
    QVERIFY(solver->isVisible() && !solver->isFloating());
    QVERIFY(markers->isVisible() && !markers->isFloating());
    QVERIFY2(2 * window->sceneView()->width() >= window->width(),
             qPrintable(QString::number(window->sceneView()->width())));
  }

  void singleKeysDoNotFireInsideEditorsAndComboBoxes() {
    auto window = openWindow();
    QVERIFY(window);
    auto* labels = window->findChild<QAction*>("actionShowLabels");
    QVERIFY(labels);
    const bool before = labels->isChecked();
    // Shortcuts act in the active window only.
    QApplication::setActiveWindow(window.get());
    window->activateWindow();
    QVERIFY(QTest::qWaitForWindowActive(window.get()));
    QComboBox* combo = nullptr;  // any combo box on show (the timeline's speed, a panel's...)
    for (QComboBox* candidate : window->findChildren<QComboBox*>()) {
      if (candidate->isVisible() && candidate->isEnabled()) combo = candidate;
    }
    QVERIFY(combo);
    combo->setFocus();
    QTRY_VERIFY(combo->hasFocus());
    QTest::keyClick(combo, Qt::Key_L);
    QCOMPARE(labels->isChecked(), before);
    QSpinBox* spin = window->timeline()->frameSpinBox();
    QVERIFY(spin && spin->isVisible());
    spin->setFocus();
    QTRY_VERIFY(spin->hasFocus());
    QTest::keyClick(spin, Qt::Key_L);
    QCOMPARE(labels->isChecked(), before);
    // In the 3D view the key is the shortcut.
    window->sceneView()->setFocus();
    QTRY_VERIFY(window->sceneView()->hasFocus() ||
                window->sceneView()->isAncestorOf(QApplication::focusWidget()));
    QTest::keyClick(QApplication::focusWidget(), Qt::Key_L);
    QCOMPARE(labels->isChecked(), !before);
  }

  void theMenusHaveNoDuplicatesQuitLastAndListTheShortcuts() {
    auto window = openWindow();
    QVERIFY(window);
    for (QAction* menuAction : window->menuBar()->actions()) {
      QMenu* menu = menuAction->menu();
      QVERIFY(menu);
      QStringList texts;
      for (QAction* action : menu->actions()) {
        if (action->isSeparator()) continue;
        QString text = action->text();
        text.remove('&');
        QVERIFY2(!texts.contains(text), qPrintable(menu->title() + ": " + text + " twice"));
        texts << text;
      }
    }
    auto* file = window->findChild<QMenu*>("menuFile");
    QVERIFY(file);
    QCOMPARE(file->actions().back()->objectName(), QStringLiteral("actionQuit"));
    const QStringList shortcuts = window->keyboardShortcuts();
    QVERIFY2(shortcuts.contains(QStringLiteral("Ctrl+O\tOpen Trial or Project\u2026")),
             qPrintable(shortcuts.join('|')));
    QVERIFY2(shortcuts.contains(QStringLiteral("L\tMarker Labels")),
             qPrintable(shortcuts.join('|')));
    QVERIFY2(shortcuts.contains(QStringLiteral("E\tEnvelope")), qPrintable(shortcuts.join('|')));
    QVERIFY(window->findChild<QAction*>("actionKeyboardShortcuts") != nullptr);
  }

  // Issue 16: the Segment column could not be edited, a marker set could not be saved or loaded,
  // and the status bar ignored the manual associations.
  void markersAreMappedByHandInTheListAndTheMarkerSetGoesOutAndBackIn() {
    auto window = openWindow();
    QVERIFY(window);
    Document* document = window->document();
    QVERIFY(document->markerSet().has_value());
    skelfit::app::MarkerListModel* model = window->markerListModel();
    const QStringList segments = model->segmentChoices();
    QVERIFY(segments.size() > 10);
    QVERIFY(model->flags(model->index(0, skelfit::app::MarkerListModel::kSegmentColumn)) &
            Qt::ItemIsEditable);
    // Two markers put on a segment that is neither's, in one edit.
    QString target;
    for (const QString& segment : segments) {
      if (segment != document->segmentNameOfMarker(0) &&
          segment != document->segmentNameOfMarker(1)) {
        target = segment;
        break;
      }
    }
    const int before = document->undoStack()->count();
    QVERIFY(model->assignSegment({0, 1}, target));
    QCOMPARE(document->undoStack()->count(), before + 1);
    QCOMPARE(document->segmentNameOfMarker(0), target);
    QCOMPARE(document->segmentNameOfMarker(1), target);
    QCOMPARE(model->index(1, skelfit::app::MarkerListModel::kSegmentColumn).data().toString(),
             target);
    QVERIFY2(window->statusBar()->currentMessage().contains("2 by hand"),
             qPrintable(window->statusBar()->currentMessage()));
    QVERIFY(!model->assignSegment({0}, "NoSuchSegment"));
    // Weight and noisy flag, in the same list.
    QVERIFY(model->setData(model->index(0, skelfit::app::MarkerListModel::kWeightColumn), 0.25));
    QCOMPARE(document->weightOfMarker(0), 0.25);
    QVERIFY(model->setData(model->index(1, skelfit::app::MarkerListModel::kNoisyColumn),
                           Qt::Checked, Qt::CheckStateRole));
    QVERIFY(document->isMarkerNoisy(1));
    QVERIFY(!model->setData(model->index(0, skelfit::app::MarkerListModel::kWeightColumn), -1));

    // Export: the marker set as the document uses it.
    const QString file = skelfit::test::guiScratchDirectory("marker-set") + "/mapped.json";
    QString why;
    QVERIFY2(window->exportMarkerSet(file, &why), qPrintable(why));
    const skelfit::MarkerSet exported = skelfit::loadMarkerSet(file.toStdString());
    const auto label = [&](int m) {
      return skelfit::MarkerSet::stripSubject(document->trial()->labels()[m]);
    };
    const skelfit::MarkerSetEntry& first = exported.entries()[exported.find(label(0))];
    QCOMPARE(QString::fromStdString(first.segment), target);
    QCOMPARE(first.weight, 0.25);
    const skelfit::MarkerSetEntry& second = exported.entries()[exported.find(label(1))];
    QCOMPARE(QString::fromStdString(second.segment), target);
    QVERIFY(second.noisy);
    QCOMPARE(exported.size(), document->markerSet()->size());

    // Back to the bundled set, then the exported one in: the same mapping, now from the set.
    for (int i = 0; i < 3; ++i) document->undoStack()->undo();
    QVERIFY(document->associations().empty());
    QVERIFY(document->segmentNameOfMarker(0) != target);
    QVERIFY2(window->applyMarkerSetFile(file, &why), qPrintable(why));
    QCOMPARE(document->segmentNameOfMarker(0), target);
    QCOMPARE(document->segmentNameOfMarker(1), target);
    QCOMPARE(document->weightOfMarker(0), 0.25);
    QVERIFY(!window->assignmentSummary().contains("by hand"));
    QVERIFY2(window->assignmentSummary().contains("by marker set"),
             qPrintable(window->assignmentSummary()));
    QVERIFY(window->findChild<QAction*>("actionImportMarkerSet")->isEnabled());
    QVERIFY(window->findChild<QAction*>("actionExportMarkerSet")->isEnabled());

    // Subject prefixes hidden in the lists on request.
    auto* hide = window->findChild<QAction*>("actionHideSubjectPrefixes");
    QVERIFY(hide);
    hide->setChecked(true);
    QCOMPARE(skelfit::app::LabelDisplay::instance()->label("Bastia:LFHD"), QStringLiteral("LFHD"));
    hide->setChecked(false);
    QCOMPARE(skelfit::app::LabelDisplay::instance()->label("Bastia:LFHD"),
             QStringLiteral("Bastia:LFHD"));
  }

  // An exported marker set keeps its protocol's derived points, but one put on a segment by hand,
  // which it writes as a marker (Plug-in Gait's walk, Nexus's knee centre LFEO on the thigh).
  void anExportedMarkerSetKeepsTheDerivedPointsNotMappedByHand() {
    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(QStringLiteral(SKELFIT_TEST_DATA_DIR) +
                    "/real/plugin-gait/Movement_trial_cut.c3d");
    window.waitForLoad();
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    Document* document = window.document();
    QVERIFY(document->markerSet());
    QCOMPARE(document->markerSet()->name(), std::string("plugin-gait"));
    const int lfeo = document->trial()->markerIndex("LFEO");
    QVERIFY(lfeo >= 0 && document->isDerivedPoint(lfeo));
    QVERIFY(window.markerListModel()->assignSegment({lfeo}, QStringLiteral("LeftUpLeg")));
    const QString file = skelfit::test::guiScratchDirectory("derived") + "/mapped.json";
    QString why;
    QVERIFY2(window.exportMarkerSet(file, &why), qPrintable(why));
    const skelfit::MarkerSet exported = skelfit::loadMarkerSet(file.toStdString());
    QCOMPARE(exported.derivedPoints().size(), document->markerSet()->derivedPoints().size() - 1);
    QVERIFY(!exported.isDerivedPoint("LFEO"));
    QVERIFY(exported.isDerivedPoint("LTIO"));
    QVERIFY(exported.find("LFEO") >= 0);
    QCOMPARE(exported.entries()[exported.find("LFEO")].segment, std::string("LeftUpLeg"));
  }

  // Issue 16: subject prefixes filled the labels. Hidden on request in every list: the Markers
  // and Weights lists and the Plots' marker choices (the same pair stays chosen).
  void subjectPrefixesAreHiddenInEveryList() {
    skelfit::test::StudioTrialOptions prefixed = options_;
    prefixed.labelPrefix = "Bastia:";
    const QString path = skelfit::test::guiScratchDirectory("prefixes") + "/prefixed.c3d";
    skelfit::test::writeStudioTrial(path.toStdString(), prefixed);
    auto window = std::make_unique<MainWindow>();
    window->setInteractive(false);
    window->setRecordsRecentFiles(false);
    window->show();
    QVERIFY(QTest::qWaitForWindowExposed(window.get()));
    window->openFile(path);
    window->waitForLoad();
    const std::string full = window->document()->trial()->labels()[2];
    QVERIFY(full.rfind("Bastia:", 0) == 0);
    const QString bare = QString::fromStdString(full.substr(7));
    auto* hide = window->findChild<QAction*>("actionHideSubjectPrefixes");
    auto* first = window->plotsPanel()->findChild<QComboBox*>("firstMarkerCombo");
    auto* second = window->plotsPanel()->findChild<QComboBox*>("secondMarkerCombo");
    QVERIFY(hide && first && second);
    first->setCurrentIndex(2);
    second->setCurrentIndex(3);
    auto shown = [&] {
      return QStringList{
          window->markerListModel()
              ->index(2, skelfit::app::MarkerListModel::kLabelColumn)
              .data()
              .toString(),
          window->markerWeightsPanel()
              ->model()
              ->index(2, skelfit::app::MarkerWeightsModel::kLabelColumn)
              .data()
              .toString(),
          first->currentText()};
    };
    hide->setChecked(false);
    QCOMPARE(shown(), (QStringList{QString::fromStdString(full), QString::fromStdString(full),
                                   QString::fromStdString(full)}));
    hide->setChecked(true);
    QCOMPARE(shown(), (QStringList{bare, bare, bare}));
    QCOMPARE(second->currentIndex(), 3);
    hide->setChecked(false);
    QCOMPARE(first->currentText(), QString::fromStdString(full));
  }

  // Issue 16, as Nexus and Mokka users expect: the selected marker's gaps one after another, and
  // its X/Y/Z over time in the Plots.
  void gapNavigationAndTheSelectedMarkersCoordinates() {
    auto window = openWindow();
    QVERIFY(window);
    Document* document = window->document();
    auto* next = window->findChild<QAction*>("actionNextGap");
    auto* previous = window->findChild<QAction*>("actionPreviousGap");
    QVERIFY(next && previous);
    QVERIFY(!window->timeline()->goToNextGap());  // no marker selected
    document->setSelectedMarker(options_.gapMarker);
    document->setCurrentFrame(5);
    next->trigger();
    QCOMPARE(document->currentFrame(), options_.gapBegin);
    QVERIFY2(window->statusBar()->currentMessage().contains(
                 QStringLiteral("missing from frame %1").arg(options_.gapBegin)),
             qPrintable(window->statusBar()->currentMessage()));
    next->trigger();  // the only gap: stays, and says so
    QCOMPARE(document->currentFrame(), options_.gapBegin);
    QVERIFY(window->statusBar()->currentMessage().contains("no gap after"));
    document->setCurrentFrame(140);
    previous->trigger();
    QCOMPARE(document->currentFrame(), options_.gapBegin);

    skelfit::app::PlotsPanel* plots = window->plotsPanel();
    plots->setKind(skelfit::app::PlotKind::kMarkerTrajectory);
    const skelfit::app::PlotData& data = plots->data();
    QCOMPARE(data.values.size(), size_t{3});
    const skelfit::MarkerTrial& trial = *document->trial();
    for (int axis = 0; axis < 3; ++axis) {
      QCOMPARE(static_cast<int>(data.values[axis].size()), trial.frameCount());
      QVERIFY(std::isnan(data.values[axis][options_.gapBegin]));
      QCOMPARE(data.values[axis][10], trial.position(10, options_.gapMarker)[axis]);
    }
    QVERIFY(data.names.front().endsWith(".X"));
    document->setSelectedMarker(0);
    QCOMPARE(plots->data().values[0][options_.gapBegin], trial.position(options_.gapBegin, 0)[0]);
  }

  // The Solver's bar and log start afresh with another trial.
  void theSolverLogStartsAfreshWithAnotherTrial() {
    auto window = openWindow();
    QVERIFY(window);
    skelfit::app::SolverPanel* solver = window->solverPanel();
    QString why;
    solver->setStages(skelfit::app::FitStages::kGlobal);
    QVERIFY(!solver->run(&why));  // refused at once (no local fit yet), and logged
    solver->setStages(skelfit::app::FitStages::kLocalAndGlobal);
    QVERIFY(!solver->logText().isEmpty());
    const QString other = skelfit::test::guiScratchDirectory("main-window-other") + "/other.c3d";
    skelfit::test::StudioTrialOptions options = options_;
    options.frames = 60;
    skelfit::test::writeStudioTrial(other.toStdString(), options);
    window->openFile(other);
    window->waitForLoad();
    QVERIFY2(solver->logText().isEmpty(), qPrintable(solver->logText()));
    QCOMPARE(solver->progressBar()->format(), QStringLiteral("Idle"));
  }
};

int main(int argc, char** argv) {
  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioMainWindowTest");
  MainWindowTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_main_window.moc"
