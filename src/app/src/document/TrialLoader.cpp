#include "skelfit/app/document/TrialLoader.h"

#include <QCoreApplication>
#include <QFileInfo>
#include <QFutureWatcher>
#include <QtConcurrent/QtConcurrentRun>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <limits>
#include <map>
#include <new>

#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Vicon.h"
#include "skelfit/core/TrialIO.h"
#include "detail/ViewSupport.h"
#if SKELFIT_APP_HAS_SOLVER
#include "skelfit/solver/PoseSolver.h"
#endif

namespace skelfit::app {

QStringList bundledMarkerSetFiles() {
  QStringList files;
  std::error_code error;
  const std::filesystem::path directory = resourceDirectory() / "markersets";
  for (const auto& item : std::filesystem::directory_iterator(directory, error)) {
    if (item.path().extension() == ".json") files << QString::fromStdString(item.path().string());
  }
  files.sort();
  return files;
}

std::pair<MarkerSet, std::optional<SkeletonTemplate>> loadMarkerSetWithTemplate(
    const QString& path) {
  const QString suffix = QFileInfo(path).suffix().toLower();
  if (suffix == "vsk" || suffix == "vst") {
    // A Vicon subject: its markers converted into the humanoid template's segment frames, as
    // `skelfit fit --markerset FILE.vsk` does; none of its calibrated lengths is used.
    SkeletonTemplate humanoid = loadTemplate("humanoid");
    MarkerSet markerSet = viconMarkerSet(readViconSubject(path.toStdString()), humanoid);
    return {std::move(markerSet), std::move(humanoid)};
  }
  MarkerSet markerSet = loadMarkerSet(path.toStdString());
  std::optional<SkeletonTemplate> skeleton;
  if (!markerSet.templateName().empty()) {
    try {
      SkeletonTemplate candidate = loadTemplate(markerSet.templateName());
      if (markerSet.isCompatible(candidate, nullptr)) skeleton = std::move(candidate);
    } catch (const std::exception&) {
      // Not bundled: the set's own segments colour the markers.
    }
  }
  return {std::move(markerSet), std::move(skeleton)};
}

namespace {

// The bundled set `skelfit fit` advises (skelfit::bestBundledMarkerSet), taken when it names
// enough of the trial's markers to be the trial's set.
std::optional<MarkerSet> offeredMarkerSet(const std::optional<MarkerSetFit>& best) {
  if (!best || !best->namesTheTrial()) return std::nullopt;
  try {
    return loadMarkerSet(best->name);
  } catch (const std::exception&) {
    // A broken bundled file must not stop the trial from opening; it just is not offered.
    return std::nullopt;
  }
}

}  // namespace

std::optional<MarkerSet> bestBundledMarkerSet(const MarkerTrial& trial) {
  return offeredMarkerSet(skelfit::bestBundledMarkerSet(trial.labels()));
}

LoadedTrial loadTrialFile(const QString& path) {
  LoadedTrial result;
  result.path = path;
  try {
    auto trial =
        std::make_shared<MarkerTrial>(readTrial(std::filesystem::path(path.toStdString())));
    try {
      const std::optional<MarkerSetFit> best = skelfit::bestBundledMarkerSet(trial->labels());
      result.markerSet = offeredMarkerSet(best);
      if (result.markerSet) {
        if (const std::optional<std::filesystem::path> vsk =
                viconSubjectFileBeside(path.toStdString(), best->subject)) {
          result.subjectFile = QString::fromStdString(vsk->string());
        }
      }
      if (result.markerSet && !result.markerSet->templateName().empty()) {
        SkeletonTemplate skeleton = loadTemplate(result.markerSet->templateName());
        if (result.markerSet->isCompatible(skeleton, nullptr)) {
          result.skeletonTemplate = std::move(skeleton);
        }
      }
    } catch (const std::exception&) {
      // Without a template the markers are still shown, coloured by the set's own segments.
      result.skeletonTemplate.reset();
    }
    result.trial = std::move(trial);
  } catch (const InputError& error) {
    const QString file = error.file().empty() ? path : QString::fromStdString(error.file());
    result.error = file + ": " + QString::fromStdString(error.problem());
  } catch (const std::bad_alloc&) {
    result.error = path + ": " + QCoreApplication::translate("TrialLoader", "not enough memory");
  } catch (const std::exception& error) {
    result.error = path + ": " + QString::fromLocal8Bit(error.what());
  }
  return result;
}

bool isProjectFile(const QString& path) {
  return QFileInfo(path).suffix().compare(QLatin1String("skelfit"), Qt::CaseInsensitive) == 0;
}

SkeletonMotion poseSkeleton(const SkeletonTemplate& skeleton, const MarkerTrial& trial) {
  SkeletonMotion motion;
  for (const Articulation& articulation : skeleton.articulations()) {
    motion.parents.push_back(articulation.parent);
  }
  const std::vector<Eigen::Vector3d> unposed(
      static_cast<size_t>(skeleton.articulationCount()),
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  motion.joints.assign(static_cast<size_t>(trial.frameCount()), unposed);
#if SKELFIT_APP_HAS_SOLVER
  // Trial markers by label without subject prefix.
  std::map<std::string, int> markerOfLabel;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const std::string& label = trial.labels()[static_cast<size_t>(m)];
    if (!MarkerSet::isUnlabelled(label)) markerOfLabel.emplace(MarkerSet::stripSubject(label), m);
  }
  std::vector<PointTarget> targets;
  std::vector<int> markerOfTarget;
  for (int segment = 0; segment < skeleton.articulationCount(); ++segment) {
    for (const MarkerAttachment& attachment : skeleton.articulation(segment).markers) {
      if (!attachment.localPosition) continue;
      const auto found = markerOfLabel.find(MarkerSet::stripSubject(attachment.label));
      if (found == markerOfLabel.end()) continue;
      targets.push_back(attachmentTarget(segment, attachment));
      markerOfTarget.push_back(found->second);
    }
  }
  if (targets.empty()) return motion;

  const PoseSolver solver(skeleton, targets);
  std::vector<Eigen::Vector3d> observed(targets.size(), Eigen::Vector3d::Zero());
  std::vector<std::uint8_t> seen(targets.size(), 0);
  Pose pose;
  pose.dofValues = skeleton.restDofValues();
  bool started = false;
  for (int frame = 0; frame < trial.frameCount(); ++frame) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int seenCount = 0;
    for (size_t k = 0; k < targets.size(); ++k) {
      const int marker = markerOfTarget[k];
      seen[k] = trial.isMissing(frame, marker) ? 0 : 1;
      if (seen[k] == 0) continue;
      observed[k] = trial.position(frame, marker);
      sum += observed[k];
      ++seenCount;
    }
    if (seenCount == 0) continue;
    if (!started) {
      // The first posed frame starts from the rest pose at the markers' centre; a few solves
      // of the same frame bring it in when one is not enough.
      pose.rootPosition = sum / seenCount;
      pose.rootOrientation = Eigen::Quaterniond::Identity();
      constexpr int kFirstFrameSolves = 5;
      for (int attempt = 0; attempt < kFirstFrameSolves; ++attempt) {
        const PoseFitReport report = solver.solve(observed.data(), seen.data(), &pose);
        if (report.converged && report.rmsMm < 20.0) break;
      }
      started = true;
    } else {
      solver.solve(observed.data(), seen.data(), &pose);
    }
    motion.joints[static_cast<size_t>(frame)] = jointPositions(skeleton, pose);
    ++motion.posedFrames;
  }
#endif
  return motion;
}

