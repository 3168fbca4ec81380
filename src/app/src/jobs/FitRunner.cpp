#include "skelfit/app/jobs/FitRunner.h"

#include <QCoreApplication>
#include <exception>

#include "skelfit/app/jobs/BackgroundRunner.h"

namespace skelfit::app {

FitRunner::FitRunner(QObject* parent) : QObject(parent), runner_(new BackgroundRunner(this)) {
  qRegisterMetaType<FitOutcome>();
  connect(runner_, &BackgroundRunner::progressChanged, this, &FitRunner::progressChanged);
  connect(runner_, &BackgroundRunner::runningChanged, this, &FitRunner::runningChanged);
  connect(runner_, &BackgroundRunner::finished, this,
          [this](const QVariant& result) { emit finished(result.value<FitOutcome>()); });
}

FitRunner::~FitRunner() = default;

bool FitRunner::start(std::shared_ptr<const MarkerTrial> trial, SkeletonTemplate skeleton,
                      MarkerSet markerSet, FitRequest request,
                      std::shared_ptr<const FitSolution> previous) {
  if (!trial) return false;
  auto job = [trial, skeleton = std::move(skeleton), markerSet = std::move(markerSet),
              request = std::move(request), previous](const JobProgress& report) {
    FitOutcome outcome;
    const FitProgress progress = [&report](const std::string& stage, double fraction) {
      return report(QString::fromStdString(stage), fraction);
    };
    try {
      std::optional<FitSolution> solution = solveFit(
          *trial, skeleton, markerSet, request, previous ? &previous->local : nullptr, progress);
      if (solution) {
        outcome.solution = std::make_shared<const FitSolution>(std::move(*solution));
      } else {
        outcome.cancelled = true;
      }
    } catch (const std::exception& error) {
      outcome.error = jobErrorMessage(
          error, QString::fromStdString(trial->sourceFile()),
          QCoreApplication::translate("FitRunner", "not enough memory for the fit"));
    }
    return QVariant::fromValue(outcome);
  };
  return runner_->start(std::move(job));
}

void FitRunner::cancel() { runner_->cancel(); }

bool FitRunner::isRunning() const { return runner_->isRunning(); }

void FitRunner::waitForFinished() { runner_->waitForFinished(); }

}  // namespace skelfit::app
