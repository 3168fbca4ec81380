#include "skelfit/app/TrialLoader.h"

#include <QCoreApplication>
#include <QFutureWatcher>
#include <QtConcurrent/QtConcurrentRun>
#include <exception>
#include <filesystem>
#include <new>

#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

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

std::optional<MarkerSet> bestBundledMarkerSet(const MarkerTrial& trial) {
  int labelled = 0;
  for (const std::string& label : trial.labels())
    labelled += MarkerSet::isUnlabelled(label) ? 0 : 1;

  std::optional<MarkerSet> best;
  int bestMatched = 0;
  for (const QString& file : bundledMarkerSetFiles()) {
    try {
      MarkerSet candidate = loadMarkerSet(file.toStdString());
      const int matched = candidate.match(trial.labels()).matchedCount();
      // Ties go to the smaller set: it explains the same markers with fewer absent ones.
      const bool better = matched > bestMatched ||
                          (matched == bestMatched && best && candidate.size() < best->size());
      if (matched >= 3 && 3 * matched >= labelled && better) {
        bestMatched = matched;
        best = std::move(candidate);
      }
    } catch (const std::exception&) {
      // A broken bundled file must not stop the trial from opening; it just is not offered.
    }
  }
  return best;
}

LoadedTrial loadTrialFile(const QString& path) {
  LoadedTrial result;
  result.path = path;
  try {
    auto trial =
        std::make_shared<MarkerTrial>(readTrial(std::filesystem::path(path.toStdString())));
    try {
      result.markerSet = bestBundledMarkerSet(*trial);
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

TrialLoader::TrialLoader(QObject* parent)
    : QObject(parent), watcher_(new QFutureWatcher<LoadedTrial>(this)) {
  connect(watcher_, &QFutureWatcher<LoadedTrial>::finished, this, &TrialLoader::onFinished);
}

TrialLoader::~TrialLoader() { watcher_->waitForFinished(); }

void TrialLoader::load(const QString& path) {
  if (watcher_->isRunning()) {
    // The running read cannot be interrupted; the new file is read once it is done.
    pendingPath_ = path;
    return;
  }
  pendingPath_.clear();
  watcher_->setFuture(QtConcurrent::run(loadTrialFile, path));
  if (!busy_) {
    busy_ = true;
    emit busyChanged(true);
  }
}

bool TrialLoader::isBusy() const { return busy_; }

void TrialLoader::waitForFinished() {
  // The result is reported through the event loop; pump it until the last load has reported.
  while (busy_) {
    watcher_->waitForFinished();
    QCoreApplication::processEvents(QEventLoop::AllEvents, 50);
  }
}

void TrialLoader::onFinished() {
  if (!pendingPath_.isEmpty()) {
    const QString next = pendingPath_;
    pendingPath_.clear();
    watcher_->setFuture(QtConcurrent::run(loadTrialFile, next));
    return;
  }
  const LoadedTrial result = watcher_->result();
  busy_ = false;
  emit busyChanged(false);
  emit finished(result);
}

}  // namespace skelfit::app