namespace {

// Files named like the gym near the project, and the first one when it is the recorded file.
void findGymCandidates(const Project& project, const TrialCheck& check, LoadedTrial* result) {
  std::vector<std::filesystem::path> candidates = check.candidates;
  if (candidates.empty()) {
    candidates = findTrialCandidates(*project.gym, project.file.parent_path());
  }
  for (const std::filesystem::path& candidate : candidates) {
    const QString file = QString::fromStdString(candidate.string());
    if (candidate != project.gym->path) result->trialCandidates << file;
  }
  if (result->trialCandidates.isEmpty() || project.gym->sha256.empty()) return;
  try {
    const std::filesystem::path first = result->trialCandidates.front().toStdString();
    if (referenceTrialFile(first).sha256 == project.gym->sha256) {
      result->matchingCandidate = result->trialCandidates.front();
    }
  } catch (const InputError&) {
    // An unreadable candidate is offered, not matched.
  }
}

}  // namespace

LoadedTrial loadProjectFile(const QString& path, const QString& relinkTo) {
  LoadedTrial result;
  result.path = path;
  result.projectPath = path;
  try {
    auto record = std::make_shared<Project>(loadProject(std::filesystem::path(path.toStdString())));
    const Project& project = *record;
    if (!project.gym) {
      result.error =
          path + ": " + QCoreApplication::translate("TrialLoader", "the project has no gym trial");
      return result;
    }
    if (!relinkTo.isEmpty()) {
      relinkTrial(record.get(), kGymTrialId, relinkTo.toStdString());
      result.relinkedTrial = QString::fromStdString(project.gym->path.string());
    }
    const TrialCheck check = checkTrial(kGymTrialId, *project.gym, project.file.parent_path());
    result.trialStatus = check.status;
    if (check.status != TrialStatus::kOk) findGymCandidates(project, check, &result);
    if (check.status == TrialStatus::kMissing || check.status == TrialStatus::kMoved) {
      result.error = path + ": " + QString::fromStdString(check.message);
      if (!result.matchingCandidate.isEmpty()) {
        result.error += QCoreApplication::translate("TrialLoader", " (the same file is at %1)")
                            .arg(result.matchingCandidate);
      }
      return result;
    }
    if (check.status == TrialStatus::kChanged) {
      result.warning = path + ": " + QString::fromStdString(check.message);
    }
    result.project = record;
    result.path = QString::fromStdString(project.gym->path.string());
    auto trial = std::make_shared<MarkerTrial>(readTrial(project.gym->path));
    if (project.markerSet) {
      result.markerSet = project.markerSet->value;
      if (project.skeletonTemplate &&
          project.markerSet->value.isCompatible(project.skeletonTemplate->value, nullptr)) {
        result.skeletonTemplate = project.skeletonTemplate->value;
      }
    } else {
      result.markerSet = bestBundledMarkerSet(*trial);
    }
    result.results = project.results;
    if (project.results && project.results->skeleton) {
      try {
        // As `skelfit solve` poses a trial: with the project's global-stage settings.
        TrialSolveSettings settings;
        if (!project.solver.global.empty()) {
          settings.motion = globalSettingsFromProject(project.solver.global, path.toStdString());
        }
        std::optional<FitSolution> fit =
            restoredFitSolution(*trial, *project.results, settings);
        if (fit) {
          auto restored = std::make_shared<const FitSolution>(std::move(*fit));
          result.skeletonMotion = restored->motion;
          result.fit = std::move(restored);
        }
      } catch (const std::exception&) {
        // Settings the solver refuses (reported when the document takes them), a skeleton
        // without placed markers, or no memory for the solve: the project still opens, its
        // skeleton posed marker by marker (exports and plots then need a fit).
      }
      if (!result.skeletonMotion) {
        result.skeletonMotion =
            std::make_shared<SkeletonMotion>(poseSkeleton(*project.results->skeleton, *trial));
      }
    }
    result.trial = std::move(trial);
  } catch (const InputError& error) {
    const QString file = error.file().empty() ? path : QString::fromStdString(error.file());
    // Problems in the gym trial name the project too.
    const bool inProject = QFileInfo(file).absoluteFilePath() == QFileInfo(path).absoluteFilePath();
    result.error = (inProject ? QString() : path + ": ") + file + ": " +
                   QString::fromStdString(error.problem());
  } catch (const std::bad_alloc&) {
    result.error = path + ": " + QCoreApplication::translate("TrialLoader", "not enough memory");
  } catch (const std::exception& error) {
    result.error = path + ": " + QString::fromLocal8Bit(error.what());
  }
  return result;
}

