#pragma once
// Running a fit (solveFit) off the GUI thread, with progress and cancellation.

#include <QObject>
#include <QString>
#include <memory>

#include "skelfit/app/jobs/FitSolution.h"

namespace skelfit::app {

class BackgroundRunner;

/// How a fit ended.
struct FitOutcome {
  /// The solution; null when the fit was cancelled or failed.
  std::shared_ptr<const FitSolution> solution;
  bool cancelled = false;
  /// Why the fit failed ("FILE: problem"); empty otherwise.
  QString error;
};

/// Runs solveFit() on a worker thread (a BackgroundRunner), one fit at a time, and reports on the
/// thread it lives in.
/// The inputs are copied when the fit starts, so the document may change while it runs.
class FitRunner : public QObject {
  Q_OBJECT

 public:
  explicit FitRunner(QObject* parent = nullptr);
  /// Cancels a running fit and waits for it to stop.
  ~FitRunner() override;

  /// Starts a fit; false (and nothing started) while one is running.
  bool start(std::shared_ptr<const MarkerTrial> trial, SkeletonTemplate skeleton,
             MarkerSet markerSet, FitRequest request,
             std::shared_ptr<const FitSolution> previous = nullptr);
  /// Asks the running fit to stop at its next progress report.
  void cancel();
  bool isRunning() const;
  /// Blocks until the running fit (if any) has finished and reported.
  void waitForFinished();

 signals:
  /// Progress of the running fit: the stage and the fraction of the whole fit, 0..1.
  void progressChanged(const QString& stage, double fraction);
  void runningChanged(bool running);
  void finished(const skelfit::app::FitOutcome& outcome);

 private:
  BackgroundRunner* runner_ = nullptr;
};

}  // namespace skelfit::app

Q_DECLARE_METATYPE(skelfit::app::FitOutcome)
