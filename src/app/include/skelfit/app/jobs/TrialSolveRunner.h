#pragma once
// Solving session trials with the fitted skeleton off the GUI thread (a BackgroundRunner), with
// progress and cancellation, as `skelfit solve` solves them (solveTrial, then the outputs of
// skelfit/solver/TrialOutputs.h when exported). No widgets here.

#include <QMetaType>
#include <QObject>
#include <QString>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "skelfit/app/document/Document.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/TrialOutputs.h"
#include "skelfit/solver/TrialSolve.h"

namespace skelfit::app {

class BackgroundRunner;

/// A session trial solved in the studio: what the export writes and the 3D view shows.
struct SolvedTrial {
  std::string id;
  std::string name;
  std::filesystem::path file;
  std::string sha256;  ///< the digest the project records for the file
  std::shared_ptr<const MarkerTrial> trial;
  TrialSolveSettings settings;
  TrialSolution solution;
  TrialOutputTimings timings;                    ///< when the solve started, how long reading took
  std::shared_ptr<const SkeletonMotion> motion;  ///< the fitted skeleton posed in every frame
};

/// How the solve of one session trial ended.
struct TrialSolveOutcome {
  std::string id;
  bool cancelled = false;
  /// kSolved (with `solved`) or kFailed with the message naming the trial and its file;
  /// skeletonSha256 of the skeleton used. Meaningless when cancelled.
  TrialSolveState state;
  std::shared_ptr<const SolvedTrial> solved;
};

/// Solves one session trial with `fitted` fixed: checks its file against the recorded digest
/// (a missing, moved or changed file fails, saying so), reads it and solves every frame. Progress:
/// fraction of this trial, 0..1; return false to cancel. Never throws: errors become a failed
/// outcome naming the file. Safe to call from any thread.
TrialSolveOutcome solveSessionTrial(const SessionTrial& trial, const SkeletonTemplate& fitted,
                                    const TrialSolveSettings& settings,
                                    const std::filesystem::path& searchDirectory,
                                    const std::function<bool(double)>& progress = {});

/// What a run over several trials gave: the outcomes of the trials finished, in order (the one
/// cancelled and those after it are left out).
struct TrialSolveRun {
  std::vector<TrialSolveOutcome> outcomes;
  bool cancelled = false;
};

/// Solves session trials one after another on a worker thread and reports on the thread it lives
/// in. The inputs are copied when the run starts, so the document may change while it runs.
class TrialSolveRunner : public QObject {
  Q_OBJECT

 public:
  explicit TrialSolveRunner(QObject* parent = nullptr);
  /// Cancels a running solve and waits for it to stop.
  ~TrialSolveRunner() override;

  /// Starts solving `trials`; false (and nothing started) while a run is going on or there is no
  /// trial. Missing files are searched for under `searchDirectory` (the project's directory).
  bool start(std::vector<SessionTrial> trials, SkeletonTemplate fitted, TrialSolveSettings settings,
             std::filesystem::path searchDirectory);
  /// Asks the run to stop at the next progress report of the trial being solved.
  void cancel();
  bool isRunning() const;
  /// Blocks until the running solve (if any) has finished and reported.
  void waitForFinished();

 signals:
  /// Progress: the trial being solved ("walk (2 of 3)") and the fraction of the run, 0..1.
  void progressChanged(const QString& stage, double fraction);
  void runningChanged(bool running);
  void finished(const skelfit::app::TrialSolveRun& run);

 private:
  BackgroundRunner* runner_ = nullptr;
};

}  // namespace skelfit::app

Q_DECLARE_METATYPE(skelfit::app::TrialSolveRun)
