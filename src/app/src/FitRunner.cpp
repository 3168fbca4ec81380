#include "skelfit/app/FitRunner.h"

#include <QCoreApplication>
#include <QFutureWatcher>
#include <QPointer>
#include <QtConcurrent/QtConcurrentRun>
#include <cmath>
#include <exception>
#include <new>

#include "ViewSupport.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

// Progress is passed to the GUI thread when it moved by at least this much (or the stage changed).
constexpr double kProgressStep = 0.005;

}  // namespace

FitRunner::FitRunner(QObject* parent)
    : QObject(parent), watcher_(new QFutureWatcher<FitOutcome>(this)) {
  qRegisterMetaType<FitOutcome>();
  connect(watcher_, &QFutureWatcher<FitOutcome>::finished, this, &FitRunner::onFinished);
}

FitRunner::~FitRunner() {
  if (cancelRequested_) *cancelRequested_ = true;
  watcher_->waitForFinished();
}

bool FitRunner::start(std::shared_ptr<const MarkerTrial> trial, SkeletonTemplate skeleton,
                      MarkerSet markerSet, FitRequest request,
                      std::shared_ptr<const FitSolution> previous) {
  if (running_ || !trial) return false;
  cancelRequested_ = std::make_shared<std::atomic<bool>>(false);
  const std::shared_ptr<std::atomic<bool>> cancelled = cancelRequested_;
  // Progress signals are queued to this object's thread; the runner outlives the job (its
  // destructor waits), so `this` is valid while the job runs.
  auto job = [this, cancelled, trial, skeleton = std::move(skeleton),
              markerSet = std::move(markerSet), request = std::move(request), previous]() {
    FitOutcome outcome;
    QString lastStage;
    double lastFraction = -1.0;
    const FitProgress progress = [&](const std::string& stage, double fraction) {
      const QString name = QString::fromStdString(stage);
      if (name != lastStage || std::abs(fraction - lastFraction) >= kProgressStep) {
        lastStage = name;
        lastFraction = fraction;
        emit progressChanged(name, fraction);
      }
      return !*cancelled;
    };
    const QString file = QString::fromStdString(trial->sourceFile());
    try {
      std::optional<FitSolution> solution = solveFit(
          *trial, skeleton, markerSet, request, previous ? &previous->local : nullptr, progress);
      if (solution) {
        outcome.solution = std::make_shared<const FitSolution>(std::move(*solution));
      } else {
        outcome.cancelled = true;
      }
    } catch (const InputError& error) {
      const QString where = error.file().empty() ? file : QString::fromStdString(error.file());
      outcome.error =
          (where.isEmpty() ? QString() : where + ": ") + QString::fromStdString(error.problem());
    } catch (const std::bad_alloc&) {
      outcome.error = (file.isEmpty() ? QString() : file + ": ") +
                      QCoreApplication::translate("FitRunner", "not enough memory for the fit");
    } catch (const std::exception& error) {
      outcome.error =
          (file.isEmpty() ? QString() : file + ": ") + QString::fromLocal8Bit(error.what());
    }
    return outcome;
  };
  running_ = true;
  emit runningChanged(true);
  watcher_->setFuture(QtConcurrent::run(job));
  return true;
}

void FitRunner::cancel() {
  if (cancelRequested_) *cancelRequested_ = true;
}

void FitRunner::waitForFinished() { detail::waitForReport(watcher_, running_); }

void FitRunner::onFinished() {
  const FitOutcome outcome = watcher_->result();
  running_ = false;
  emit runningChanged(false);
  emit finished(outcome);
}

}  // namespace skelfit::app
