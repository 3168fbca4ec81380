// File > Export > Calibrated Vicon Subject on a project whose marker set was read from a Vicon
// subject (Nick01.vsk, made by `skelfit fit --markerset Nick01.vsk --project`): the studio writes
// the imported subject's structure with the fit put in, as `skelfit fit --vsk` does, not a VSK
// built from the humanoid skeleton. A project on a bundled marker set still gets the built one.

#include <QAction>
#include <QApplication>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QSignalSpy>
#include <QStatusBar>
#include <QtTest>
#include <cmath>
#include <filesystem>
#include <string>

#include "GuiTestSupport.h"
#include "TestSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/TrialLoader.h"
#include "skelfit/app/jobs/Exporter.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/core/Vicon.h"

using skelfit::app::MainWindow;

namespace {

bool hasSegment(const skelfit::ViconSubject& subject, const char* name) {
  return subject.findSegment(name) >= 0;
}

}  // namespace

class ViconExportTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString projectPath_;
  QString cliVsk_;

  // Opens the project and exports the calibrated subject to `vsk`.
  void openAndExport(const QString& project, const QString& vsk, MainWindow* window) {
    window->setInteractive(false);
    window->setRecordsRecentFiles(false);
    window->resize(1200, 800);
    window->show();
    QSignalSpy finished(window, &MainWindow::loadFinished);
    window->openFile(project);
    window->waitForLoad();
    QVERIFY2(finished.count() == 1 && finished.front().at(0).toBool(),
             qPrintable(finished.front().at(1).toString()));
    QVERIFY(window->document()->fitSolution() != nullptr);
    skelfit::app::Exporter* exporter = window->exporter();
    QVERIFY(exporter->vskAction()->isEnabled());
    QString why;
    QVERIFY2(exporter->exportVsk(vsk, &why), qPrintable(why));
  }

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("vicon-export");
    projectPath_ = directory_ + "/nick.skelfit";
    cliVsk_ = directory_ + "/cli.vsk";
    const skelfit::test::CommandResult fit = skelfit::test::runSkelfit(
        {"fit", skelfit::test::testDataFile("vicon/nick_freeform_001.c3d").string(), "--template",
         "humanoid", "--markerset", skelfit::test::testDataFile("vicon/Nick01.vsk").string(),
         "--project", projectPath_.toStdString(), "--vsk", cliVsk_.toStdString(), "--out",
         (directory_ + "/fit").toStdString()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());
  }

  void exportKeepsTheImportedSubjectsStructure() {
    MainWindow window;
    const QString vsk = directory_ + "/studio.vsk";
    openAndExport(projectPath_, vsk, &window);
    if (QTest::currentTestFailed()) return;
    const skelfit::ViconSubject subject = skelfit::readViconSubject(vsk.toStdString());
    // Nick01's own structure: its 30 segments under their Vicon names (LeftToe and the end
    // sites, which the humanoid has not), its 53 markers and 73 sticks.
    QCOMPARE(static_cast<int>(subject.segments.size()), 30);
    QCOMPARE(static_cast<int>(subject.markers.size()), 53);
    QCOMPARE(static_cast<int>(subject.sticks.size()), 73);
    for (const char* name : {"LeftToe", "L_Toe_End", "Head_End", "LeftHandThumb"}) {
      QVERIFY2(hasSegment(subject, name), name);
    }
    // Nick01's parameters carry the fit: the knee's fitted offset, its component along the thigh
    // in UpperLegLength and the one along the knee's axis in a new parameter (LeftLeg_X); the one
    // across both, the thigh frame's gauge, is 0 and stays the file's literal.
    const skelfit::SkeletonTemplate& fitted = window.document()->fitSolution()->skeleton();
    const skelfit::Articulation& knee = fitted.articulation(fitted.find("LeftLeg"));
    const Eigen::Vector3d thigh = knee.lengthScale * knee.restTranslation;
    QVERIFY2(std::abs(subject.parameters.value("UpperLegLength", "") + thigh.y()) < 0.01,
             qPrintable(QString::number(thigh.y())));
    QVERIFY2(std::abs(subject.parameters.value("LeftLeg_X", "") - thigh.x()) < 0.01,
             qPrintable(QString::number(thigh.x())));
    QCOMPARE(thigh.z(), 0.0);
    QVERIFY(subject.parameters.find("LeftLeg_Z") == nullptr);
    // The same subject as the command line's --vsk wrote from the same fit.
    const skelfit::ViconSubject cli = skelfit::readViconSubject(cliVsk_.toStdString());
    QCOMPARE(cli.segments.size(), subject.segments.size());
    for (size_t i = 0; i < cli.segments.size(); ++i) {
      QCOMPARE(subject.segments[i].name, cli.segments[i].name);
      QVERIFY2((subject.segments[i].position - cli.segments[i].position).norm() < 0.01,
               cli.segments[i].name.c_str());
    }
    for (size_t i = 0; i < cli.markers.size(); ++i) {
      QCOMPARE(subject.markers[i].label, cli.markers[i].label);
      QVERIFY2((subject.markers[i].position - cli.markers[i].position).norm() < 0.01,
               cli.markers[i].label.c_str());
    }
  }

  void openingATrialBesideItsSubjectsVskSaysSo() {
    // Vicon keeps Nick01.vsk with the trials of subject Nick01: the studio says so on opening, as
    // `skelfit fit` advises it; the same trial alone in a folder gets no such word.
    const QString trial = QString::fromStdString(
        skelfit::test::testDataFile("vicon/nick_freeform_001.c3d").string());
    const skelfit::app::LoadedTrial beside = skelfit::app::loadTrialFile(trial);
    QVERIFY2(beside.ok(), qPrintable(beside.error));
    QCOMPARE(beside.subjectFile, QString::fromStdString(
                                     skelfit::test::testDataFile("vicon/Nick01.vsk").string()));
    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    window.openFile(trial);
    window.waitForLoad();
    const QString message = window.statusBar()->currentMessage();
    QVERIFY2(message.contains("its subject's Vicon calibration Nick01.vsk is beside it: File > "
                              "Import Marker Set to fit with its markers"),
             qPrintable(message));

    const QString alone = directory_ + "/alone";
    QDir(alone).mkpath(".");
    QFile::remove(alone + "/nick_freeform_001.c3d");
    QVERIFY(QFile::copy(trial, alone + "/nick_freeform_001.c3d"));
    const skelfit::app::LoadedTrial copy = skelfit::app::loadTrialFile(alone + "/nick_freeform_001.c3d");
    QVERIFY2(copy.ok(), qPrintable(copy.error));
    QVERIFY(copy.subjectFile.isEmpty());
    QVERIFY(copy.markerSet.has_value());
  }

  void importingAVskRecordsItAsTheMarkerSetsSource() {
    // File > Import Marker Set with a VSK on a trial opened alone: the record keeps the file as
    // the marker set's origin (what Export > Calibrated Vicon Subject takes the structure from)
    // while the set is in use, and drops it when the import is undone.
    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(QString::fromStdString(
        skelfit::test::testDataFile("vicon/nick_freeform_001.c3d").string()));
    window.waitForLoad();
    QVERIFY(finished.count() == 1 && finished.front().at(0).toBool());
    const std::filesystem::path vsk = skelfit::test::testDataFile("vicon/Nick01.vsk");
    QString why;
    QVERIFY2(window.applyMarkerSetFile(QString::fromStdString(vsk.string()), &why),
             qPrintable(why));
    skelfit::app::Document* document = window.document();
    QVERIFY(document->markerSet().has_value());
    auto record = document->projectForSaving().markerSet;
    QVERIFY(record.has_value());
    QCOMPARE(static_cast<int>(record->origin), static_cast<int>(skelfit::ResourceOrigin::kFile));
    QCOMPARE(QString::fromStdString(record->file.string()),
             QString::fromStdString(std::filesystem::absolute(vsk).string()));
    QCOMPARE(record->value.name(), document->markerSet()->name());
    document->undoStack()->undo();
    record = document->projectForSaving().markerSet;
    QVERIFY(!record || record->origin != skelfit::ResourceOrigin::kFile ||
            record->file != std::filesystem::absolute(vsk));
  }

  void exportFailsNamingASubjectThatCannotBeReadAnyMore() {
    // The project refers to its subject by path; a copy of the project beside a broken copy of
    // the subject.
    const QString copyDirectory = directory_ + "/moved";
    QDir(copyDirectory).mkpath(".");
    const QString vskCopy = copyDirectory + "/Nick01.vsk";
    QFile::remove(vskCopy);
    QVERIFY(QFile::copy(QString::fromStdString(
                            skelfit::test::testDataFile("vicon/Nick01.vsk").string()),
                        vskCopy));
    const QString project = copyDirectory + "/nick.skelfit";
    const skelfit::test::CommandResult fit = skelfit::test::runSkelfit(
        {"fit", skelfit::test::testDataFile("vicon/nick_freeform_001.c3d").string(), "--template",
         "humanoid", "--markerset", vskCopy.toStdString(), "--project", project.toStdString(),
         "--out", (copyDirectory + "/fit").toStdString()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());
    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    window.show();
    window.openFile(project);
    window.waitForLoad();
    QVERIFY(window.document()->fitSolution() != nullptr);
    QFile broken(vskCopy);
    QVERIFY(broken.open(QIODevice::WriteOnly | QIODevice::Truncate));
    broken.write("<KinematicModel><Skeleton>");
    broken.close();
    const QString vsk = copyDirectory + "/studio.vsk";
    QString why;
    QVERIFY(!window.exporter()->exportVsk(vsk, &why));
    QVERIFY2(why.startsWith(vsk + ": the subject the fit's template or marker set was read from: " +
                            vskCopy + ": line 1: not well-formed XML"),
             qPrintable(why));
    QVERIFY(!QFileInfo::exists(vsk));
  }
};

int main(int argc, char** argv) {
  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioViconExportTest");
  ViconExportTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_vicon_export.moc"
