#include "skelfit/app/jobs/BackgroundRunner.h"

#include <QFutureWatcher>
#include <QtConcurrent/QtConcurrentRun>
#include <cmath>
#include <new>

#include "detail/ViewSupport.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

// Progress is passed to the GUI thread when it moved by at least this much (or the stage changed).
constexpr double kProgressStep = 0.005;

QString prefixed(const QString& file, const QString& message) {
  return (file.isEmpty() ? QString() : file + ": ") + message;
}

}  // namespace

BackgroundRunner::BackgroundRunner(QObject* parent)
    : QObject(parent), watcher_(new QFutureWatcher<QVariant>(this)) {
  connect(watcher_, &QFutureWatcher<QVariant>::finished, this, &BackgroundRunner::onFinished);
}

BackgroundRunner::~BackgroundRunner() {
  if (cancelRequested_) *cancelRequested_ = true;
  watcher_->waitForFinished();
}

bool BackgroundRunner::start(Job job) {
  if (running_ || !job) return false;
  cancelRequested_ = std::make_shared<std::atomic<bool>>(false);
  const std::shared_ptr<std::atomic<bool>> cancelled = cancelRequested_;
  // Progress signals are queued to this object's thread; the runner outlives the job (its
  // destructor waits), so `this` is valid while the job runs.
  auto work = [this, cancelled, job = std::move(job)]() {
    QString lastStage;
    double lastFraction = -1.0;
    const JobProgress progress = [&](const QString& stage, double fraction) {
      if (stage != lastStage || std::abs(fraction - lastFraction) >= kProgressStep) {
        lastStage = stage;
        lastFraction = fraction;
        emit progressChanged(stage, fraction);
      }
      return !*cancelled;
    };
    return job(progress);
  };
  running_ = true;
  emit runningChanged(true);
  watcher_->setFuture(QtConcurrent::run(work));
  return true;
}

void BackgroundRunner::cancel() {
  if (cancelRequested_) *cancelRequested_ = true;
}

void BackgroundRunner::waitForFinished() { detail::waitForReport(watcher_, running_); }

void BackgroundRunner::onFinished() {
  const QVariant result = watcher_->result();
  running_ = false;
  emit runningChanged(false);
  emit finished(result);
}

QString jobErrorMessage(const std::exception& error, const QString& file,
                        const QString& outOfMemory) {
  if (const auto* input = dynamic_cast<const InputError*>(&error)) {
    const QString where = input->file().empty() ? file : QString::fromStdString(input->file());
    return prefixed(where, QString::fromStdString(input->problem()));
  }
  if (dynamic_cast<const std::bad_alloc*>(&error)) return prefixed(file, outOfMemory);
  return prefixed(file, QString::fromLocal8Bit(error.what()));
}

}  // namespace skelfit::app
