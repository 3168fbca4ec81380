// The studio's main window: loading trials, the timeline, playback, selection, camera presets.
// Runs against an X server (xvfb-run) so that the 3D view really renders.

#include <QApplication>
#include <QLabel>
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

  void aYUpTrcWithForeignLabelsOpensUnassignedAndYUp() {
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
    QCOMPARE(window.document()->assignedMarkerCount(), 0);
    QVERIFY(window.sceneView()->drawnMarkerCount() > 30);
  }

  void aRealFileWithDuplicateLabelsIsRefusedByName() {
    MainWindow window;
    window.setInteractive(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(QStringLiteral(SKELFIT_TEST_DATA_DIR) +
                    "/c3d/kineticstoolkit/duplicate_labels.c3d");
    window.waitForLoad();
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    const QString message = finished.front().at(1).toString();
    QVERIFY2(message.contains("duplicate_labels.c3d") && message.contains("duplicate"),
             qPrintable(message));
    QVERIFY(!window.document()->hasTrial());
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
