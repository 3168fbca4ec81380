#include "skelfit/app/jobs/TrialSolveRunner.h"

#include <QCoreApplication>
#include <exception>
#include <utility>

#include "skelfit/app/jobs/BackgroundRunner.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Sha256.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::app {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

QString tr(const char* text) { return QCoreApplication::translate("TrialSolveRunner", text); }

// Why a session trial's file cannot be solved as recorded, or an empty string.
std::string fileProblem(const SessionTrial& trial, const fs::path& searchDirectory) {
  const TrialCheck check = checkTrial(trial.id, trial.file, searchDirectory);
  switch (check.status) {
    case TrialStatus::kOk:
      return {};
    case TrialStatus::kChanged:
      return tr("its content changed since it was added to the project (SHA-256 differs); "
                "relink it if the new content is right")
          .toStdString();
    case TrialStatus::kMissing:
      return tr("the file is missing").toStdString();
    case TrialStatus::kMoved:
      return tr("the file is missing; a file of that name is at %1 (relink it)")
          .arg(QString::fromStdString(check.candidates.front().string()))
          .toStdString();
  }
  return {};
}

}  // namespace

TrialSolveOutcome solveSessionTrial(const SessionTrial& trial, const SkeletonTemplate& fitted,
                                    const TrialSolveSettings& settings,
                                    const fs::path& searchDirectory,
                                    const std::function<bool(double)>& progress) {
  TrialSolveOutcome outcome;
  outcome.id = trial.id;
  outcome.state.skeletonSha256 = skeletonSha256(fitted);
  const std::string what = "trial \"" + trial.id + "\" (" + trial.file.path.string() + ")";
  auto fail = [&](const std::string& problem) {
    outcome.state.status = SolveStatus::kFailed;
    outcome.state.message = what + ": " + problem;
    return outcome;
  };
  if (const std::string problem = fileProblem(trial, searchDirectory); !problem.empty()) {
    return fail(problem);
  }
  try {
    auto solved = std::make_shared<SolvedTrial>();
    solved->timings.start = Clock::now();
    solved->id = trial.id;
    solved->name = trial.name;
    solved->file = trial.file.path;
    solved->sha256 = trial.file.sha256.empty() ? sha256OfFile(trial.file.path) : trial.file.sha256;
    solved->trial = std::make_shared<const MarkerTrial>(readTrial(trial.file.path));
    solved->timings.readSeconds =
        std::chrono::duration<double>(Clock::now() - solved->timings.start).count();
    const MarkerTrial& markers = *solved->trial;
    if (markers.frameCount() == 0 || markers.markerCount() == 0) return fail("no marker data");
    solved->settings = settings;
    GlobalProgress report;
    if (progress) {
      report = [&progress](const std::string&, double fraction, double) {
        return progress(fraction);
      };
    }
    solved->solution = solveTrial(markers, fitted, settings, report);
    if (solved->solution.cancelled) {
      outcome.cancelled = true;
      return outcome;
    }
    if (const std::string problem = unsolvedTrialProblem(markers, solved->solution);
        !problem.empty()) {
      return fail(problem);
    }
    const GlobalResult& motion = solved->solution.motion;
    solved->motion = std::make_shared<const SkeletonMotion>(
        posedSkeletonMotion(motion.skeleton, motion.poses, motion.posed));
    outcome.state.status = SolveStatus::kSolved;
    outcome.solved = std::move(solved);
  } catch (const InputError& error) {
    return fail(error.file().empty() || error.file() == trial.file.path.string() ? error.problem()
                                                                                 : error.what());
  } catch (const std::exception& error) {
    return fail(jobErrorMessage(error, {}, tr("not enough memory to solve it")).toStdString());
  }
  return outcome;
}

TrialSolveRunner::TrialSolveRunner(QObject* parent)
    : QObject(parent), runner_(new BackgroundRunner(this)) {
  qRegisterMetaType<TrialSolveRun>();
  connect(runner_, &BackgroundRunner::progressChanged, this, &TrialSolveRunner::progressChanged);
  connect(runner_, &BackgroundRunner::runningChanged, this, &TrialSolveRunner::runningChanged);
  connect(runner_, &BackgroundRunner::finished, this,
          [this](const QVariant& result) { emit finished(result.value<TrialSolveRun>()); });
}

TrialSolveRunner::~TrialSolveRunner() = default;

bool TrialSolveRunner::start(std::vector<SessionTrial> trials, SkeletonTemplate fitted,
                             TrialSolveSettings settings, fs::path searchDirectory) {
  if (trials.empty()) return false;
  auto job = [trials = std::move(trials), fitted = std::move(fitted),
              settings = std::move(settings),
              searchDirectory = std::move(searchDirectory)](const JobProgress& report) {
    TrialSolveRun run;
    const int count = static_cast<int>(trials.size());
    for (int i = 0; i < count; ++i) {
      const SessionTrial& trial = trials[i];
      const QString stage =
          tr("%1 (%2 of %3)").arg(QString::fromStdString(trial.name)).arg(i + 1).arg(count);
      if (!report(stage, static_cast<double>(i) / count)) {
        run.cancelled = true;
        break;
      }
      TrialSolveOutcome outcome =
          solveSessionTrial(trial, fitted, settings, searchDirectory,
                            [&](double fraction) { return report(stage, (i + fraction) / count); });
      if (outcome.cancelled) {
        run.cancelled = true;
        break;
      }
      run.outcomes.push_back(std::move(outcome));
    }
    return QVariant::fromValue(run);
  };
  return runner_->start(std::move(job));
}

void TrialSolveRunner::cancel() { runner_->cancel(); }

bool TrialSolveRunner::isRunning() const { return runner_->isRunning(); }

void TrialSolveRunner::waitForFinished() { runner_->waitForFinished(); }

}  // namespace skelfit::app