namespace {

LoadedTrial loadAnyFile(const QString& path, const QString& relinkTo) {
  return isProjectFile(path) ? loadProjectFile(path, relinkTo) : loadTrialFile(path);
}

}  // namespace

TrialLoader::TrialLoader(QObject* parent)
    : QObject(parent), watcher_(new QFutureWatcher<LoadedTrial>(this)) {
  connect(watcher_, &QFutureWatcher<LoadedTrial>::finished, this, &TrialLoader::onFinished);
}

TrialLoader::~TrialLoader() { watcher_->waitForFinished(); }

void TrialLoader::load(const QString& path, const QString& relinkTo) {
  if (watcher_->isRunning()) {
    // The running read cannot be interrupted; the new file is read once it is done.
    pendingPath_ = path;
    pendingRelink_ = relinkTo;
    return;
  }
  pendingPath_.clear();
  pendingRelink_.clear();
  watcher_->setFuture(QtConcurrent::run(loadAnyFile, path, relinkTo));
  if (!busy_) {
    busy_ = true;
    emit busyChanged(true);
  }
}

bool TrialLoader::isBusy() const { return busy_; }

void TrialLoader::waitForFinished() {
  // The result is reported through the event loop; pump it until the last load has reported.
  detail::waitForReport(watcher_, busy_);
}

void TrialLoader::onFinished() {
  if (!pendingPath_.isEmpty()) {
    const QString next = pendingPath_;
    const QString relink = pendingRelink_;
    pendingPath_.clear();
    pendingRelink_.clear();
    watcher_->setFuture(QtConcurrent::run(loadAnyFile, next, relink));
    return;
  }
  const LoadedTrial result = watcher_->result();
  busy_ = false;
  emit busyChanged(false);
  emit finished(result);
}

}  // namespace skelfit::app
