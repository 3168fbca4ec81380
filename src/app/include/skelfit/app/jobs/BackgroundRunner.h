#pragma once
// Running one job at a time off the GUI thread, with progress and cancellation: the machinery
// the fit (FitRunner) and the session trials' solves (TrialSolveRunner) share.

#include <QObject>
#include <QString>
#include <QVariant>
#include <atomic>
#include <exception>
#include <functional>
#include <memory>

template <typename T>
class QFutureWatcher;

namespace skelfit::app {

/// Called from the job's thread with a stage name and the fraction of the job done, 0..1;
/// returns false once the job should stop (Cancel was asked).
using JobProgress = std::function<bool(const QString& stage, double fraction)>;

/// Runs a job on a worker thread, one at a time, and reports on the thread it lives in. The job
/// must hold copies of its inputs.
class BackgroundRunner : public QObject {
  Q_OBJECT

 public:
  /// The work: reports through `progress` (which also says whether to go on) and returns what
  /// finished() delivers.
  using Job = std::function<QVariant(const JobProgress& progress)>;

  explicit BackgroundRunner(QObject* parent = nullptr);
  /// Cancels a running job and waits for it to stop.
  ~BackgroundRunner() override;

  /// Starts a job; false (and nothing started) while one is running.
  bool start(Job job);
  /// Asks the running job to stop at its next progress report.
  void cancel();
  bool isRunning() const { return running_; }
  /// Blocks until the running job (if any) has finished and reported.
  void waitForFinished();

 signals:
  /// Progress of the running job, passed on when the stage changed or the fraction moved by at
  /// least half a percent.
  void progressChanged(const QString& stage, double fraction);
  void runningChanged(bool running);
  void finished(const QVariant& result);

 private:
  void onFinished();

  QFutureWatcher<QVariant>* watcher_ = nullptr;
  std::shared_ptr<std::atomic<bool>> cancelRequested_;
  bool running_ = false;
};

/// The message for an exception a job caught while working on `file` (may be empty): an
/// InputError's "FILE: problem" (its own file, else `file`), `outOfMemory` for std::bad_alloc,
/// else "file: what".
QString jobErrorMessage(const std::exception& error, const QString& file,
                        const QString& outOfMemory);

}  // namespace skelfit::app
