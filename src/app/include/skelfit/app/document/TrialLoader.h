#pragma once
// Reading a trial file off the GUI thread, with the bundled marker set that fits it best, or a
// project file: its gym trial, marker set and template, and the fitted skeleton posed in every
// frame.

#include <QMetaType>
#include <QObject>
#include <QString>
#include <QStringList>
#include <memory>
#include <optional>
#include <utility>

#include "skelfit/app/document/Document.h"
#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

template <typename T>
class QFutureWatcher;

namespace skelfit::app {

struct FitSolution;

/// What loading a trial or project file produced.
struct LoadedTrial {
  /// The trial file (for a project, its gym trial; the file given when loading failed).
  QString path;
  /// The project file, when a project was opened.
  QString projectPath;
  std::shared_ptr<const MarkerTrial> trial;
  /// The bundled marker set matching most of the trial's labels, if any matches well enough.
  std::optional<MarkerSet> markerSet;
  /// The template that marker set was written for, when it is bundled and compatible.
  std::optional<SkeletonTemplate> skeletonTemplate;
  /// The project's fitted skeleton posed in every frame of the trial, when it has results.
  std::shared_ptr<const SkeletonMotion> skeletonMotion;
  /// The project's results, when it has any.
  std::optional<ProjectResults> results;
  /// Those results made usable again (restoredFitSolution: the fitted skeleton posed in every
  /// frame as `skelfit solve` poses a trial), when the project has a fitted skeleton the trial
  /// can pose; skeletonMotion is then its motion.
  std::shared_ptr<const FitSolution> fit;
  /// Why loading failed: "FILE: problem". Empty on success.
  QString error;
  /// Something the user should know although loading succeeded (a project's trial changed).
  QString warning;
  /// For a trial opened alone: its subject's Vicon calibration when one lies beside it
  /// (viconSubjectFileBeside with the chosen marker set's MarkerMatch::subject, "Nick01.vsk" for
  /// "Nick01:LFHD"), whose markers are the trial's: what `skelfit fit` advises too. Empty if none.
  QString subjectFile;

  // --- Projects: the record, and what became of its gym trial ---

  /// The project as read (with its gym relinked when asked), for a project.
  std::shared_ptr<const Project> project;
  /// State of the project's gym trial when it was checked (before a relink was applied: kOk).
  TrialStatus trialStatus = TrialStatus::kOk;
  /// For a missing, moved or changed gym: files of the same name near the project, those with the
  /// recorded digest first.
  QStringList trialCandidates;
  /// The first of trialCandidates when its content has the recorded digest (the trial itself,
  /// moved), else empty.
  QString matchingCandidate;
  /// The file the gym was relinked to on request (empty when it was not).
  QString relinkedTrial;

  bool ok() const { return error.isEmpty() && trial != nullptr; }
};

/// The bundled marker set that matches most labels of the trial: at least three entries and a
/// third of the trial's labelled markers. Unreadable bundled files are skipped.
std::optional<MarkerSet> bestBundledMarkerSet(const MarkerTrial& trial);

/// Paths of the bundled marker-set files, sorted by name.
QStringList bundledMarkerSetFiles();

/// Loads a marker set file and, when the template it names is bundled and compatible, that
/// template. Throws InputError naming the file.
std::pair<MarkerSet, std::optional<SkeletonTemplate>> loadMarkerSetWithTemplate(
    const QString& path);

/// Reads a trial (.c3d or .trc) and picks its marker set and template. Never throws: problems
/// are reported in LoadedTrial::error, naming the file. Safe to call from any thread.
LoadedTrial loadTrialFile(const QString& path);

/// True for a project file name (.skelfit).
bool isProjectFile(const QString& path);

/// Poses a fitted skeleton in every frame of a trial: its markers (matched to the trial's
/// labels without subject prefixes) are the targets of a PoseSolver, each frame warm-started
/// from the previous one. Frames where no marker of the skeleton is seen have NaN joints.
SkeletonMotion poseSkeleton(const SkeletonTemplate& skeleton, const MarkerTrial& trial);

/// Reads a project: its gym trial (checked against the recorded digest: a missing or moved trial
/// is an error naming the project and the trial, a changed one a warning), the project's marker
/// set and template, and, when it has a fitted skeleton, that skeleton posed in every frame (a
/// restored fit, LoadedTrial::fit, with the project's global-stage settings; when it cannot be
/// restored, poseSkeleton()'s motion only).
/// Never throws; errors start with the project file. Safe to call from any thread.
///
/// With `relinkTo`, the gym is first pointed at that file (relinkTrial(): its digest recorded
/// anew), as when the user located a moved trial.
LoadedTrial loadProjectFile(const QString& path, const QString& relinkTo = {});

/// Runs loadTrialFile() (or loadProjectFile() for a .skelfit file) on a worker thread and reports
/// back on the thread the loader lives in. A new load supersedes one still running: only the latest
/// result is reported.
class TrialLoader : public QObject {
  Q_OBJECT

 public:
  explicit TrialLoader(QObject* parent = nullptr);
  ~TrialLoader() override;

  /// Starts reading a trial or project file in the background; for a project, `relinkTo` as in
  /// loadProjectFile().
  void load(const QString& path, const QString& relinkTo = {});
  /// True while a load is running.
  bool isBusy() const;
  /// Blocks until the running load (if any) has finished; its result is still reported.
  void waitForFinished();

 signals:
  /// The latest load finished (successfully or not).
  void finished(const skelfit::app::LoadedTrial& result);
  void busyChanged(bool busy);

 private:
  void onFinished();

  QFutureWatcher<LoadedTrial>* watcher_ = nullptr;
  QString pendingPath_;
  QString pendingRelink_;
  bool busy_ = false;
};

}  // namespace skelfit::app

Q_DECLARE_METATYPE(skelfit::app::LoadedTrial)
