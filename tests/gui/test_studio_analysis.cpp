// The studio's analysis tools on a fitted gym: the solver settings are undoable edits that the
// next fit runs with and the project saves (File > Save Project As writes the fit's results and
// settings, reopening shows them), the selected marker's trajectory is drawn in a segment's
// referential with the sphere the local stage fitted to it, and an edited marker weight moves the
// joint centres to what the joint estimation gives for the new weights.

#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QFile>
#include <QSignalSpy>
#include <QSpinBox>
#include <QStatusBar>
#include <QTableWidget>
#include <QUndoStack>
#include <QtTest>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/jobs/JointPreview.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/app/panels/MarkerWeightsPanel.h"
#include "skelfit/app/view/ReferentialTrajectory.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/panels/SolverPanel.h"
#include "skelfit/app/panels/SolverSettingsPanel.h"
#include "skelfit/app/models/MarkerListModel.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/FitResults.h"

using skelfit::app::Document;
using skelfit::app::FitSolution;
using skelfit::app::FitStages;
using skelfit::app::MainWindow;
using skelfit::app::SolverPanel;

namespace {

// A centre fit of the last local fit: a marker fitted by a sphere in the referential of a
// segment that carries at least three markers.
struct FittedMarker {
  int marker = -1;
  int segment = -1;
  int joint = -1;
  skelfit::RotationFit fit;
  Eigen::Vector3d jointLocal = Eigen::Vector3d::Zero();
};

int markersOn(const FitSolution& fit, const skelfit::MarkerTrial& trial, int segment) {
  int count = 0;
  for (int m = 0; m < trial.markerCount(); ++m) {
    count += fit.local.assignments[m].segment == segment && trial.seenCount(m) > 0 ? 1 : 0;
  }
  return count;
}

// `sharing`: the fewest accepted fits the joint's direction combines (a lone centre does not move
// with its weight).
FittedMarker findSphereFit(const FitSolution& fit, const skelfit::MarkerTrial& trial,
                           int sharing = 1) {
  for (const skelfit::JointEstimate& joint : fit.local.joints) {
    for (const skelfit::JointDirection& direction : joint.directions) {
      const auto accepted = std::count_if(
          direction.fits.begin(), direction.fits.end(),
          [](const skelfit::CentreFit& centre) { return !centre.rejected && centre.weight > 0.0; });
      if (direction.usesVirtualMarkers || markersOn(fit, trial, direction.referential) < 3 ||
          accepted < sharing) {
        continue;
      }
      for (const skelfit::CentreFit& centre : direction.fits) {
        if (centre.marker < 0 || centre.rejected || !centre.fit.valid || centre.fit.circle ||
            centre.weight <= 0.0) {
          continue;
        }
        return {centre.marker, direction.referential, joint.articulation, centre.fit,
                direction.local};
      }
    }
  }
  return {};
}

}  // namespace

class AnalysisTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString gymPath_;
  std::unique_ptr<MainWindow> window_;

  Document* document() const { return window_->document(); }

  // A sphere fit of the document's fit (none without a fit).
  FittedMarker fittedMarker(int sharing = 1) const {
    const std::shared_ptr<const FitSolution>& fit = document()->fitSolution();
    return fit ? findSphereFit(*fit, *document()->trial(), sharing) : FittedMarker{};
  }

  template <class Editor>
  Editor* editor(const char* name) const {
    return window_->solverSettingsPanel()->findChild<Editor*>(QString::fromLatin1(name));
  }

  static std::unique_ptr<MainWindow> openWindow(const QString& path) {
    auto window = std::make_unique<MainWindow>();
    window->setInteractive(false);
    window->setRecordsRecentFiles(false);
    window->resize(1400, 900);
    window->show();
    if (!QTest::qWaitForWindowExposed(window.get())) return nullptr;
    window->openFile(path);
    window->waitForLoad();
    return window;
  }

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("analysis");
    gymPath_ = directory_ + "/gym.c3d";
    skelfit::test::writeStudioGym(gymPath_.toStdString());
    window_ = openWindow(gymPath_);
    QVERIFY(window_ != nullptr);
    QVERIFY(document()->skeletonTemplate().has_value());
    QVERIFY(document()->markerSet().has_value());
  }

  void settingsEditsAreUndoableAndTheNextFitRunsWithThem() {
    QUndoStack* stack = document()->undoStack();
    auto* huber = editor<QDoubleSpinBox>("huberMm");
    QVERIFY(huber != nullptr);
    QCOMPARE(huber->value(), skelfit::GlobalSettings{}.huberMm);

    // Edit, undo, redo: one command each, the form follows.
    const int commands = stack->count();
    huber->setValue(7.5);
    QCOMPARE(stack->count(), commands + 1);
    QCOMPARE(document()->solverSettings().global.huberMm, 7.5);
    QVERIFY(document()->isModified());
    stack->undo();
    QCOMPARE(document()->solverSettings().global.huberMm, 10.0);
    QCOMPARE(huber->value(), 10.0);
    stack->redo();
    QCOMPARE(document()->solverSettings().global.huberMm, 7.5);
    QCOMPARE(huber->value(), 7.5);

    // Symmetric is one setting of both stages.
    auto* symmetric = editor<QCheckBox>("symmetric");
    symmetric->setChecked(true);
    QVERIFY(document()->solverSettings().global.symmetric);
    QVERIFY(document()->solverSettings().local.adjustment.symmetric);
    stack->undo();
    QVERIFY(!document()->solverSettings().global.symmetric);
    QVERIFY(!document()->solverSettings().local.adjustment.symmetric);
    QVERIFY(!symmetric->isChecked());

    editor<QDoubleSpinBox>("smoothnessWeight")->setValue(3.5);
    editor<QSpinBox>("calibrationFrames")->setValue(40);
    editor<QSpinBox>("polishIterations")->setValue(0);
    editor<QComboBox>("slidingMarkers")->setCurrentIndex(1);
    editor<QDoubleSpinBox>("noisyWeight")->setValue(0.5);
    // The skeleton model: free joint offsets by default; length only on request, undoable.
    auto* model = editor<QComboBox>("skeletonModel");
    QVERIFY(model != nullptr);
    QCOMPARE(model->currentIndex(), 0);
    QVERIFY(document()->solverSettings().global.freeOffsets);
    model->setCurrentIndex(1);
    QVERIFY(!document()->solverSettings().global.freeOffsets);
    stack->undo();
    QVERIFY(document()->solverSettings().global.freeOffsets);
    QCOMPARE(model->currentIndex(), 0);
    auto* tolerance = editor<QDoubleSpinBox>("landmarkToleranceMm");
    QVERIFY(tolerance != nullptr);
    QCOMPARE(tolerance->value(), 15.0);
    tolerance->setValue(10.0);
    QCOMPARE(document()->solverSettings().global.landmarkToleranceMm, 10.0);
    // The prior scale's reference: 10 mm by default, undoable.
    auto* priorNoise = editor<QDoubleSpinBox>("priorNoiseMm");
    QVERIFY(priorNoise != nullptr);
    QCOMPARE(priorNoise->value(), 10.0);
    priorNoise->setValue(0.0);
    QCOMPARE(document()->solverSettings().global.priorNoiseMm, 0.0);
    stack->undo();
    QCOMPARE(document()->solverSettings().global.priorNoiseMm, 10.0);
    QCOMPARE(priorNoise->value(), 10.0);
    priorNoise->setValue(8.0);
    // The knees midway along their axes, in both stages: on by default, undoable.
    auto* midway = editor<QCheckBox>("hingesMidway");
    QVERIFY(midway != nullptr);
    QVERIFY(midway->isChecked());
    midway->setChecked(false);
    QVERIFY(!document()->solverSettings().global.hingesMidway);
    QVERIFY(!document()->solverSettings().local.hingesMidway);
    stack->undo();
    QVERIFY(document()->solverSettings().global.hingesMidway);
    QVERIFY(document()->solverSettings().local.hingesMidway);
    QVERIFY(midway->isChecked());
    midway->setChecked(false);
    // Flags on by default whose unchecking the undo stack takes back: the twist axes fitted, and
    // the points outside the marker set fitted on their rigid sets' segment.
    const auto onByDefaultAndUndoable = [&](const char* key, auto setting) {
      auto* flag = editor<QCheckBox>(key);
      QVERIFY2(flag != nullptr, key);
      QVERIFY2(flag->isChecked(), key);
      flag->setChecked(false);
      QVERIFY2(!setting(document()->solverSettings()), key);
      stack->undo();
      QVERIFY2(setting(document()->solverSettings()), key);
      QVERIFY2(flag->isChecked(), key);
    };
    using skelfit::app::SolverSettings;
    onByDefaultAndUndoable("fitTwists",
                           [](const SolverSettings& s) { return s.global.fitTwists; });
    onByDefaultAndUndoable("fitExtras",
                           [](const SolverSettings& s) { return s.local.fitExtras; });
    QCOMPARE(document()->solverSettings().global.slidingMarkers, skelfit::SlidingMarkers::kNoisy);
    QCOMPARE(document()->solverSettings().local.noisyWeight, 0.5);
    // The partition's threshold and a manual weight go into the fit too.
    skelfit::PartitionRecord partition = document()->partition();
    partition.threshold = 18.0;
    stack->push(new skelfit::app::PartitionEditCommand(document(), partition, "threshold"));
    const int weighted = 0;
    stack->push(new skelfit::app::AssociationsEditCommand(
        document(),
        skelfit::app::associationsWith(*document(), weighted,
                                       [](skelfit::MarkerAssociation* a) { a->weight = 0.8; }),
        "weight"));

    SolverPanel* panel = window_->solverPanel();
    panel->setStages(FitStages::kLocalAndGlobal);
    QSignalSpy finished(panel, &SolverPanel::fitFinished);
    QVERIFY(panel->run());
    QVERIFY(finished.wait(300000));
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    QVERIFY(fit && fit->global);

    const skelfit::app::SolverSettings& settings = document()->solverSettings();
    QCOMPARE(skelfit::globalSettingsToJson(fit->request.global),
             skelfit::globalSettingsToJson(settings.global));
    QCOMPARE(fit->request.local.threshold, 18.0);
    QCOMPARE(fit->request.local.noisyWeight, 0.5);
    QCOMPARE(fit->request.local.overrides.size(), size_t{1});
    QCOMPARE(fit->request.local.overrides[0].weight, 0.8);
    QCOMPARE(fit->local.assignments[weighted].weight, 0.8);
    QCOMPARE(fit->global->calibrationFrameCount, 40);
    QCOMPARE(fit->request.global.landmarkToleranceMm, 10.0);
    QCOMPARE(fit->request.global.priorNoiseMm, 8.0);
    QVERIFY(!fit->request.global.hingesMidway);
    QVERIFY(!fit->request.local.hingesMidway);
    QVERIFY(fit->request.global.freeOffsets);

    // The same stages run directly with the same settings give the same skeleton.
    const skelfit::MarkerTrial& trial = *document()->trial();
    skelfit::LocalSettings local = skelfit::app::effectiveLocalSettings(
        settings.local, document()->partition(), document()->associations());
    local.adjustment.threads =
        static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
    const skelfit::LocalResult localResult = skelfit::runLocalStage(
        trial, *document()->skeletonTemplate(), *document()->markerSet(), local);
    const std::vector<skelfit::GlobalMarker> markers =
        skelfit::globalMarkers(trial, localResult, *document()->markerSet());
    const skelfit::GlobalResult global =
        skelfit::runGlobalStage(trial, localResult.adjustment.skeleton,
                                localResult.adjustment.poses, markers, settings.global);
    const skelfit::ProjectResults direct =
        skelfit::makeProjectResults(trial, localResult, &global, &markers);
    QCOMPARE(document()->results()->bones.size(), direct.bones.size());
    for (const auto& [name, bone] : direct.bones) {
      QVERIFY2(std::abs(document()->results()->bones.at(name).length - bone.length) < 1e-6,
               name.c_str());
    }
    QVERIFY(std::abs(document()->results()->residualRms - direct.residualRms) < 1e-6);
  }

  void saveAsWritesTheFitsResultsAndSettingsAndReopeningShowsThem() {
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    QVERIFY(fit != nullptr);
    const QString path = directory_ + "/actor.skelfit";
    QString why;
    QVERIFY2(window_->saveAs(path, &why), qPrintable(why));

    const skelfit::Project saved = skelfit::loadProject(path.toStdString());
    QVERIFY(saved.results.has_value());
    QCOMPARE(QString::fromStdString(saved.results->stage), QStringLiteral("global"));
    QCOMPARE(saved.results->bones.size(), fit->results.bones.size());
    for (const auto& [name, bone] : fit->results.bones) {
      QCOMPARE(saved.results->bones.at(name).length, bone.length);
      const double sd = saved.results->bones.at(name).standardDeviation;
      QVERIFY(std::isnan(bone.standardDeviation) ? std::isnan(sd) : sd == bone.standardDeviation);
    }
    QVERIFY(saved.results->skeleton.has_value());
    const skelfit::SkeletonTemplate& skeleton = fit->skeleton();
    QCOMPARE(saved.results->skeleton->articulationCount(), skeleton.articulationCount());
    for (int a = 0; a < skeleton.articulationCount(); ++a) {
      QCOMPARE(saved.results->skeleton->articulation(a).lengthScale,
               skeleton.articulation(a).lengthScale);
    }
    // The settings are the fit's (the skeleton adjustment's thread count is the machine's).
    skelfit::LocalSettings local = skelfit::localSettingsFromJson(saved.solver.local, "saved");
    local.adjustment.threads = fit->request.local.adjustment.threads;
    QCOMPARE(skelfit::localSettingsToJson(local), skelfit::localSettingsToJson(fit->request.local));
    QCOMPARE(skelfit::globalSettingsToJson(
                 skelfit::globalSettingsFromJson(saved.solver.global, "saved")),
             skelfit::globalSettingsToJson(fit->request.global));

    // Reopened in another window: the settings are back in the settings panel and the results
    // in the solver panel.
    std::unique_ptr<MainWindow> reopened = openWindow(path);
    QVERIFY(reopened != nullptr);
    Document* document = reopened->document();
    QCOMPARE(skelfit::globalSettingsToJson(document->solverSettings().global),
             skelfit::globalSettingsToJson(fit->request.global));
    QCOMPARE(document->solverSettings().local.noisyWeight, 0.5);
    QCOMPARE(document->partition().threshold, 18.0);
    QCOMPARE(reopened->solverSettingsPanel()
                 ->findChild<QDoubleSpinBox*>(QStringLiteral("huberMm"))
                 ->value(),
             7.5);
    QCOMPARE(reopened->solverSettingsPanel()
                 ->findChild<QSpinBox*>(QStringLiteral("calibrationFrames"))
                 ->value(),
             40);
    QVERIFY(!document->isModified());
    QTableWidget* bones = reopened->solverPanel()->bonesTable();
    QCOMPARE(bones->rowCount(), static_cast<int>(fit->results.bones.size()));
    for (int row = 0; row < bones->rowCount(); ++row) {
      const std::string name = bones->item(row, SolverPanel::kBoneName)->text().toStdString();
      QCOMPARE(bones->item(row, SolverPanel::kBoneLength)->data(Qt::UserRole).toDouble(),
               fit->results.bones.at(name).length);
    }
    QCOMPARE(reopened->solverPanel()->jointsTable()->rowCount(),
             static_cast<int>(fit->results.joints.size()));
  }

  void aProjectWithBadSolverSettingsOpensWithTheDefaultsAndSaysWhy() {
    // The saved project with a Huber scale the global stage refuses.
    QFile file(directory_ + "/actor.skelfit");
    QVERIFY(file.open(QIODevice::ReadOnly));
    nlohmann::json json = nlohmann::json::parse(file.readAll().toStdString());
    file.close();
    QVERIFY(json["solver"]["global"].contains("huber_mm"));
    json["solver"]["global"]["huber_mm"] = -5.0;
    const QString bad = directory_ + "/bad-settings.skelfit";
    QFile out(bad);
    QVERIFY(out.open(QIODevice::WriteOnly));
    out.write(QByteArray::fromStdString(json.dump(2)));
    out.close();

    std::unique_ptr<MainWindow> opened = openWindow(bad);
    QVERIFY(opened != nullptr);
    QVERIFY(opened->document()->hasTrial());
    const QString message = opened->statusBar()->currentMessage();
    QVERIFY2(message.contains(QStringLiteral("bad-settings.skelfit")), qPrintable(message));
    QVERIFY2(message.contains(QStringLiteral("huber_mm must be >= 0")), qPrintable(message));
    QVERIFY2(message.contains(QStringLiteral("the solver settings are the defaults")),
             qPrintable(message));
    QCOMPARE(skelfit::globalSettingsToJson(opened->document()->solverSettings().global),
             skelfit::globalSettingsToJson(skelfit::GlobalSettings{}));
  }

  void theTrajectoryInASegmentsReferentialIsDrawnWithItsFittedSphere() {
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    const skelfit::MarkerTrial& trial = *document()->trial();
    const FittedMarker fitted = fittedMarker();
    QVERIFY(fitted.marker >= 0);
    skelfit::app::SceneView* view = window_->sceneView();
    document()->setSelectedMarker(fitted.marker);
    const int frame = trial.frameCount() / 2;
    document()->setCurrentFrame(frame);
    QComboBox* combo = window_->trajectoryReferentialCombo();
    combo->setCurrentIndex(combo->findData(fitted.segment));
    QCOMPARE(view->trajectoryReferential(), fitted.segment);
    QVERIFY2(view->referentialProblem().isEmpty(), qPrintable(view->referentialProblem()));
    QCOMPARE(view->trajectorySampleCount(), 0);  // the world trajectory gives way

    // The referential the local stage makes of the segment's markers.
    std::vector<skelfit::Track> tracks;
    std::vector<double> weights;
    for (int m = 0; m < trial.markerCount(); ++m) {
      const skelfit::MarkerAssignment& a = fit->local.assignments[m];
      if (a.segment != fitted.segment || trial.seenCount(m) == 0) continue;
      skelfit::Track track;
      for (int f = 0; f < trial.frameCount(); ++f) track.push_back(trial.position(f, m));
      tracks.push_back(track);
      weights.push_back(
          std::max(a.weight * (a.noisy ? fit->request.local.noisyWeight : 1.0), 1e-3));
    }
    std::vector<const skelfit::Track*> pointers;
    for (const skelfit::Track& track : tracks) pointers.push_back(&track);
    skelfit::SegmentReferential referential;
    QVERIFY(referential.calibrate(pointers, weights, nullptr));
    QVERIFY(referential.has(frame));
    const Eigen::Isometry3d pose = referential.labFromSegment(frame);

    // The path: every frame's position in the referential, carried by the current pose.
    std::vector<Eigen::Vector3d> expected;
    for (int f = 0; f < trial.frameCount(); ++f) {
      if (trial.isMissing(f, fitted.marker) || !referential.has(f)) continue;
      expected.push_back(
          pose * (referential.labFromSegment(f).inverse() * trial.position(f, fitted.marker)));
    }
    const skelfit::viz::RotationFitActor& actor = view->referentialActor();
    QVERIFY(actor.isVisible());
    const std::vector<Eigen::Vector3d> drawn = actor.pathPoints();
    QVERIFY(expected.size() > 100);
    QCOMPARE(drawn.size(), expected.size());
    for (size_t i = 0; i < drawn.size(); ++i) QVERIFY(drawn[i] == expected[i]);

    // The sphere, its centre and the joint, as the local stage found them.
    QCOMPARE(actor.fitShape(), skelfit::viz::FitShape::kSphere);
    QVERIFY(actor.fitCentre() == pose * fitted.fit.centre);
    QCOMPARE(actor.fitRadius(), fitted.fit.radius);
    QVERIFY(actor.joint().has_value());
    QVERIFY(*actor.joint() == pose * fitted.jointLocal);
    // The marker of the adjacent segment moves on that sphere (Fig. 6): its distance to the
    // drawn centre stays near the radius.
    double worst = 0.0;
    for (const Eigen::Vector3d& p : drawn) {
      worst = std::max(worst, std::abs((p - actor.fitCentre()).norm() - actor.fitRadius()));
    }
    QVERIFY2(worst < 15.0, qPrintable(QString::number(worst)));

    // Kept for inspection beside the test's other files.
    view->renderNow();
    QVERIFY(view->grabView().save(directory_ + "/referential.png"));

    // The path follows the segment from frame to frame.
    QVERIFY(referential.has(frame + 10));
    document()->setCurrentFrame(frame + 10);
    QVERIFY(actor.fitCentre() == referential.labFromSegment(frame + 10) * fitted.fit.centre);

    combo->setCurrentIndex(combo->findData(-1));
    QVERIFY(!actor.isVisible());
    QVERIFY(view->trajectorySampleCount() > 0);
    document()->setCurrentFrame(frame);
  }

  void anEditedWeightMovesTheJointCentreAtOnce() {
    const std::shared_ptr<const FitSolution> fit = document()->fitSolution();
    const skelfit::MarkerTrial& trial = *document()->trial();
    const FittedMarker fitted = fittedMarker(2);
    QVERIFY(fitted.marker >= 0);
    skelfit::app::SceneView* view = window_->sceneView();
    skelfit::app::JointPreview* preview = window_->jointPreview();
    const int frame = document()->currentFrame();
    QVERIFY(fit->local.joints[fitted.joint].positions[frame].allFinite());

    auto estimated = [&](double weight) {
      std::vector<skelfit::MarkerAssignment> assignments = fit->local.assignments;
      assignments[fitted.marker].weight = weight;
      return skelfit::estimateJoints(trial, *document()->skeletonTemplate(), assignments,
                                     fit->request.local, nullptr);
    };
    auto centresAt = [frame](const std::vector<skelfit::JointEstimate>& joints) {
      std::vector<Eigen::Vector3d> centres;
      for (const skelfit::JointEstimate& joint : joints) {
        if (joint.positions[frame].allFinite()) centres.push_back(joint.positions[frame]);
      }
      return centres;
    };
    const std::vector<Eigen::Vector3d> fitted0 = centresAt(fit->local.joints);
    QVERIFY(view->drawnCentres() == fitted0);

    // The centres are drawn larger than a few millimetres, over the skeleton's joint spheres and
    // the envelope (issue 16: 9 mm dots hidden inside the 18 mm joints): in the picture, the
    // white of the centres covers pixels that are not white without them.
    QVERIFY(view->skeletonBoneCount() > 0);
    QVERIFY(view->centreRadius() >= 10.0);
    QVERIFY(view->centresDrawnOver());
    view->renderNow();
    const QImage withCentres = view->grabView();
    view->setCentresVisible(false);
    view->renderNow();
    const QImage withoutCentres = view->grabView();
    view->setCentresVisible(true);
    QVERIFY(!withCentres.isNull() && withCentres.size() == withoutCentres.size());
    auto white = [](QRgb c) {
      const int low = std::min({qRed(c), qGreen(c), qBlue(c)});
      const int high = std::max({qRed(c), qGreen(c), qBlue(c)});
      return low > 200 && high - low < 30;
    };
    int shown = 0;
    for (int y = 0; y < withCentres.height(); ++y) {
      for (int x = 0; x < withCentres.width(); ++x) {
        if (white(withCentres.pixel(x, y)) && !white(withoutCentres.pixel(x, y))) ++shown;
      }
    }
    withCentres.save(directory_ + "/centres.png");
    std::printf("centres: %d drawn, %d pixels of theirs in the view (%dx%d)\n",
                view->drawnCentreCount(), shown, withCentres.width(), withCentres.height());
    QVERIFY2(shown > 8 * view->drawnCentreCount(), qPrintable(QString::number(shown)));

    // Through the weights table, as the user edits it.
    skelfit::app::MarkerWeightsModel* model = window_->markerWeightsPanel()->model();
    const QModelIndex cell =
        model->index(fitted.marker, skelfit::app::MarkerWeightsModel::kWeightColumn);
    QCOMPARE(model->data(cell, skelfit::app::MarkerWeightsModel::kMarkerIndexRole).toInt(),
             fitted.marker);
    QSignalSpy changed(preview, &skelfit::app::JointPreview::previewChanged);
    QElapsedTimer clock;
    clock.start();
    QVERIFY(model->setData(cell, 0.25));
    preview->waitForFinished();
    const double firstMs = clock.nsecsElapsed() / 1e6;
    QVERIFY(changed.count() >= 1);
    QVERIFY(std::find(preview->affectedJoints().begin(), preview->affectedJoints().end(),
                      fitted.joint) != preview->affectedJoints().end());
    const std::vector<skelfit::JointEstimate> quarter = estimated(0.25);
    QVERIFY(view->drawnCentres() == centresAt(quarter));
    {
      // The status bar says how far the edit moved the centres: the joint that moved most, its
      // mean move over the frames.
      double largest = 0.0;
      std::string mostMoved;
      for (const skelfit::JointEstimate& joint : quarter) {
        for (const skelfit::JointEstimate& before : fit->local.joints) {
          if (before.articulation != joint.articulation) continue;
          double sum = 0.0;
          int count = 0;
          for (size_t f = 0; f < joint.positions.size(); ++f) {
            if (!joint.positions[f].allFinite() || !before.positions[f].allFinite()) continue;
            sum += (joint.positions[f] - before.positions[f]).norm();
            ++count;
          }
          if (count > 0 && sum / count > largest) {
            largest = sum / count;
            mostMoved = joint.name;
          }
        }
      }
      const QString status = window_->statusBar()->currentMessage();
      QVERIFY2(status.startsWith(QStringLiteral("Centre of %1 moved %2 mm")
                                   .arg(QString::fromStdString(mostMoved))
                                   .arg(largest, 0, 'f', 1)),
               qPrintable(status));
    }
    // The joint of the trajectory in the segment's referential moves too.
    QComboBox* combo = window_->trajectoryReferentialCombo();
    document()->setSelectedMarker(fitted.marker);
    combo->setCurrentIndex(combo->findData(fitted.segment));
    const skelfit::viz::RotationFitActor& actor = view->referentialActor();
    QVERIFY(actor.joint().has_value());
    const std::optional<skelfit::app::ReferentialTrajectory> referential =
        skelfit::app::referentialTrajectory(*document(), fitted.marker, fitted.segment, nullptr);
    QVERIFY(referential && referential->poseAt(frame));
    bool compared = false;
    for (const skelfit::JointDirection& direction : quarter[fitted.joint].directions) {
      if (direction.referential != fitted.segment) continue;
      QVERIFY(*actor.joint() == *referential->poseAt(frame) * direction.local);
      QVERIFY(!(direction.local == fitted.jointLocal));
      compared = true;
    }
    QVERIFY(compared);
    combo->setCurrentIndex(combo->findData(-1));
    const double moved =
        (quarter[fitted.joint].positions[frame] - fit->local.joints[fitted.joint].positions[frame])
            .norm();
    std::printf("weight 1 -> 0.25 on %s moves joint %s by %.3f mm\n",
                trial.labels()[fitted.marker].c_str(), quarter[fitted.joint].name.c_str(), moved);
    QVERIFY(moved > 1e-6);

    // Weight 0: the marker's fits no longer count.
    clock.restart();
    QVERIFY(model->setData(cell, 0.0));
    preview->waitForFinished();
    std::printf(
        "preview: joints re-estimated %.0f ms and %.0f ms after a weight edit (%d frames)\n",
        firstMs, clock.nsecsElapsed() / 1e6, trial.frameCount());
    const std::vector<skelfit::JointEstimate> none = estimated(0.0);
    QVERIFY(view->drawnCentres() == centresAt(none));
    int fits = 0;
    for (const skelfit::JointEstimate& joint : *preview->joints()) {
      for (const skelfit::JointDirection& direction : joint.directions) {
        for (const skelfit::CentreFit& centre : direction.fits) {
          if (centre.marker != fitted.marker) continue;
          ++fits;
          QCOMPARE(centre.weight, 0.0);
        }
      }
    }
    QVERIFY(fits > 0);

    // Undone back to the fit's weight: the fit's centres again.
    document()->undoStack()->undo();
    document()->undoStack()->undo();
    preview->waitForFinished();
    QVERIFY(preview->joints() == nullptr);
    QVERIFY(view->drawnCentres() == fitted0);
  }

  // Issue 16: the lists showed markers unassigned that the fit then used. Two markers renamed out
  // of the marker set: before the fit, the Markers and Weights lists show the segments of their
  // rigid sets, and those are the segments the fit puts them on.
  void theListsShowTheRigidSetSegmentsTheFitThenUses() {
    skelfit::MarkerTrial renamed = skelfit::readTrial(gymPath_.toStdString());
    std::vector<int> wands;
    for (int m = 0; m < renamed.markerCount(); ++m) {
      if (renamed.labels()[m] == "LUPA" || renamed.labels()[m] == "RTHI") {
        renamed.setLabel(m, "WAND" + std::to_string(wands.size() + 1));
        wands.push_back(m);
      }
    }
    QCOMPARE(wands.size(), size_t{2});
    const QString path = directory_ + "/renamed.c3d";
    skelfit::writeC3d(renamed, path.toStdString());
    std::unique_ptr<MainWindow> window = openWindow(path);
    QVERIFY(window != nullptr);
    Document* document = window->document();
    QTRY_VERIFY_WITH_TIMEOUT(!document->partition().sets.empty(), 60000);
    std::vector<QString> shown;
    for (int m = 0; m < renamed.markerCount(); ++m) {
      shown.push_back(document->segmentByRigidSetOfMarker(m));
      if (!shown.back().isEmpty()) {
        QCOMPARE(window->markerListModel()
                     ->index(m, skelfit::app::MarkerListModel::kSegmentColumn)
                     .data()
                     .toString(),
                 shown.back() + " (rigid set)");
      }
    }
    for (int m : wands) QVERIFY2(!shown[m].isEmpty(), renamed.labels()[m].c_str());
    QVERIFY2(window->assignmentSummary().contains("the next fit also puts 2 marker(s)"),
             qPrintable(window->assignmentSummary()));

    SolverPanel* panel = window->solverPanel();
    panel->setStages(FitStages::kLocal);
    QSignalSpy finished(panel, &SolverPanel::fitFinished);
    QVERIFY(panel->run());
    QVERIFY(finished.wait(300000));
    QVERIFY2(finished.front().at(0).toBool(), qPrintable(finished.front().at(1).toString()));
    const std::shared_ptr<const FitSolution> fit = document->fitSolution();
    QVERIFY(fit != nullptr);
    for (int m = 0; m < renamed.markerCount(); ++m) {
      const skelfit::MarkerAssignment& used = fit->local.assignments[m];
      const QString byFit =
          used.source == "partition"
              ? QString::fromStdString(fit->skeleton().articulation(used.segment).name)
              : QString();
      QCOMPARE(byFit, shown[m]);
      QCOMPARE(document->segmentByRigidSetOfMarker(m), shown[m]);
    }
    std::printf("renamed markers: %s on %s, %s on %s (rigid sets)\n",
                renamed.labels()[wands[0]].c_str(), qPrintable(shown[wands[0]]),
                renamed.labels()[wands[1]].c_str(), qPrintable(shown[wands[1]]));
  }

  void cleanupTestCase() { window_.reset(); }
};

int main(int argc, char** argv) {
  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioAnalysisTest");
  AnalysisTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_analysis.moc"
