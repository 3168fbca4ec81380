// The studio's Trials panel: a generated actor calibrated with `skelfit fit --project`, two
// further takes of other motions added in the panel (undo/redo), solved in the background with
// the fitted skeleton (the same poses as solveTrial run directly, the joint centres as close to
// the truth as the CLI's), cancelled (nothing changes), viewed in place of the gym, exported
// (the files `skelfit solve` writes, byte for byte), made stale by a re-fit; a missing trial file
// shows as missing and fails to solve, naming the file.

#include <QAbstractItemModelTester>
#include <QBrush>
#include <QDir>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalSpy>
#include <QUndoStack>
#include <QtTest>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "TestSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/SolverSettings.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/panels/SolverPanel.h"
#include "skelfit/app/jobs/TrialSolveRunner.h"
#include "skelfit/app/models/TrialsModel.h"
#include "skelfit/app/panels/TrialsPanel.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/TrialSolve.h"

using skelfit::SolveStatus;
using skelfit::TrialState;
using skelfit::app::Document;
using skelfit::app::MainWindow;
using skelfit::app::TrialsModel;
using skelfit::app::TrialsPanel;
namespace fs = std::filesystem;

namespace {

// Joints whose centres the markers determine (as the CLI's tests evaluate them).
const char* kEvaluatedJoints[] = {"LeftUpLeg",   "RightUpLeg",   "LeftLeg",  "RightLeg",
                                  "LeftFoot",    "RightFoot",    "LeftArm",  "RightArm",
                                  "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};

skelfit::test::GymOptions takeOptions(skelfit::test::GymMotion motion, unsigned take) {
  skelfit::test::GymOptions options = skelfit::test::studioGymOptions();
  options.take = take;
  options.motion = motion;
  options.durationSeconds = take == 0 ? options.durationSeconds : 4.0;
  options.gapFraction = take == 0 ? options.gapFraction : 0.02;
  return options;
}

// Mean over the evaluated joints of each joint's RMS distance to the truth (mm), from joint
// positions per frame indexed as `skeleton`'s articulations.
double jointRms(const std::vector<std::vector<Eigen::Vector3d>>& joints,
                const skelfit::SkeletonTemplate& skeleton, const skelfit::test::GymTrial& truth) {
  double sum = 0.0;
  for (const char* name : kEvaluatedJoints) {
    sum += skelfit::test::jointTrackRms(joints, skeleton.find(name), truth.truth.joints,
                                        truth.truth.skeleton.find(name));
  }
  return sum / std::size(kEvaluatedJoints);
}

nlohmann::json reportWithoutTimings(const fs::path& file) {
  nlohmann::json report = nlohmann::json::parse(skelfit::test::readFileBytes(file));
  report.erase("timings");
  return report;
}

}  // namespace

class TrialsTest : public QObject {
  Q_OBJECT

 private:
  fs::path directory_;
  fs::path project_;
  skelfit::test::GymTrial gym_, walk_, squat_;
  std::unique_ptr<MainWindow> window_;
  std::unique_ptr<QAbstractItemModelTester> tester_;

  Document* document() const { return window_->document(); }
  TrialsPanel* panel() const { return window_->trialsPanel(); }
  TrialsModel* model() const { return panel()->model(); }
  QString walkFile() const { return QString::fromStdString((directory_ / "walk.c3d").string()); }
  QString squatFile() const { return QString::fromStdString((directory_ / "squat.c3d").string()); }
  TrialState state(const std::string& id) const {
    return static_cast<TrialState>(
        model()->index(model()->rowOf(id), 0).data(TrialsModel::kStateRole).toInt());
  }

