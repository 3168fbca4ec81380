// Opening a SkelFit project (`.skelfit`) made by `skelfit fit --project`: the studio reads its gym
// trial, poses the fitted skeleton in every frame and draws it over the markers, following the
// timeline, its sliding markers on their circles. A project whose gym trial moved away fails,
// naming the project.

#include <QApplication>
#include <QDir>
#include <QFileInfo>
#include <QImage>
#include <QProcess>
#include <QSignalSpy>
#include <QStatusBar>
#include <QtTest>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "GuiTestSupport.h"
#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/TrialLoader.h"
#include "skelfit/app/jobs/EnvelopeBuilder.h"
#include "skelfit/app/jobs/Exporter.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/panels/EnvelopeToolBar.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/panels/PlotsPanel.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/core/Vicon.h"

using skelfit::app::MainWindow;

namespace {

struct Run {
  int exitCode = -1;
  QString standardError;
};

Run runStudio(const QStringList& arguments) {
  QProcess process;
  process.start(QStringLiteral(SKELFIT_STUDIO_PATH), arguments);
  Run run;
  if (!process.waitForFinished(120000)) {
    process.kill();
    process.waitForFinished();
    run.standardError = "timed out";
    return run;
  }
  run.exitCode = process.exitStatus() == QProcess::NormalExit ? process.exitCode() : -1;
  run.standardError = QString::fromLocal8Bit(process.readAllStandardError());
  return run;
}

// Inside the 3D view (the marker dock is on the left, the timeline at the bottom).
QRect viewInterior(const QImage& image) {
  return QRect(image.width() * 35 / 100, image.height() * 12 / 100, image.width() * 60 / 100,
               image.height() * 65 / 100);
}

int colouredPixels(const QImage& image) {
  const auto counts = skelfit::test::segmentColouredPixels(image, viewInterior(image));
  int total = 0;
  for (int count : counts) total += count;
  return total;
}

// Pixels of the view in the envelope's skin tone (viz::MeshActor's colour, 0.86 / 0.72 / 0.62,
// hue 24 degrees, saturation 28 %, shaded): no marker, bone, label or floor colour is as pale an
// orange.
int skinPixels(const QImage& image) {
  const QRect area = viewInterior(image);
  int count = 0;
  for (int y = area.top(); y <= area.bottom(); ++y) {
    for (int x = area.left(); x <= area.right(); ++x) {
      const QColor pixel = image.pixelColor(x, y);
      const int hue = pixel.hsvHue();
      if (hue >= 10 && hue <= 40 && pixel.hsvSaturation() >= 35 &&
          pixel.hsvSaturation() <= 130 && pixel.value() > 50) {
        ++count;
      }
    }
  }
  return count;
}

}  // namespace

class ProjectTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString gymPath_;
  QString projectPath_;
  skelfit::test::GymTrial gym_;

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("project");
    QDir(directory_).mkpath("data");
    gymPath_ = directory_ + "/data/gym.c3d";
    projectPath_ = directory_ + "/actor.skelfit";
    skelfit::test::GymOptions options;
    options.seed = 23;
    options.durationSeconds = 8.0;
    options.noiseMm = 0.5;
    gym_ = skelfit::test::generateGym(options);
    skelfit::writeC3d(gym_.trial, gymPath_.toStdString());
    const skelfit::test::CommandResult fit = skelfit::test::runSkelfit(
        {"fit", gymPath_.toStdString(), "--project", projectPath_.toStdString(), "--out",
         (directory_ + "/fit").toStdString()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());
    QVERIFY(QFileInfo::exists(projectPath_));
  }

  void theWindowPosesTheFittedSkeletonInEveryFrame() {
    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    window.resize(1200, 800);
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(projectPath_);
    window.waitForLoad();
    QCOMPARE(finished.count(), 1);
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));

    skelfit::app::Document* document = window.document();
    QVERIFY(document->hasTrial());
    QCOMPARE(document->frameCount(), gym_.trial.frameCount());
    QVERIFY2(window.windowTitle().contains("actor.skelfit"), qPrintable(window.windowTitle()));
    const QString status = window.statusBar()->currentMessage();
    QVERIFY2(
        status.contains(QStringLiteral("posed in %1 of %1 frames").arg(gym_.trial.frameCount())),
        qPrintable(status));
    QVERIFY(window.sceneView()->skeletonBoneCount() > 10);
    // The project's results are the document's, for saving.
    QVERIFY(document->results().has_value());
    QCOMPARE(QString::fromStdString(document->results()->stage), QStringLiteral("global"));
    QVERIFY(document->results()->bones.size() > 10);
    QVERIFY(!document->isModified());

    // The posed joints are where the actor's joints were.
    const auto motion = document->skeletonMotion();
    QVERIFY(motion != nullptr);
    for (int frame : {0, 100, gym_.trial.frameCount() - 1}) {
      const std::vector<Eigen::Vector3d> joints = document->skeletonJoints(frame);
      const auto& truth = gym_.truth.joints[static_cast<size_t>(frame)];
      QCOMPARE(joints.size(), truth.size());
      std::vector<double> errors;
      for (size_t j = 0; j < joints.size(); ++j) errors.push_back((joints[j] - truth[j]).norm());
      std::sort(errors.begin(), errors.end());
      const double median = errors[errors.size() / 2];
      QVERIFY2(
          median < 30.0,
          qPrintable(QStringLiteral("frame %1: median joint error %2 mm").arg(frame).arg(median)));
    }

    // The skeleton follows the timeline.
    document->setCurrentFrame(100);
    window.sceneView()->renderNow();
    QVERIFY(window.sceneView()->skeletonBoneCount() > 10);

    // Opening a trial alone removes the skeleton and the project from the title.
    window.openFile(gymPath_);
    window.waitForLoad();
    QCOMPARE(window.sceneView()->skeletonBoneCount(), 0);
    QVERIFY(document->skeletonMotion() == nullptr);
    QVERIFY2(window.windowTitle().contains("gym.c3d"), qPrintable(window.windowTitle()));
  }

  // Issue 16: after reopening a project every export and the envelope were greyed out and the
  // plots asked for a fit. The saved fit is live again: the motion is solved as `skelfit solve`
  // solves the gym, so the BVH is the same file, byte for byte.
  void aReopenedProjectExportsAndPlotsItsSavedFit() {
    const std::string solved = (directory_ + "/solved").toStdString();
    const skelfit::test::CommandResult solve = skelfit::test::runSkelfit(
        {"solve", "--project", projectPath_.toStdString(), "gym", "--out", solved});
    QVERIFY2(solve.exitCode == 0, solve.standardError.c_str());

    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    window.resize(1200, 800);
    window.show();
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(projectPath_);
    window.waitForLoad();
    QVERIFY2(finished.count() == 1 && finished.front().at(0).toBool(),
             qPrintable(finished.front().at(1).toString()));
    skelfit::app::Document* document = window.document();
    QVERIFY(document->fitSolution() != nullptr);
    QVERIFY(document->fitSolution()->restored);
    QVERIFY(document->fitSolution()->global.has_value());
    QVERIFY(document->skeletonMotion() == document->fitSolution()->motion);
    QVERIFY(!document->isModified());

    skelfit::app::Exporter* exporter = window.exporter();
    QVERIFY(exporter->bvhAction()->isEnabled());
    QVERIFY(exporter->fittedC3dAction()->isEnabled());
    // The dialogs start in the project's folder, named after the actor and the trial.
    const QString actor = QString::fromStdString(document->projectRecord().actor);
    const QString expectedName = actor.isEmpty() || actor == "gym" ? QStringLiteral("gym.bvh")
                                                                   : actor + "_gym.bvh";
    QCOMPARE(exporter->suggestedPath("bvh"), directory_ + "/" + expectedName);

    const QString bvh = directory_ + "/reopened.bvh";
    QString why;
    QVERIFY2(exporter->exportBvh(bvh, skelfit::BvhUnits::kCentimetres, std::nullopt, &why),
             qPrintable(why));
    QFile ours(bvh), theirs(QString::fromStdString(solved + "/gym/skeleton.bvh"));
    QVERIFY(ours.open(QIODevice::ReadOnly) && theirs.open(QIODevice::ReadOnly));
    const QByteArray ourBytes = ours.readAll();
    QVERIFY(ourBytes.size() > 10000);
    QVERIFY2(ourBytes == theirs.readAll(), "the BVH differs from skelfit solve's");

    const QString c3d = directory_ + "/reopened.c3d";
    QVERIFY2(exporter->exportFittedC3d(c3d, &why), qPrintable(why));
    const skelfit::MarkerTrial fitted = skelfit::readTrial(c3d.toStdString());
    QCOMPARE(fitted.frameCount(), gym_.trial.frameCount());
    const int joints = document->fitSolution()->skeleton().articulationCount();
    QCOMPARE(fitted.markerCount(),
             joints + static_cast<int>(document->fitSolution()->markers.size()));
    QVERIFY(document->fitSolution()->markers.size() > 30);

    // The calibrated subject as a VSK: reading it back gives the fitted bones and markers.
    QVERIFY(exporter->vskAction()->isEnabled());
    const QString vsk = directory_ + "/reopened.vsk";
    QVERIFY2(exporter->exportVsk(vsk, &why), qPrintable(why));
    const skelfit::ViconSubject subject = skelfit::readViconSubject(vsk.toStdString());
    const skelfit::SkeletonTemplate back = skelfit::viconTemplate(subject);
    const skelfit::SkeletonTemplate& fittedSkeleton = document->fitSolution()->skeleton();
    for (const char* joint : {"LeftLeg", "RightFoot", "LeftForeArm", "RightHand"}) {
      const skelfit::Articulation& a = fittedSkeleton.articulation(fittedSkeleton.find(joint));
      QVERIFY(back.find(joint) >= 0);
      QVERIFY2(std::abs(back.articulation(back.find(joint)).restTranslation.norm() -
                        a.lengthScale * a.restTranslation.norm()) < 0.01,
               joint);
    }
    QCOMPARE(static_cast<int>(subject.markers.size()),
             static_cast<int>(document->fitSolution()->markers.size()));

    // The residual plot has a value in every frame, near the saved residual.
    skelfit::app::PlotsPanel* plots = window.plotsPanel();
    plots->setKind(skelfit::app::PlotKind::kResidual);
    QCOMPARE(plots->data().values.size(), size_t{1});
    const std::vector<double>& residuals = plots->data().values.front();
    QCOMPARE(static_cast<int>(residuals.size()), gym_.trial.frameCount());
    double sum = 0.0;
    for (double value : residuals) {
      QVERIFY(std::isfinite(value));
      sum += value * value;
    }
    const double rms = std::sqrt(sum / static_cast<double>(residuals.size()));
    const double saved = document->results()->residualRms;
    qInfo().noquote() << QStringLiteral("residual RMS %1 mm reposed, %2 mm saved")
                             .arg(rms, 0, 'f', 3)
                             .arg(saved, 0, 'f', 3);
    QVERIFY2(std::abs(rms - saved) < 0.25 * saved, qPrintable(QString::number(rms)));

    // The envelope is built over the saved skeleton, and its exports follow.
    skelfit::app::EnvelopeToolBar* envelope = window.envelopeToolBar();
    envelope->builder()->waitForFinished();
    if (!document->envelope()) {
      QVERIFY(envelope->buildAction()->isEnabled());
      envelope->buildAction()->trigger();
      envelope->builder()->waitForFinished();
    }
    QVERIFY(document->envelope() != nullptr);
    QVERIFY(exporter->envelopeMeshAction()->isEnabled());
    QVERIFY(exporter->gltfAction()->isEnabled());
    QVERIFY2(exporter->exportGltf(directory_ + "/reopened.glb", &why), qPrintable(why));
    QVERIFY(QFileInfo(directory_ + "/reopened.glb").size() > 10000);
  }

  void theScreenshotShowsTheSkeletonAndItsEnvelope() {
    const QString withProject = directory_ + "/project.png";
    const Run run = runStudio(
        {projectPath_, "--screenshot", withProject, "--frame", "100", "--no-envelope"});
    QVERIFY2(run.exitCode == 0, qPrintable(run.standardError));
    const QString trialOnly = directory_ + "/trial.png";
    const Run trialRun = runStudio({gymPath_, "--screenshot", trialOnly, "--frame", "100"});
    QVERIFY2(trialRun.exitCode == 0, qPrintable(trialRun.standardError));
    const QImage project(withProject), trial(trialOnly);
    QVERIFY(!project.isNull() && !trial.isNull());
    QCOMPARE(project.size(), trial.size());
    // The markers are drawn in both; the joints and bones, in the same segment colours, add to
    // the project's picture.
    const int withSkeleton = colouredPixels(project);
    const int markersOnly = colouredPixels(trial);
    const QString summary = QStringLiteral("coloured %1 with the skeleton, %2 without")
                                .arg(withSkeleton)
                                .arg(markersOnly);
    qInfo().noquote() << summary;
    QVERIFY2(withSkeleton > markersOnly + 1000, qPrintable(summary));

    // By default the envelope, which the window builds in the background once the project is
    // open, is in the picture too: the screenshot waits for it (taken at once, it had none).
    const QString withEnvelope = directory_ + "/envelope.png";
    const Run envelopeRun =
        runStudio({projectPath_, "--screenshot", withEnvelope, "--frame", "100"});
    QVERIFY2(envelopeRun.exitCode == 0, qPrintable(envelopeRun.standardError));
    const QImage envelope(withEnvelope);
    QVERIFY(!envelope.isNull());
    const int skin = skinPixels(envelope), skinWithout = skinPixels(project),
              skinTrial = skinPixels(trial);
    const QString skinSummary = QStringLiteral(
                                    "skin-coloured %1 with the envelope, %2 with --no-envelope, "
                                    "%3 for the trial alone")
                                    .arg(skin)
                                    .arg(skinWithout)
                                    .arg(skinTrial);
    qInfo().noquote() << skinSummary;
    QVERIFY2(skin > skinWithout + 5000 && skin > skinTrial + 5000, qPrintable(skinSummary));
  }

  void aProjectWhoseGymMovedFailsNamingTheProject() {
    const QString moved = directory_ + "/moved";
    QDir(moved).mkpath("data");
    const QString project = moved + "/actor.skelfit";
    QVERIFY(QFile::copy(gymPath_, moved + "/data/gym.c3d"));
    const skelfit::test::CommandResult fit =
        skelfit::test::runSkelfit({"fit", (moved + "/data/gym.c3d").toStdString(), "--project",
                                   project.toStdString(), "--out", (moved + "/fit").toStdString()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());
    QVERIFY(QDir(moved).rename("data", "elsewhere"));

    const QString output = moved + "/never.png";
    const Run run = runStudio({project, "--screenshot", output});
    QCOMPARE(run.exitCode, 2);
    QVERIFY2(run.standardError.contains(project) && run.standardError.contains("gym"),
             qPrintable(run.standardError));
    QVERIFY(!QFileInfo::exists(output));

    MainWindow window;
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    QSignalSpy finished(&window, &MainWindow::loadFinished);
    window.openFile(project);
    window.waitForLoad();
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    QVERIFY(finished.front().at(1).toString().contains(project));
    QVERIFY(!window.document()->hasTrial());
  }

  void aSlidingActorsMarkersSlideOnTheProjectsCircles() {
    // Limb markers sliding up to 10 degrees around their bones, fitted with circles: the studio
    // poses the skeleton with those markers on their circles, nearer the actor's joints than
    // with the same skeleton's markers held at the circles' rest points (measured: 3.65 mm
    // against 4.77 mm mean limb joint error).
    const QString sliding = directory_ + "/sliding";
    QDir(sliding).mkpath(".");
    skelfit::test::GymOptions options;
    options.seed = 12;
    options.durationSeconds = 10.0;
    options.noiseMm = 0.3;
    options.slideDegrees = 10.0;
    const skelfit::test::GymTrial gym = skelfit::test::generateGym(options);
    const std::string gymPath = (sliding + "/gym.c3d").toStdString();
    const std::string project = (sliding + "/actor.skelfit").toStdString();
    skelfit::writeC3d(gym.trial, gymPath);
    const skelfit::test::CommandResult fit =
        skelfit::test::runSkelfit({"fit", gymPath, "--sliding-markers", "noisy", "--project",
                                   project, "--out", (sliding + "/fit").toStdString()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());
    const skelfit::Project saved = skelfit::loadProject(project);
    QVERIFY(saved.results && saved.results->skeleton);
    skelfit::SkeletonTemplate fixed = *saved.results->skeleton;
    int circles = 0;
    for (int i = 0; i < fixed.articulationCount(); ++i) {
      for (skelfit::MarkerAttachment& marker : fixed.articulation(i).markers) {
        circles += marker.circle.has_value();
        marker.circle.reset();
      }
    }
    QCOMPARE(circles, 8);
    // Mean over frames and the limb joints of the distance to the actor's joints (mm).
    auto meanError = [&](const skelfit::app::SkeletonMotion& motion) {
      double sum = 0.0;
      int count = 0;
      for (const char* name : {"LeftLeg", "RightLeg", "LeftFoot", "RightFoot", "LeftForeArm",
                               "RightForeArm", "LeftHand", "RightHand"}) {
        const int j = fixed.find(name);
        for (size_t f = 0; f < motion.joints.size(); ++f) {
          if (!motion.joints[f][j].allFinite()) continue;
          sum += (motion.joints[f][j] - gym.truth.joints[f][j]).norm();
          ++count;
        }
      }
      return count > 0 ? sum / count : 1e9;
    };
    const skelfit::app::SkeletonMotion onCircles =
        skelfit::app::poseSkeleton(*saved.results->skeleton, gym.trial);
    const skelfit::app::SkeletonMotion heldFixed = skelfit::app::poseSkeleton(fixed, gym.trial);
    QCOMPARE(onCircles.posedFrames, gym.trial.frameCount());
    const double circleError = meanError(onCircles), fixedError = meanError(heldFixed);
    const QString summary = QStringLiteral("mean limb joint error %1 mm on circles, %2 mm fixed")
                                .arg(circleError, 0, 'f', 2)
                                .arg(fixedError, 0, 'f', 2);
    qInfo().noquote() << summary;
    QVERIFY2(circleError < fixedError - 0.5, qPrintable(summary));
  }
};

int main(int argc, char** argv) {
  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioProjectTest");
  ProjectTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_project.moc"
