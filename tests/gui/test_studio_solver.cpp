// The studio's fitting: the solver panel runs the local and global stages on a generated gym off
// the GUI thread (its results are those of the stages run directly; Cancel leaves the document
// as it was), the plots show the document's series and follow the timeline, File > Export writes
// files the readers read back, and the envelope is built, skinned to the motion and drawn.

#include <QAction>
#include <QApplication>
#include <QDockWidget>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QImage>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>
#include <QTableWidget>
#include <QTimer>
#include <QtTest>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/FitQuality.h"
#include "skelfit/app/document/SolverSettings.h"
#include "skelfit/app/jobs/EnvelopeBuilder.h"
#include "skelfit/app/panels/EnvelopeToolBar.h"
#include "skelfit/app/jobs/Exporter.h"
#include "skelfit/app/jobs/FitRunner.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/solver/Faults.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/panels/PlotsPanel.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/panels/SolverPanel.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/solver/FitResults.h"

using skelfit::app::Document;
using skelfit::app::FitSolution;
using skelfit::app::FitStages;
using skelfit::app::MainWindow;
using skelfit::app::PlotKind;
using skelfit::app::SolverPanel;

namespace {

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// Intervals between the ticks of a 10 ms timer on the GUI thread while something runs.
class TickRecorder {
 public:
  TickRecorder() {
    timer_.setInterval(10);
    QObject::connect(&timer_, &QTimer::timeout, [this] {
      const qint64 now = clock_.nsecsElapsed();
      if (last_ >= 0) {
        gaps_.push_back((now - last_) / 1e6);
        if (gaps_.back() >= maxGap_) {
          maxGap_ = gaps_.back();
          maxGapEnd_ = now / 1e6;
        }
      }
      last_ = now;
    });
    clock_.start();
    timer_.start();
  }
  void stop() { timer_.stop(); }
  const std::vector<double>& gapsMs() const { return gaps_; }
  /// When the longest interval ended, ms after the recorder started.
  double longestGapEndMs() const { return maxGapEnd_; }

 private:
  QTimer timer_;
  QElapsedTimer clock_;
  qint64 last_ = -1;
  std::vector<double> gaps_;
  double maxGap_ = 0.0;
  double maxGapEnd_ = 0.0;
};

// Reads the vertices and triangles of an OBJ file written by envelope::writeMesh.
bool readObj(const QString& path, std::vector<Eigen::Vector3f>* vertices,
             std::vector<std::array<int, 3>>* triangles) {
  std::ifstream in(path.toStdString());
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string tag;
    fields >> tag;
    if (tag == "v") {
      Eigen::Vector3f v;
      fields >> v.x() >> v.y() >> v.z();
      vertices->push_back(v);
    } else if (tag == "f") {
      std::array<int, 3> t{};
      for (int& corner : t) {
        std::string token;
        fields >> token;
        corner = std::stoi(token.substr(0, token.find('/'))) - 1;
      }
      triangles->push_back(t);
    }
  }
  return true;
}

// Pixels of an image near a colour (each channel within 40).
int pixelsNear(const QImage& image, const QColor& colour) {
  int count = 0;
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const QColor pixel = image.pixelColor(x, y);
      if (std::abs(pixel.red() - colour.red()) < 40 &&
          std::abs(pixel.green() - colour.green()) < 40 &&
          std::abs(pixel.blue() - colour.blue()) < 40) {
        ++count;
      }
    }
  }
  return count;
}

}  // namespace

class SolverTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString gymPath_;
  skelfit::test::GymTrial gym_;
  std::unique_ptr<MainWindow> window_;

  Document* document() const { return window_->document(); }
  SolverPanel* panel() const { return window_->solverPanel(); }

  // The value a results table shows in a row named `name` (NaN when absent).
  static double tableValue(QTableWidget* table, const QString& name, int column) {
    for (int row = 0; row < table->rowCount(); ++row) {
      if (table->item(row, 0)->text() == name) {
        return table->item(row, column)->data(Qt::UserRole).toDouble();
      }
    }
    return std::nan("");
  }

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("solver");
    gymPath_ = directory_ + "/gym.c3d";
    gym_ = skelfit::test::writeStudioGym(gymPath_.toStdString());
    window_ = std::make_unique<MainWindow>();
    window_->setInteractive(false);
    window_->setRecordsRecentFiles(false);
    window_->resize(1400, 900);
    window_->show();
    QVERIFY(QTest::qWaitForWindowExposed(window_.get()));
    QSignalSpy loaded(window_.get(), &MainWindow::loadFinished);
    window_->openFile(gymPath_);
    window_->waitForLoad();
    QCOMPARE(loaded.count(), 1);
    QVERIFY2(loaded.front().at(0).toBool(), qPrintable(loaded.front().at(1).toString()));
    QVERIFY(document()->skeletonTemplate().has_value());
    QVERIFY(document()->markerSet().has_value());
  }

  void nothingIsExportableBeforeAFit() {
    skelfit::app::Exporter* exporter = window_->exporter();
    QVERIFY(!exporter->bvhAction()->isEnabled());
    QVERIFY(!exporter->fittedC3dAction()->isEnabled());
    QVERIFY(!exporter->envelopeMeshAction()->isEnabled());
    QVERIFY(!exporter->gltfAction()->isEnabled());
    QString why;
    QVERIFY(!exporter->exportBvh(directory_ + "/early.bvh", skelfit::BvhUnits::kCentimetres,
                                 std::nullopt, &why));
    QVERIFY2(why.contains(directory_ + "/early.bvh"), qPrintable(why));
    QVERIFY(!QFileInfo::exists(directory_ + "/early.bvh"));
    // The global stage alone needs a local fit first.
    panel()->setStages(FitStages::kGlobal);
    QVERIFY(!panel()->runButton()->isEnabled());
    QVERIFY(!panel()->run(&why));
    QVERIFY2(why.contains("local"), qPrintable(why));
  }

  void cancelStopsTheFitAndLeavesTheDocumentUnchanged() {
    panel()->setStages(FitStages::kLocalAndGlobal);
    QSignalSpy finished(panel(), &SolverPanel::fitFinished);
    QElapsedTimer clock;
    clock.start();
    QVERIFY(panel()->run());
    QVERIFY(panel()->isRunning());
    QVERIFY(panel()->cancelButton()->isEnabled());
    QVERIFY(!panel()->runButton()->isEnabled());
    // Cancel once the fit is under way.
    QTRY_VERIFY_WITH_TIMEOUT(panel()->progressBar()->value() > 0 || !panel()->isRunning(), 60000);
    const qint64 cancelledAt = clock.elapsed();
    QTest::mouseClick(panel()->cancelButton(), Qt::LeftButton);
    panel()->waitForFinished();
    const qint64 stoppedAt = clock.elapsed();
    std::printf("cancel: the fit stopped %lld ms after Cancel (asked %lld ms after the start)\n",
                static_cast<long long>(stoppedAt - cancelledAt),
                static_cast<long long>(cancelledAt));
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    QCOMPARE(finished.front().at(1).toString(), QStringLiteral("cancelled"));
    QVERIFY(document()->fitSolution() == nullptr);
    QVERIFY(!document()->results().has_value());
    QVERIFY(document()->skeletonMotion() == nullptr);
    QVERIFY(!document()->isModified());
    QCOMPARE(panel()->bonesTable()->rowCount(), 0);
    QVERIFY(panel()->logText().contains("Cancelled"));
    QVERIFY(panel()->runButton()->isEnabled());
  }

  void theSolverPanelShowsWhatTheStagesGiveWhenRunDirectly() {
    panel()->setStages(FitStages::kLocalAndGlobal);
    QSignalSpy finished(panel(), &SolverPanel::fitFinished);
    QSignalSpy progress(panel()->progressBar(), &QProgressBar::valueChanged);
    QElapsedTimer clock;
    clock.start();
    TickRecorder ticks;
    QVERIFY(panel()->run());
    // Wait in the event loop, as the application does.
    QVERIFY(finished.wait(300000));
    ticks.stop();
    const double seconds = clock.elapsed() / 1000.0;
    QCOMPARE(finished.count(), 1);
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    QVERIFY(progress.count() > 3);
    const std::vector<double>& gaps = ticks.gapsMs();
    std::printf(
        "solve: local + global on %d frames x %d markers in %.2f s; GUI timer (10 ms) "
        "ticked %zu times, interval median %.1f ms, max %.1f ms (ending %.0f ms after "
        "the start)\n",
        gym_.trial.frameCount(), gym_.trial.markerCount(), seconds, gaps.size(), median(gaps),
        gaps.empty() ? 0.0 : *std::max_element(gaps.begin(), gaps.end()), ticks.longestGapEndMs());
    // The event loop kept running while the fit ran (a fit on the GUI thread would give no tick
    // at all until it is done).
    QVERIFY(gaps.size() >= static_cast<size_t>(seconds * 100 / 10));

    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    QVERIFY(fit != nullptr);
    QVERIFY(fit->global.has_value());
    QVERIFY(document()->isModified());
    QVERIFY(document()->results().has_value());
    QCOMPARE(QString::fromStdString(document()->results()->stage), QStringLiteral("global"));

    // The same stages run directly, as `skelfit fit` runs them (capture faults left out first).
    const skelfit::MarkerTrial& recorded = *document()->trial();
    const skelfit::SkeletonTemplate& skeleton = *document()->skeletonTemplate();
    const skelfit::MarkerSet& markerSet = *document()->markerSet();
    const skelfit::MarkerTrial trial = skelfit::withoutFaults(
        recorded, skelfit::detectFaults(recorded, skelfit::markerSetGroups(recorded, markerSet)));
    skelfit::LocalSettings local;
    local.adjustment.threads =
        static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
    const skelfit::LocalResult localResult =
        skelfit::runLocalStage(trial, skeleton, markerSet, local);
    const std::vector<skelfit::GlobalMarker> markers =
        skelfit::globalMarkers(trial, localResult, markerSet);
    const skelfit::GlobalResult global =
        skelfit::runGlobalStage(trial, localResult.adjustment.skeleton,
                                localResult.adjustment.poses, markers, skelfit::GlobalSettings{});
    const skelfit::ProjectResults direct =
        skelfit::makeProjectResults(trial, localResult, &global, &markers);

    // Bones: length and standard deviation.
    QTableWidget* bones = panel()->bonesTable();
    QCOMPARE(bones->rowCount(), static_cast<int>(direct.bones.size()));
    for (const auto& [name, bone] : direct.bones) {
      const QString label = QString::fromStdString(name);
      QVERIFY2(std::abs(tableValue(bones, label, SolverPanel::kBoneLength) - bone.length) < 1e-6,
               qPrintable(label));
      const double sd = tableValue(bones, label, SolverPanel::kBoneDeviation);
      QVERIFY2(std::isnan(bone.standardDeviation) ? std::isnan(sd)
                                                  : std::abs(sd - bone.standardDeviation) < 1e-6,
               qPrintable(label));
      QCOMPARE(document()->results()->bones.at(name).length, fit->results.bones.at(name).length);
    }
    // Joints: the whole fit's precision, and its coverage (the share of frames it posed); the
    // headers say which figures are whose.
    QTableWidget* joints = panel()->jointsTable();
    QVERIFY(joints->horizontalHeaderItem(SolverPanel::kJointPrecision)
                ->toolTip()
                .startsWith(QStringLiteral("Global stage: how precisely the whole fit")));
    QVERIFY(joints->horizontalHeaderItem(SolverPanel::kJointSpread)
                ->toolTip()
                .startsWith(QStringLiteral("The local stage's")));
    int posed = 0;
    for (std::uint8_t p : global.posed) posed += p != 0;
    int withPrecision = 0;
    for (const skelfit::JointEstimate& joint : localResult.joints) {
      const QString label = QString::fromStdString(joint.name);
      QVERIFY2(std::abs(tableValue(joints, label, SolverPanel::kJointCoverage) -
                        100.0 * posed / trial.frameCount()) < 1e-9,
               qPrintable(label));
      for (const skelfit::GlobalResult::JointOffset& offset : global.jointOffsets) {
        if (offset.name != joint.name || !std::isfinite(offset.precision)) continue;
        QVERIFY2(std::abs(tableValue(joints, label, SolverPanel::kJointPrecision) -
                          offset.precision) < 1e-6,
                 qPrintable(label));
        ++withPrecision;
      }
    }
    QVERIFY(withPrecision >= 12);
    // Residuals per marker.
    QTableWidget* residuals = panel()->markersTable();
    for (size_t k = 0; k < markers.size(); ++k) {
      const QString label = QString::fromStdString(trial.labels()[markers[k].trialMarker]);
      QVERIFY2(std::abs(tableValue(residuals, label, SolverPanel::kMarkerResidual) -
                        global.markerRms[k]) < 1e-6,
               qPrintable(label));
    }
    // Against the truth: the global stage finds the actor's thigh within 10 mm.
    const double thigh = direct.bones.at("LeftUpLeg-LeftLeg").length;
    QVERIFY2(std::abs(thigh - gym_.truth.boneLengths.at("LeftUpLeg-LeftLeg")) < 10.0,
             qPrintable(QString::number(thigh)));

    // The fitted skeleton is drawn and follows the timeline, with the local stage's centres of
    // rotation of the current frame.
    QVERIFY(window_->sceneView()->skeletonBoneCount() > 10);
    int estimated = 0;
    for (const skelfit::JointEstimate& joint : fit->local.joints) {
      estimated += joint.positions[document()->currentFrame()].allFinite() ? 1 : 0;
    }
    QVERIFY(estimated > 10);
    QCOMPARE(window_->sceneView()->drawnCentreCount(), estimated);
    window_->sceneView()->setCentresVisible(false);
    QCOMPARE(window_->sceneView()->drawnCentreCount(), 0);
    window_->sceneView()->setCentresVisible(true);
    for (int frame : {0, 120, trial.frameCount() - 1}) {
      document()->setCurrentFrame(frame);
      const std::vector<Eigen::Vector3d> drawn = document()->skeletonJoints(frame);
      const std::vector<Eigen::Vector3d> expected =
          skelfit::jointPositions(global.skeleton, global.poses[frame]);
      QCOMPARE(drawn.size(), expected.size());
      for (size_t j = 0; j < drawn.size(); ++j) QVERIFY((drawn[j] - expected[j]).norm() < 1e-6);
    }
  }

  // Issue 16: a fit at 41 mm RMS showed the same blue "Done" bar as a 1.6 mm one. The bar now
  // shows the fit's quality against the settings' thresholds, in colour, with the reasons.
  void aFitIsJudgedAndABadOneLooksBad() {
    using skelfit::app::Quality;
    QVERIFY(document()->results().has_value());
    QVERIFY(panel()->quality().has_value());
    const skelfit::app::QualityAssessment good = *panel()->quality();
    qInfo().noquote() << "quality:" << good.word() << good.headline << good.reasons.join("; ");
    QCOMPARE(good.quality, Quality::kGood);
    QVERIFY2(panel()->progressBar()->format().contains("good"),
             qPrintable(panel()->progressBar()->format()));
    const QImage goodBar = panel()->progressBar()->grab().toImage();
    goodBar.save(directory_ + "/bar-good.png");
    const QColor green = skelfit::app::qualityColor(Quality::kGood);
    const QColor red = skelfit::app::qualityColor(Quality::kBad);
    const int barPixels = goodBar.width() * goodBar.height();
    QVERIFY2(pixelsNear(goodBar, green) > barPixels / 3,
             qPrintable(QString::number(pixelsNear(goodBar, green))));
    QCOMPARE(pixelsNear(goodBar, red), 0);

    // Thresholds the fit's residual exceeds: the same fit is bad, and says why and what to do.
    const double rms = document()->results()->residualRms;
    skelfit::app::SolverSettings strict = document()->solverSettings();
    strict.quality.markerRmsCheckMm = rms / 4;
    strict.quality.markerRmsBadMm = rms / 2;
    document()->undoStack()->push(
        new skelfit::app::SolverSettingsEditCommand(document(), strict, "strict"));
    QVERIFY(panel()->quality().has_value());
    QCOMPARE(panel()->quality()->quality, Quality::kBad);
    QVERIFY2(panel()->progressBar()->format().contains("bad"),
             qPrintable(panel()->progressBar()->format()));
    const QString tip = panel()->progressBar()->toolTip();
    QVERIFY2(tip.contains(QStringLiteral("marker RMS %1 mm (bad above %2 mm)")
                              .arg(rms, 0, 'f', 1)
                              .arg(rms / 2, 0, 'f', 1)),
             qPrintable(tip));
    QVERIFY2(tip.contains("What to do"), qPrintable(tip));
    const QImage badBar = panel()->progressBar()->grab().toImage();
    badBar.save(directory_ + "/bar-bad.png");
    QVERIFY2(pixelsNear(badBar, red) > barPixels / 3,
             qPrintable(QString::number(pixelsNear(badBar, red))));
    QCOMPARE(pixelsNear(badBar, green), 0);

    // The thresholds are saved with the project's settings, and read back.
    const skelfit::Project project = document()->projectForSaving();
    QVERIFY(!project.solver.quality.empty());
    const skelfit::Project reread =
        skelfit::parseProject(skelfit::projectToJson(project), project.file);
    QVERIFY(skelfit::app::solverSettingsOf(reread).quality == strict.quality);
    document()->undoStack()->undo();
    QCOMPARE(panel()->quality()->quality, Quality::kGood);
    QVERIFY(document()->projectForSaving().solver.quality.empty());
  }

  void theQualityNamesTheFiguresPastTheirLimits() {
    using skelfit::app::Quality;
    const skelfit::SkeletonTemplate nominal = skelfit::loadTemplate("humanoid");
    skelfit::ProjectResults results;
    results.stage = "global";
    results.residualRms = 1.5;
    for (const skelfit::Articulation& a : nominal.articulations()) {
      if (a.parent < 0 || a.restTranslation.norm() < 1.0) continue;
      // An actor 10 % taller than the template, in its proportions.
      results.bones[nominal.articulation(a.parent).name + "-" + a.name].length =
          1.1 * a.restTranslation.norm();
    }
    results.joints["LeftLeg"].precision = 4.0;
    results.joints["LeftLeg"].coverage = 0.9;
    const skelfit::app::QualityThresholds limits;
    QCOMPARE(skelfit::app::assessFit(results, &nominal, limits).quality, Quality::kGood);

    // The shoulder girdle has limits of its own: a glenohumeral centre at 40 mm is usual on a
    // realistic gym (30-56 mm measured), a knee at 40 mm is not.
    results.joints["LeftArm"].precision = 40.0;
    results.joints["LeftArm"].coverage = 0.9;
    QCOMPARE(skelfit::app::assessFit(results, &nominal, limits).quality, Quality::kGood);
    results.joints["LeftArm"].precision = 80.0;
    QCOMPARE(skelfit::app::assessFit(results, &nominal, limits).reasons,
             QStringList{QStringLiteral("joint LeftArm precision 80.0 mm (check above 75.0 mm)")});
    results.joints["LeftArm"].precision = 20.0;
    results.joints["LeftLeg"].precision = 40.0;
    QCOMPARE(skelfit::app::assessFit(results, &nominal, limits).reasons,
             QStringList{QStringLiteral("joint LeftLeg precision 40.0 mm (check above 25.0 mm)")});
    results.joints["LeftLeg"].precision = 4.0;
    QVERIFY(skelfit::isShoulderGirdleJoint("RightShoulder"));
    QVERIFY(skelfit::isShoulderGirdleJoint("L_Humerus"));
    QVERIFY(skelfit::isShoulderGirdleJoint("LeftArm"));
    QVERIFY(!skelfit::isShoulderGirdleJoint("LeftForeArm"));
    QVERIFY(!skelfit::isShoulderGirdleJoint("LeftLeg"));
    // A pelvis half-width (under 150 mm) 13 % asymmetric, as hip centres 10 mm off make it, is
    // not judged.
    const std::string hip = "Hips-LeftUpLeg";
    QVERIFY(results.bones.count(hip) && results.bones.count("Hips-RightUpLeg"));
    const double hipLength = results.bones[hip].length;
    results.bones[hip].length = 1.13 * results.bones["Hips-RightUpLeg"].length;
    QVERIFY(0.5 * (results.bones[hip].length + results.bones["Hips-RightUpLeg"].length) < 150.0);
    QCOMPARE(skelfit::app::assessFit(results, &nominal, limits).quality, Quality::kGood);
    results.bones[hip].length = hipLength;

    // One forearm 20 % longer than the other: asymmetric (check); twice as long: off the
    // template's proportions (bad).
    const int forearm = nominal.find("LeftForeArm");
    QVERIFY(forearm >= 0);
    const std::string bone = nominal.articulation(nominal.articulation(forearm).parent).name +
                             "-" + nominal.articulation(forearm).name;
    const double length = results.bones[bone].length;
    results.bones[bone].length = 1.2 * length;
    skelfit::app::QualityAssessment assessed = skelfit::app::assessFit(results, &nominal, limits);
    QCOMPARE(assessed.quality, Quality::kCheck);
    QVERIFY2(assessed.reasons.join(";").contains("asymmetric by 18 %"),
             qPrintable(assessed.reasons.join(";")));
    QVERIFY(assessed.advice.isEmpty());
    results.bones[bone].length = 2.0 * length;
    results.joints["LeftLeg"].coverage = 0.1;
    assessed = skelfit::app::assessFit(results, &nominal, limits);
    QCOMPARE(assessed.quality, Quality::kBad);
    QVERIFY2(assessed.reasons.join(";").contains(QString::fromStdString(
                 "bone " + bone + " off the template's proportions by 100 % (bad above 70 %)")),
             qPrintable(assessed.reasons.join(";")));
    QVERIFY2(assessed.reasons.join(";").contains(
                 "joint LeftLeg coverage 10 % (bad below 20 %)"),
             qPrintable(assessed.reasons.join(";")));
    QVERIFY2(assessed.advice.contains("template"), qPrintable(assessed.advice));

    // A solved trial: its residual and the frames it could not pose.
    QCOMPARE(skelfit::app::assessTrialSolve(1.6, 0, 1000, limits).quality, Quality::kGood);
    const skelfit::app::QualityAssessment trial =
        skelfit::app::assessTrialSolve(51.3, 100, 1000, limits);
    QCOMPARE(trial.quality, Quality::kBad);
    QCOMPARE(trial.reasons.front(), QStringLiteral("marker RMS 51.3 mm (bad above 10.0 mm)"));
    QCOMPARE(trial.reasons.back(), QStringLiteral("frames not posed 10.0 % (check above 5.0 %)"));

    // Thresholds from a project: wrong ones are refused naming the field.
    QVERIFY(skelfit::app::qualityThresholdsFromJson(
                skelfit::app::qualityThresholdsToJson(limits), "p.skelfit") == limits);
    try {
      skelfit::app::qualityThresholdsFromJson(R"({"markerRmsBadMm": "high"})", "p.skelfit");
      QFAIL("a text threshold was taken");
    } catch (const skelfit::InputError& error) {
      QCOMPARE(QString::fromStdString(error.what()),
               QStringLiteral("p.skelfit: solver.quality.markerRmsBadMm: must be a number"));
    }
    try {
      skelfit::app::qualityThresholdsFromJson(R"({"markerRmsCheckMm": 20})", "p.skelfit");
      QFAIL("a check limit above the bad one was taken");
    } catch (const skelfit::InputError& error) {
      QVERIFY2(QString::fromStdString(error.what()).contains("markerRmsCheckMm is above"),
               error.what());
    }
  }

  void applyingAFitToTheViewsIsQuick() {
    // What the GUI thread does when a fit finishes: the document, tables, plots and 3D view.
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    std::vector<double> applyMs;
    for (int run = 0; run < 5; ++run) {
      QElapsedTimer clock;
      clock.start();
      document()->setFitSolution(fit);
      window_->sceneView()->renderNow();
      applyMs.push_back(clock.nsecsElapsed() / 1e6);
    }
    std::printf(
        "apply: a finished fit reaches the document and the views in %.1f ms (median of "
        "5)\n",
        median(applyMs));
    QCOMPARE(panel()->bonesTable()->rowCount(), static_cast<int>(fit->results.bones.size()));
  }

  void theGlobalStageAloneStartsFromTheLastLocalFit() {
    const std::shared_ptr<const FitSolution> before = document()->fitSolution();
    panel()->setStages(FitStages::kGlobal);
    QVERIFY(panel()->runButton()->isEnabled());
    QSignalSpy finished(panel(), &SolverPanel::fitFinished);
    QVERIFY(panel()->run());
    panel()->waitForFinished();
    QCOMPARE(finished.count(), 1);
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    const std::shared_ptr<const FitSolution> after = document()->fitSolution();
    QVERIFY(after != before);
    QCOMPARE(after->stages, FitStages::kGlobal);
    // Same start, same settings: the same skeleton.
    for (const auto& [name, bone] : before->results.bones) {
      QVERIFY2(std::abs(after->results.bones.at(name).length - bone.length) < 1e-6, name.c_str());
    }
    panel()->setStages(FitStages::kLocalAndGlobal);
  }

  void thePlotsShowTheDocumentsSeriesAndFollowTheTimeline() {
    window_->findChild<QDockWidget*>("plotsDock")->raise();
    skelfit::app::PlotsPanel* plots = window_->plotsPanel();
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    const skelfit::MarkerTrial& trial = *document()->trial();

    plots->setKind(PlotKind::kResidual);
    QCOMPARE(plots->data().values.size(), size_t{1});
    const std::vector<double>& residual = plots->data().values[0];
    QCOMPARE(residual.size(), fit->global->frameRms.size());
    for (size_t f = 0; f < residual.size(); ++f) {
      QVERIFY(residual[f] == fit->global->frameRms[f] ||
              (std::isnan(residual[f]) && std::isnan(fit->global->frameRms[f])));
    }
    QCOMPARE(plots->data().frames.front(), static_cast<double>(trial.firstFrame()));

    plots->setKind(PlotKind::kJointAngles);
    const int joint = fit->skeleton().find("LeftUpLeg");
    QVERIFY(joint >= 0);
    plots->setJoint(joint);
    QCOMPARE(plots->joint(), joint);
    const std::vector<std::vector<double>> dofs = skelfit::app::dofSeries(*fit, joint);
    QCOMPARE(plots->data().values.size(), fit->skeleton().articulation(joint).dofs.size());
    for (size_t d = 0; d < dofs.size(); ++d) {
      const int offset = fit->skeleton().dofOffset(joint);
      for (int f : {0, 100, trial.frameCount() - 1}) {
        QVERIFY(std::abs(plots->data().values[d][f] -
                         fit->global->poses[f].dofValues[offset + d] * 180.0 / M_PI) < 1e-9);
      }
    }

    plots->setKind(PlotKind::kMarkerDistance);
    plots->setMarkerPair(0, 5);
    const std::vector<double>& distance = plots->data().values.at(0);
    double low = 1e300, high = -1e300;
    for (int f = 0; f < trial.frameCount(); ++f) {
      if (trial.isMissing(f, 0) || trial.isMissing(f, 5)) {
        QVERIFY(std::isnan(distance[f]));
        continue;
      }
      const double expected = (trial.position(f, 0) - trial.position(f, 5)).norm();
      QCOMPARE(distance[f], expected);
      low = std::min(low, expected);
      high = std::max(high, expected);
    }
    QCOMPARE(plots->data().minimum, low);
    QCOMPARE(plots->data().maximum, high);
    // The series, its minimum and maximum, and the cursor.
    QCOMPARE(plots->chartPlotCount(), 4);

    // The cursor follows the current frame; a click on the chart moves to a frame.
    document()->setCurrentFrame(42);
    QCOMPARE(plots->cursorFrame(), 42);
    plots->renderNow();
    QCoreApplication::processEvents();
    const int target = trial.frameCount() * 3 / 4;
    const double x = plots->widgetXOfFrame(target);
    QVERIFY(x > 0.0 && x < plots->renderWidget()->width());
    QTest::mouseClick(
        plots->renderWidget(), Qt::LeftButton, {},
        QPoint(static_cast<int>(std::lround(x)), plots->renderWidget()->height() / 2));
    QVERIFY2(std::abs(document()->currentFrame() - target) <= 1,
             qPrintable(QString::number(document()->currentFrame())));
    QCOMPARE(plots->cursorFrame(), document()->currentFrame());
  }

  void theEnvelopeIsBuiltAfterTheFitAndFollowsTheMotion() {
    skelfit::app::EnvelopeToolBar* bar = window_->envelopeToolBar();
    // Built after the fit without asking.
    bar->builder()->waitForFinished();
    const std::shared_ptr<const skelfit::envelope::Envelope> automatic = document()->envelope();
    QVERIFY(automatic != nullptr);
    // And on demand, in the background.
    QVERIFY(bar->buildAction()->isEnabled());
    QSignalSpy built(bar->builder(), &skelfit::app::EnvelopeBuilder::finished);
    TickRecorder ticks;
    bar->buildAction()->trigger();
    QVERIFY(!bar->buildAction()->isEnabled());
    QVERIFY(built.wait(120000));
    ticks.stop();
    QVERIFY2(built.front().at(0).toBool(), qPrintable(built.front().at(1).toString()));
    const std::vector<double>& gaps = ticks.gapsMs();
    std::printf("envelope: %s; GUI timer (10 ms) interval median %.1f ms, max %.1f ms\n",
                qPrintable(built.front().at(1).toString()), median(gaps),
                gaps.empty() ? 0.0 : *std::max_element(gaps.begin(), gaps.end()));
    QVERIFY(document()->envelope() != automatic);
    QCOMPARE(document()->envelope()->triangles.size(), automatic->triangles.size());
    QVERIFY(static_cast<int>(automatic->triangles.size()) <= bar->builder()->settings().faceBudget);
    skelfit::app::SceneView* view = window_->sceneView();
    QVERIFY(view->isEnvelopeShown());
    QCOMPARE(view->envelopeVertexCount(),
             static_cast<int>(document()->envelope()->vertices.size()));

    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    std::vector<Eigen::Vector3f> previous;
    for (int frame : {10, 200}) {
      document()->setCurrentFrame(frame);
      const std::vector<Eigen::Vector3f> drawn = view->envelopeVertices();
      const std::vector<Eigen::Vector3f> expected =
          skelfit::envelope::deform(*document()->envelope(), fit->skeleton(), fit->poses()[frame]);
      QCOMPARE(drawn.size(), expected.size());
      double worst = 0.0;
      for (size_t v = 0; v < drawn.size(); ++v) {
        worst = std::max(worst, static_cast<double>((drawn[v] - expected[v]).norm()));
      }
      QVERIFY2(worst < 1e-3, qPrintable(QString::number(worst)));
      if (!previous.empty()) QVERIFY((drawn[0] - previous[0]).norm() > 1.0);
      previous = drawn;
    }

    // Playing with the envelope: every frame deforms and draws it.
    std::vector<double> stepMs;
    for (int frame = 0; frame < 60; ++frame) {
      QElapsedTimer step;
      step.start();
      document()->setCurrentFrame(frame);
      view->renderNow();
      stepMs.push_back(step.nsecsElapsed() / 1e6);
    }
    std::vector<double> bareMs;
    bar->showAction()->setChecked(false);
    for (int frame = 0; frame < 60; ++frame) {
      QElapsedTimer step;
      step.start();
      document()->setCurrentFrame(frame);
      view->renderNow();
      bareMs.push_back(step.nsecsElapsed() / 1e6);
    }
    bar->showAction()->setChecked(true);
    std::printf(
        "frame step (set frame + render, software GL): median %.1f ms with the envelope, "
        "%.1f ms without, over 60 frames\n",
        median(stepMs), median(bareMs));

    // The toggle and the opacity act on the actor.
    bar->showAction()->setChecked(false);
    QVERIFY(!view->isEnvelopeShown());
    QVERIFY(view->envelopeVertices().empty());
    bar->showAction()->setChecked(true);
    QVERIFY(view->isEnvelopeShown());
    bar->opacitySlider()->setValue(30);
    QVERIFY(std::abs(view->envelopeOpacity() - 0.30) < 1e-9);
    bar->opacitySlider()->setValue(100);
    QVERIFY(std::abs(view->envelopeOpacity() - 1.0) < 1e-9);
  }

  void theEnvelopeIsVisibleInTheView() {
    skelfit::app::SceneView* view = window_->sceneView();
    skelfit::app::EnvelopeToolBar* bar = window_->envelopeToolBar();
    document()->setCurrentFrame(150);
    view->applyCameraPreset(skelfit::viz::CameraPreset::kFront);
    bar->showAction()->setChecked(false);
    view->renderNow();
    const QImage without = view->grabView();
    bar->showAction()->setChecked(true);
    view->renderNow();
    const QImage with = view->grabView();
    QVERIFY(!with.isNull());
    QCOMPARE(with.size(), without.size());

    // The body's extent on screen: the markers of this frame.
    const skelfit::MarkerTrial& trial = *document()->trial();
    QRectF body;
    const double ratio = view->renderWidget()->devicePixelRatioF();
    for (int m = 0; m < trial.markerCount(); ++m) {
      const auto point = view->projectedMarkerPosition(m);
      if (!point) continue;
      const QPointF device = *point * ratio;
      body =
          body.isNull() ? QRectF(device, QSizeF(1, 1)) : body.united(QRectF(device, QSizeF(1, 1)));
    }
    QVERIFY(body.width() > 20 && body.height() > 50);
    const QRect region = body.toAlignedRect().intersected(with.rect());
    int changed = 0;
    for (int y = region.top(); y <= region.bottom(); ++y) {
      for (int x = region.left(); x <= region.right(); ++x) {
        const QColor a = with.pixelColor(x, y), b = without.pixelColor(x, y);
        const int difference = std::abs(a.red() - b.red()) + std::abs(a.green() - b.green()) +
                               std::abs(a.blue() - b.blue());
        if (difference > 60) ++changed;
      }
    }
    const double share = double(changed) / (region.width() * region.height());
    std::printf("screenshot: the envelope changes %.0f%% of the body's %dx%d pixel box\n",
                100.0 * share, region.width(), region.height());
    if (share < 0.25) with.save(directory_ + "/envelope-view.png");
    QVERIFY2(share >= 0.25, qPrintable(QString::number(share)));
  }

  void exportWritesFilesTheReadersReadBack() {
    skelfit::app::Exporter* exporter = window_->exporter();
    QVERIFY(exporter->bvhAction()->isEnabled());
    QVERIFY(exporter->fittedC3dAction()->isEnabled());
    QVERIFY(exporter->envelopeMeshAction()->isEnabled());
    QVERIFY(exporter->gltfAction()->isEnabled());
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    const skelfit::MarkerTrial& trial = *document()->trial();
    QString why;

    // BVH in metres with a Z-up lab: the file's forward kinematics puts the joints where the
    // fitted skeleton has them.
    const QString bvhPath = directory_ + "/fitted.bvh";
    QVERIFY2(exporter->exportBvh(bvhPath, skelfit::BvhUnits::kMetres, skelfit::LabUpAxis::kZ, &why),
             qPrintable(why));
    const skelfit::BvhDocument bvh = skelfit::readBvh(bvhPath.toStdString());
    QCOMPARE(static_cast<int>(bvh.joints.size()), fit->skeleton().articulationCount());
    QCOMPARE(static_cast<int>(bvh.frames.size()), trial.frameCount());
    QVERIFY(std::abs(bvh.frameTime - 1.0 / trial.rate()) < 1e-9);
    const Eigen::Matrix3d toBvh = skelfit::labToBvhRotation(skelfit::LabUpAxis::kZ);
    for (int frame : {0, 250}) {
      const std::vector<Eigen::Isometry3d> transforms = skelfit::bvhJointTransforms(bvh, frame);
      const std::vector<Eigen::Vector3d> joints =
          skelfit::jointPositions(fit->skeleton(), fit->poses()[frame]);
      for (size_t j = 0; j < joints.size(); ++j) {
        const Eigen::Vector3d expected = toBvh * joints[j] / 1000.0;
        QVERIFY2((transforms[j].translation() - expected).norm() < 1e-4,
                 bvh.joints[j].name.c_str());
      }
    }

    // The fitted C3D: joint centres then fitted markers, as fittedTrial() gives them.
    const QString c3dPath = directory_ + "/fitted.c3d";
    QVERIFY2(exporter->exportFittedC3d(c3dPath, &why), qPrintable(why));
    const skelfit::MarkerTrial read = skelfit::readTrial(c3dPath.toStdString());
    const skelfit::MarkerTrial expected = skelfit::fittedTrial(trial, *fit->global, fit->markers);
    QCOMPARE(read.labels(), expected.labels());
    QCOMPARE(read.frameCount(), expected.frameCount());
    for (int frame : {0, 300}) {
      for (int m = 0; m < expected.markerCount(); ++m) {
        QCOMPARE(read.isMissing(frame, m), expected.isMissing(frame, m));
        if (!expected.isMissing(frame, m)) {
          QVERIFY((read.position(frame, m) - expected.position(frame, m)).norm() < 1e-2);
        }
      }
    }

    // The envelope mesh: a closed, consistently oriented 2-manifold.
    const QString objPath = directory_ + "/envelope.obj";
    QVERIFY2(exporter->exportEnvelopeMesh(objPath, &why), qPrintable(why));
    std::vector<Eigen::Vector3f> vertices;
    std::vector<std::array<int, 3>> triangles;
    QVERIFY(readObj(objPath, &vertices, &triangles));
    QCOMPARE(vertices.size(), document()->envelope()->vertices.size());
    QCOMPARE(triangles.size(), document()->envelope()->triangles.size());
    const skelfit::envelope::MeshTopology topology =
        skelfit::envelope::meshTopology(vertices, triangles);
    QCOMPARE(topology.boundaryEdges, 0);
    QCOMPARE(topology.nonManifoldEdges, 0);
    QCOMPARE(topology.inconsistentEdges, 0);
    QCOMPARE(topology.components, 1);
    QVERIFY(topology.signedVolume > 0.0);
    for (const char* extension : {"ply", "stl"}) {
      const QString path = directory_ + "/envelope." + extension;
      QVERIFY2(exporter->exportEnvelopeMesh(path, &why), qPrintable(why));
      QVERIFY(QFileInfo(path).size() > 1000);
    }

    // glTF binary: the header's magic, version and length.
    const QString glbPath = directory_ + "/actor.glb";
    QVERIFY2(exporter->exportGltf(glbPath, &why), qPrintable(why));
    QFile glb(glbPath);
    QVERIFY(glb.open(QIODevice::ReadOnly));
    const QByteArray bytes = glb.readAll();
    QVERIFY(bytes.size() > 12);
    QCOMPARE(bytes.left(4), QByteArray("glTF"));
    quint32 version = 0, length = 0;
    std::memcpy(&version, bytes.constData() + 4, 4);
    std::memcpy(&length, bytes.constData() + 8, 4);
    QCOMPARE(version, 2u);
    QCOMPARE(static_cast<qint64>(length), static_cast<qint64>(bytes.size()));
    // Its JSON chunk: a node per joint of the fitted skeleton, the mesh skinned to them, and the
    // motion of every frame.
    quint32 jsonLength = 0;
    std::memcpy(&jsonLength, bytes.constData() + 12, 4);
    QCOMPARE(bytes.mid(16, 4), QByteArray("JSON"));
    const nlohmann::json gltf =
        nlohmann::json::parse(std::string(bytes.constData() + 20, jsonLength));
    const skelfit::SkeletonTemplate& fitted = fit->skeleton();
    QCOMPARE(gltf["skins"][0]["joints"].size(), static_cast<size_t>(fitted.articulationCount()));
    for (const nlohmann::json& joint : gltf["skins"][0]["joints"]) {
      const std::string name = gltf["nodes"][joint.get<int>()]["name"];
      QVERIFY2(fitted.find(name) >= 0, name.c_str());
    }
    QCOMPARE(gltf["animations"].size(), size_t{1});
    const int input = gltf["animations"][0]["samplers"][0]["input"];
    QCOMPARE(gltf["accessors"][input]["count"].get<int>(), trial.frameCount());

    // A failed export names the file.
    const QString unsupported = directory_ + "/envelope.dae";
    QVERIFY(!exporter->exportEnvelopeMesh(unsupported, &why));
    QVERIFY2(why.startsWith(unsupported), qPrintable(why));
    const QString nowhere = directory_ + "/no/such/directory/fitted.bvh";
    QVERIFY(!exporter->exportBvh(nowhere, skelfit::BvhUnits::kCentimetres, std::nullopt, &why));
    QVERIFY2(why.startsWith(nowhere), qPrintable(why));
  }

  void aFitThatCannotRunNamesTheTrialAndReportsNoSolution() {
    // A trial whose labels the marker set does not know: no segment, no joint, no skeleton.
    const QString path = directory_ + "/unknown-labels.c3d";
    skelfit::test::StudioTrialOptions options;
    options.labelPrefix = "Q";
    skelfit::test::writeStudioTrial(path.toStdString(), options);
    auto trial =
        std::make_shared<const skelfit::MarkerTrial>(skelfit::readTrial(path.toStdString()));
    skelfit::app::FitRunner runner;
    QSignalSpy finished(&runner, &skelfit::app::FitRunner::finished);
    QVERIFY(runner.start(trial, *document()->skeletonTemplate(), *document()->markerSet(),
                         skelfit::app::FitRequest{}));
    QVERIFY(finished.wait(120000));
    const auto outcome = finished.front().at(0).value<skelfit::app::FitOutcome>();
    QVERIFY(outcome.solution == nullptr);
    QVERIFY(!outcome.cancelled);
    QVERIFY2(outcome.error.startsWith(path + ": "), qPrintable(outcome.error));
  }

  void aFitOfATrialReplacedWhileItRanIsDropped() {
    panel()->setStages(FitStages::kLocalAndGlobal);
    QSignalSpy finished(panel(), &SolverPanel::fitFinished);
    QVERIFY(panel()->run());
    // The same file opened again while the fit runs: another trial for the document.
    document()->setTrial(
        std::make_shared<const skelfit::MarkerTrial>(skelfit::readTrial(gymPath_.toStdString())),
        gymPath_);
    QVERIFY(finished.wait(300000));
    QCOMPARE(finished.front().at(0).toBool(), false);
    QVERIFY2(finished.front().at(1).toString().contains("another trial"),
             qPrintable(finished.front().at(1).toString()));
    QVERIFY(document()->fitSolution() == nullptr);
    QVERIFY(document()->skeletonMotion() == nullptr);
    QVERIFY(!document()->isModified());
  }

  void cleanupTestCase() { window_.reset(); }
};

int main(int argc, char** argv) {
  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioSolverTest");
  SolverTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_solver.moc"