  bool solveAllAndWait(QString* message) {
    QSignalSpy finished(panel(), &TrialsPanel::solveFinished);
    QString why;
    if (!panel()->solveAll(&why)) {
      *message = why;
      return false;
    }
    if (!finished.wait(300000)) return false;
    *message = finished.front().at(1).toString();
    return finished.front().at(0).toBool();
  }

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("trials").toStdString();
    gym_ = skelfit::test::writeStudioGym(directory_ / "gym.c3d",
                                         takeOptions(skelfit::test::GymMotion::kRangeOfMotion, 0));
    walk_ = skelfit::test::generateGym(takeOptions(skelfit::test::GymMotion::kWalk, 1));
    squat_ = skelfit::test::generateGym(takeOptions(skelfit::test::GymMotion::kReachAndSquat, 2));
    skelfit::writeC3d(walk_.trial, directory_ / "walk.c3d");
    skelfit::writeC3d(squat_.trial, directory_ / "squat.c3d");
    project_ = directory_ / "actor.skelfit";
    const skelfit::test::CommandResult fit =
        skelfit::test::runSkelfit({"fit", (directory_ / "gym.c3d").string(), "--project",
                                   project_.string(), "--out", (directory_ / "fit").string()});
    QVERIFY2(fit.exitCode == 0, fit.standardError.c_str());

    window_ = std::make_unique<MainWindow>();
    window_->setInteractive(false);
    window_->setRecordsRecentFiles(false);
    window_->resize(1400, 900);
    window_->show();
    QVERIFY(QTest::qWaitForWindowExposed(window_.get()));
    tester_ = std::make_unique<QAbstractItemModelTester>(
        model(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QSignalSpy loaded(window_.get(), &MainWindow::loadFinished);
    window_->openFile(QString::fromStdString(project_.string()));
    window_->waitForLoad();
    QCOMPARE(loaded.count(), 1);
    QVERIFY2(loaded.front().at(0).toBool(), qPrintable(loaded.front().at(1).toString()));
    QVERIFY(document()->fittedSkeleton() != nullptr);
    QCOMPARE(model()->rowCount(), 0);
  }

  void solvingNeedsAFittedSkeleton() {
    Document empty;
    TrialsPanel alone;
    alone.setDocument(&empty);
    QString why;
    QVERIFY(!alone.solveAll(&why));
    QVERIFY2(why.contains("no fitted skeleton"), qPrintable(why));
    QVERIFY(!alone.solveAllButton()->isEnabled());
  }

  // The reopened project's fit, judged in the Solver dock's bar, reads as its report.json says.
  void theSavedFitIsJudgedAsItsReportSays() {
    const std::optional<skelfit::app::QualityAssessment>& judged =
        window_->solverPanel()->quality();
    QVERIFY(judged.has_value());
    const nlohmann::json report =
        nlohmann::json::parse(skelfit::test::readFileBytes(directory_ / "fit" / "report.json"));
    QCOMPARE(QString::fromStdString(report["quality"]["state"].get<std::string>()), judged->word());
    QCOMPARE(QString::fromStdString(report["quality"]["state"].get<std::string>()),
             QStringLiteral("good"));
    QStringList reasons;
    for (const auto& reason : report["quality"]["reasons"]) {
      reasons << QString::fromStdString(reason.get<std::string>());
    }
    QCOMPARE(reasons, judged->reasons);
    QVERIFY(window_->solverPanel()->progressBar()->format().contains("good"));
  }

  void addingTrialsIsAnUndoableEdit() {
    const int undoBefore = document()->undoStack()->count();
    QVERIFY(panel()->addTrials({walkFile(), squatFile()}));
    QCOMPARE(document()->undoStack()->count(), undoBefore + 1);
    QCOMPARE(model()->rowCount(), 2);
    QCOMPARE(model()->idOf(0), std::string("walk"));
    QCOMPARE(model()->idOf(1), std::string("squat"));
    QCOMPARE(state("walk"), TrialState::kNotSolved);
    QCOMPARE(model()->index(0, TrialsModel::kStateColumn).data().toString(),
             QStringLiteral("not solved"));
    QCOMPARE(model()->index(0, TrialsModel::kFileColumn).data().toString(), walkFile());
    QVERIFY(document()->isModified());
    // The same file twice is refused, naming it and the trial that has it.
    QString why;
    QVERIFY(!panel()->addTrials({walkFile()}, &why));
    QCOMPARE(why, walkFile() + QStringLiteral(": already in the project as \"walk\""));
    QCOMPARE(model()->rowCount(), 2);

    document()->undoStack()->undo();
    QCOMPARE(model()->rowCount(), 0);
    QVERIFY(document()->projectForSaving().trials.empty());
    document()->undoStack()->redo();
    QCOMPARE(model()->rowCount(), 2);
    const skelfit::Project saved = document()->projectForSaving();
    QCOMPARE(saved.trials.size(), size_t{2});
    QCOMPARE(saved.trials[0].file.sha256,
             skelfit::referenceTrialFile(walkFile().toStdString()).sha256);
  }

  void cancelLeavesTheStatesUnchanged() {
    QSignalSpy finished(panel(), &TrialsPanel::solveFinished);
    // Cancel as soon as the run starts (before its first trial), as a click on Cancel would.
    const QMetaObject::Connection cancelAtStart =
        connect(panel()->runner(), &skelfit::app::TrialSolveRunner::runningChanged, this,
                [this](bool running) {
                  if (running) panel()->cancelButton()->click();
                });
    QVERIFY(panel()->solveAll());
    disconnect(cancelAtStart);
    QVERIFY(panel()->isRunning());
    QVERIFY(!panel()->solveAllButton()->isEnabled());
    panel()->waitForFinished();
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    QVERIFY2(finished.front().at(1).toString().contains("cancelled"),
             qPrintable(finished.front().at(1).toString()));
    QCOMPARE(state("walk"), TrialState::kNotSolved);
    QCOMPARE(state("squat"), TrialState::kNotSolved);
    QVERIFY(panel()->solvedTrial("walk") == nullptr);
    QVERIFY(panel()->solveAllButton()->isEnabled());
  }

  void solvingAllGivesWhatSolveTrialGivesAndTheTruth() {
    QSignalSpy progress(panel()->progressBar(), &QProgressBar::valueChanged);
    QString message;
    QElapsedTimer clock;
    clock.start();
    QVERIFY2(solveAllAndWait(&message), qPrintable(message));
    const double seconds = clock.elapsed() / 1000.0;
    QVERIFY(progress.count() > 2);
    QCOMPARE(state("walk"), TrialState::kSolved);
    QCOMPARE(state("squat"), TrialState::kSolved);
    // Solved here: judged by the residual (the RMS column) and the frames not posed.
    QCOMPARE(model()->index(1, TrialsModel::kStateColumn).data().toString(),
             QStringLiteral("solved \u2014 good"));
    for (const char* id : {"walk", "squat"}) {
      const int row = model()->rowOf(id);
      const auto solved = panel()->solvedTrial(id);
      QVERIFY(solved != nullptr);
      QCOMPARE(model()->index(row, TrialsModel::kRmsColumn).data().toString(),
               QString::number(solved->solution.motion.rms, 'f', 2));
      QCOMPARE(model()->index(row, 0).data(TrialsModel::kQualityRole).toInt(),
               static_cast<int>(skelfit::app::Quality::kGood));
    }
    {
      // With limits the walk's residual exceeds, it reads bad, in red, saying why.
      const int row = model()->rowOf("walk");
      const double rms = panel()->solvedTrial("walk")->solution.motion.rms;
      skelfit::app::SolverSettings strict = document()->solverSettings();
      strict.quality.markerRmsCheckMm = rms / 4;
      strict.quality.markerRmsBadMm = rms / 2;
      document()->undoStack()->push(
          new skelfit::app::SolverSettingsEditCommand(document(), strict, "strict"));
      const QModelIndex state = model()->index(row, TrialsModel::kStateColumn);
      QCOMPARE(state.data().toString(), QStringLiteral("solved \u2014 bad"));
      QCOMPARE(state.data(Qt::ForegroundRole).value<QBrush>().color(),
               skelfit::app::qualityColor(skelfit::app::Quality::kBad));
      QVERIFY2(state.data(Qt::ToolTipRole).toString().contains("marker RMS"),
               qPrintable(state.data(Qt::ToolTipRole).toString()));
      document()->undoStack()->undo();
      QCOMPARE(state.data().toString(), QStringLiteral("solved \u2014 good"));
    }
    // The solve state is recorded in the project with the skeleton's digest.
    const skelfit::Project project = document()->projectForSaving();
    const std::string digest = skelfit::skeletonSha256(*document()->fittedSkeleton());
    QCOMPARE(project.trials[0].solve.status, SolveStatus::kSolved);
    QCOMPARE(project.trials[0].solve.skeletonSha256, digest);

    // solveTrial run directly with the project's skeleton and settings: the same poses.
    const auto solved = panel()->solvedTrial("walk");
    QVERIFY(solved != nullptr);
    skelfit::TrialSolveSettings settings;
    settings.motion = skelfit::globalSettingsFromJson(project.solver.global, project_.string());
    const skelfit::TrialSolution direct = skelfit::solveTrial(
        skelfit::readTrial(walkFile().toStdString()), *document()->fittedSkeleton(), settings);
    QCOMPARE(solved->solution.motion.poses.size(), direct.motion.poses.size());
    QVERIFY(solved->solution.motion.posed == direct.motion.posed);
    for (size_t f = 0; f < direct.motion.poses.size(); ++f) {
      const skelfit::Pose& a = solved->solution.motion.poses[f];
      const skelfit::Pose& b = direct.motion.poses[f];
      QVERIFY(a.rootPosition == b.rootPosition);
      QVERIFY(a.rootOrientation.coeffs() == b.rootOrientation.coeffs());
      QVERIFY(a.dofValues == b.dofValues);
    }
    QCOMPARE(solved->solution.motion.rms, direct.motion.rms);

    // The joint centres are as close to the truth as the gym's fit (the CLI's tolerance).
    std::vector<std::string> names;
    const auto gymJoints = skelfit::test::readJointsCsv(directory_ / "fit" / "joints.csv", &names);
    const double gym = jointRms(gymJoints, *document()->fittedSkeleton(), gym_);
    const double walk = jointRms(solved->motion->joints, *document()->fittedSkeleton(), walk_);
    const double squat = jointRms(panel()->solvedTrial("squat")->motion->joints,
                                  *document()->fittedSkeleton(), squat_);
    const int frames = walk_.trial.frameCount() + squat_.trial.frameCount();
    std::printf(
        "solve all: %d frames of 2 trials in %.2f s from Solve All to the states shown "
        "(%.0f frames/s; solveTrial alone: walk %.0f frames/s)\n",
        frames, seconds, frames / seconds,
        walk_.trial.frameCount() / solved->solution.motion.timings.back().second);
    std::printf("joint-centre RMS (mean of %zu joints): gym %.2f mm, walk %.2f mm, squat %.2f mm\n",
                std::size(kEvaluatedJoints), gym, walk, squat);
    // Measured 0.52, 0.56 and 0.50 mm (0.91, 0.94 and 0.87 before a clean fit's per-frame pose
    // priors were weakened): at this noise the walk's few hundredths of a millimetre above the
    // gym are its own data, so 5 % or 0.1 mm.
    QVERIFY(walk <= std::max(1.05 * gym, gym + 0.1));
    QVERIFY(squat <= std::max(1.05 * gym, gym + 0.1));
  }

  void aSolvedTrialIsViewedInPlaceOfTheGym() {
    const std::shared_ptr<const skelfit::MarkerTrial> gymTrial = document()->trial();
    const int undoCount = document()->undoStack()->count();
    const auto solved = panel()->solvedTrial("walk");
    QVERIFY(panel()->viewTrial("walk"));
    QCOMPARE(document()->viewedSessionTrial(), std::string("walk"));
    QVERIFY(document()->trial() == solved->trial);
    QCOMPARE(document()->frameCount(), walk_.trial.frameCount());
    QVERIFY(document()->skeletonMotion() == solved->motion);
    QVERIFY(document()->fitSolution() == nullptr);
    QVERIFY(!window_->solverPanel()->isEnabled());
    // The view names the trial shown, not only the project (issue 16).
    const QString shown = window_->sceneView()->annotationText();
    QVERIFY2(shown.startsWith(QFileInfo(document()->trialPath()).fileName() +
                              QStringLiteral(" (session trial of ") + document()->displayName()),
             qPrintable(shown));
    document()->setCurrentFrame(100);
    QCOMPARE(document()->skeletonJoints(100), solved->motion->joints[100]);
    QCOMPARE(document()->gymTrialPath(), QString::fromStdString((directory_ / "gym.c3d").string()));
    panel()->viewGym();
    QVERIFY(document()->viewedSessionTrial().empty());
    QVERIFY(document()->trial() == gymTrial);
    QCOMPARE(document()->undoStack()->count(), undoCount);
    QVERIFY(window_->solverPanel()->isEnabled());
  }

  void exportWritesWhatSkelfitSolveWrites() {
    QVERIFY(window_->saveAs(QString::fromStdString(project_.string())));
    const skelfit::Project saved = skelfit::loadProject(project_);
    QCOMPARE(saved.trials.size(), size_t{2});
    QCOMPARE(saved.trials[0].solve.status, SolveStatus::kSolved);
    const QString out = QString::fromStdString((directory_ / "exported").string());
    QVERIFY(panel()->exportTrial("walk", out));
    const skelfit::test::CommandResult solve = skelfit::test::runSkelfit(
        {"solve", "--project", project_.string(), "walk", "--out", (directory_ / "cli").string()});
    QVERIFY2(solve.exitCode == 0, solve.standardError.c_str());
    const fs::path cli = directory_ / "cli" / "walk";
    for (const char* name : {"skeleton.bvh", "joints.csv", "filled.c3d"}) {
      const std::string studio = skelfit::test::readFileBytes(directory_ / "exported" / name);
      QVERIFY2(!studio.empty(), name);
      QVERIFY2(studio == skelfit::test::readFileBytes(cli / name), name);
    }
    // report.json: the same but for the timings of the run.
    QVERIFY(reportWithoutTimings(directory_ / "exported" / "report.json") ==
            reportWithoutTimings(cli / "report.json"));
  }

  // Issue 16: a trial of another actor solved at 51 mm RMS read "solved" like a good one. It
  // reads bad in the dock, in red, and its exported report and `skelfit solve`'s say the same.
  void aTrialOfAnotherActorIsBadInTheDockAndInTheReports() {
    skelfit::test::GymOptions options = takeOptions(skelfit::test::GymMotion::kWalk, 1);
    options.seed += 40;
    options.scale = 1.25;
    const fs::path file = directory_ / "other-actor.c3d";
    skelfit::writeC3d(skelfit::test::generateGym(options).trial, file);
    const int undoBefore = document()->undoStack()->index();
    QVERIFY(panel()->addTrials({QString::fromStdString(file.string())}));
    const std::string id = model()->idOf(model()->rowCount() - 1);
    QCOMPARE(id, std::string("other-actor"));
    QSignalSpy finished(panel(), &TrialsPanel::solveFinished);
    QString why;
    QVERIFY2(panel()->solve({id}, &why), qPrintable(why));
    QVERIFY(finished.wait(300000));
    QCOMPARE(state(id), TrialState::kSolved);
    const int row = model()->rowOf(id);
    const QModelIndex stateCell = model()->index(row, TrialsModel::kStateColumn);
    QCOMPARE(stateCell.data().toString(), QStringLiteral("solved \u2014 bad"));
    QCOMPARE(stateCell.data(Qt::ForegroundRole).value<QBrush>().color(),
             skelfit::app::qualityColor(skelfit::app::Quality::kBad));
    const std::optional<skelfit::app::QualityAssessment> judged = model()->qualityOf(row);
    QVERIFY(judged.has_value());
    const double rms = panel()->solvedTrial(id)->solution.motion.rms;
    std::printf("another actor solved with this one's skeleton: marker RMS %.2f mm, %s\n", rms,
                qPrintable(judged->word()));
    QVERIFY2(stateCell.data(Qt::ToolTipRole).toString().contains(judged->reasons.front()),
             qPrintable(stateCell.data(Qt::ToolTipRole).toString()));

    // The exported report and the CLI's (the file solved outside the project) say the same.
    const QString exported = QString::fromStdString((directory_ / "other-exported").string());
    QVERIFY(panel()->exportTrial(id, exported));
    const nlohmann::json report = nlohmann::json::parse(
        skelfit::test::readFileBytes(directory_ / "other-exported" / "report.json"));
    QCOMPARE(QString::fromStdString(report["quality"]["state"].get<std::string>()),
             QStringLiteral("bad"));
    QStringList reasons;
    for (const auto& reason : report["quality"]["reasons"]) {
      reasons << QString::fromStdString(reason.get<std::string>());
    }
    QCOMPARE(reasons, judged->reasons);
    QCOMPARE(QString::fromStdString(report["quality"]["advice"].get<std::string>()),
             judged->advice);
    const skelfit::test::CommandResult solve = skelfit::test::runSkelfit(
        {"solve", "--project", project_.string(), file.string(), "--out",
         (directory_ / "other-cli").string()});
    QVERIFY2(solve.exitCode == 0, solve.standardError.c_str());
    const nlohmann::json cli = nlohmann::json::parse(
        skelfit::test::readFileBytes(directory_ / "other-cli" / "other-actor" / "report.json"));
    QVERIFY2(cli["quality"] == report["quality"], cli["quality"].dump().c_str());

    while (document()->undoStack()->index() > undoBefore) document()->undoStack()->undo();
    QCOMPARE(model()->rowCount(), 2);
  }

  void aRefitMakesTheSolvedTrialsStale() {
    skelfit::app::FitRequest request;
    request.stages = skelfit::app::FitStages::kLocalAndGlobal;
    request.global.lengthPriorWeight = 0.5;
    std::optional<skelfit::app::FitSolution> fit = skelfit::app::solveFit(
        *document()->trial(), *document()->skeletonTemplate(), *document()->markerSet(), request);
    QVERIFY(fit.has_value());
    document()->setFitSolution(std::make_shared<const skelfit::app::FitSolution>(std::move(*fit)));
    QCOMPARE(state("walk"), TrialState::kStale);
    QCOMPARE(state("squat"), TrialState::kStale);
    QCOMPARE(model()->index(0, TrialsModel::kStateColumn).data().toString(),
             QStringLiteral("stale"));
    QVERIFY(panel()->solvedTrial("walk") == nullptr);
    QString why;
    QVERIFY(
        !panel()->exportTrial("walk", QString::fromStdString((directory_ / "x").string()), &why));
    QVERIFY2(why.contains("solve it first"), qPrintable(why));
    QVERIFY(!fs::exists(directory_ / "x"));
  }

  void aMissingTrialShowsAsMissingAndFailsNamingTheFile() {
    const fs::path lost = directory_ / "elsewhere" / "lost.c3d";
    fs::create_directories(lost.parent_path());
    fs::copy_file(directory_ / "squat.c3d", lost);
    QVERIFY(panel()->addTrials({QString::fromStdString(lost.string())}));
    fs::remove(lost);
    model()->refresh();
    const int row = model()->rowOf("lost");
    QVERIFY(row >= 0);
    QCOMPARE(model()->index(row, TrialsModel::kFileColumn).data().toString(),
             QString::fromStdString(lost.string()) + QStringLiteral(" (missing)"));
    QCOMPARE(model()->index(row, 0).data(TrialsModel::kFileStatusRole).toInt(),
             static_cast<int>(skelfit::TrialStatus::kMissing));
    QSignalSpy finished(panel(), &TrialsPanel::solveFinished);
    QVERIFY(panel()->solve({"lost"}));
    QVERIFY(finished.wait(60000));
    QCOMPARE(finished.front().at(0).toBool(), false);
    QCOMPARE(state("lost"), TrialState::kFailed);
    const std::string message = document()->sessionTrials()[row].solve.message;
    QCOMPARE(message, "trial \"lost\" (" + lost.string() + "): the file is missing");
    QVERIFY(finished.front().at(1).toString().contains(QString::fromStdString(lost.string())));
    QCOMPARE(model()->index(row, TrialsModel::kStateColumn).data(Qt::ToolTipRole).toString(),
             QString::fromStdString(message));
  }

  void removingAndRelinkingAreUndoable() {
    const fs::path moved = directory_ / "moved" / "walk.c3d";
    fs::create_directories(moved.parent_path());
    fs::copy_file(directory_ / "walk.c3d", moved);
    QVERIFY(panel()->relinkTrial("walk", QString::fromStdString(moved.string())));
    QCOMPARE(document()->sessionTrials()[0].file.path, moved);
    document()->undoStack()->undo();
    QCOMPARE(document()->sessionTrials()[0].file.path, directory_ / "walk.c3d");
    QVERIFY(panel()->removeTrial("squat"));
    QCOMPARE(model()->rowOf("squat"), -1);
    document()->undoStack()->undo();
    QCOMPARE(model()->rowOf("squat"), 1);
    // The solve state (stale after the re-fit) survived the undo.
    QCOMPARE(state("squat"), TrialState::kStale);
  }

  void cleanupTestCase() {
    tester_.reset();
    window_.reset();
  }
};

QTEST_MAIN(TrialsTest)
#include "test_studio_trials.moc"
