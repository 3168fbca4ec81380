#include "skelfit/app/Document.h"

#include <QFileInfo>
#include <algorithm>

#include "skelfit/app/FitSolution.h"
#include "skelfit/envelope/Envelope.h"

namespace skelfit::app {

Document::Document(QObject* parent) : QObject(parent) {}
Document::~Document() = default;

void Document::setTrial(std::shared_ptr<const MarkerTrial> trial, const QString& path) {
  const int oldFrame = currentFrame_;
  const int oldSelection = selectedMarker_;
  trial_ = std::move(trial);
  trialPath_ = trial_ ? path : QString();
  const bool hadMotion = motion_ != nullptr;
  motion_.reset();
  const bool hadFit = fit_ != nullptr;
  const bool hadResults = results_.has_value();
  const bool hadEnvelope = envelope_ != nullptr;
  fit_.reset();
  results_.reset();
  envelope_.reset();
  currentFrame_ = 0;
  selectedMarker_ = -1;
  updateAssignment();
  emit trialChanged();
  if (hadMotion) emit skeletonChanged();
  if (hadFit) emit fitSolutionChanged();
  if (hadResults) emit resultsChanged();
  if (hadEnvelope) emit envelopeChanged();
  if (oldFrame != currentFrame_) emit currentFrameChanged(currentFrame_);
  if (oldSelection != selectedMarker_) emit selectedMarkerChanged(selectedMarker_);
  setModified(false);
}

void Document::clear() {
  template_.reset();
  markerSet_.reset();
  setProjectPath(QString());
  setTrial(nullptr);
  emit assignmentChanged();
}

void Document::setProjectPath(const QString& path) {
  if (path == projectPath_) return;
  projectPath_ = path;
  emit projectChanged();
}

void Document::setSkeletonMotion(std::shared_ptr<const SkeletonMotion> motion) {
  motion_ = std::move(motion);
  emit skeletonChanged();
}

std::vector<Eigen::Vector3d> Document::skeletonJoints(int frame) const {
  if (!motion_ || frame < 0 || frame >= static_cast<int>(motion_->joints.size())) return {};
  return motion_->joints[static_cast<size_t>(frame)];
}

void Document::setSkeletonTemplate(std::optional<SkeletonTemplate> skeleton) {
  template_ = std::move(skeleton);
  updateAssignment();
  emit assignmentChanged();
}

void Document::setMarkerSet(std::optional<MarkerSet> markerSet) {
  markerSet_ = std::move(markerSet);
  updateAssignment();
  emit assignmentChanged();
}

void Document::updateAssignment() {
  segmentOfMarker_.clear();
  segmentNames_.clear();
  if (!trial_) return;
  segmentOfMarker_.assign(static_cast<size_t>(trial_->markerCount()), -1);
  if (!markerSet_) return;

  // Segment numbering: the template's articulation indices when there is a template, else the
  // order in which the marker set first mentions each segment.
  std::vector<std::string> names;
  if (template_) {
    for (const Articulation& articulation : template_->articulations()) {
      names.push_back(articulation.name);
    }
  } else {
    for (const MarkerSetEntry& entry : markerSet_->entries()) {
      if (std::find(names.begin(), names.end(), entry.segment) == names.end()) {
        names.push_back(entry.segment);
      }
    }
  }
  for (const std::string& name : names) segmentNames_.push_back(QString::fromStdString(name));

  const MarkerMatch match = markerSet_->match(trial_->labels());
  for (size_t m = 0; m < segmentOfMarker_.size() && m < match.entryOfMarker.size(); ++m) {
    const int entry = match.entryOfMarker[m];
    if (entry < 0) continue;
    const std::string& segment = markerSet_->entries()[static_cast<size_t>(entry)].segment;
    const auto found = std::find(names.begin(), names.end(), segment);
    if (found != names.end()) segmentOfMarker_[m] = static_cast<int>(found - names.begin());
  }
}

int Document::segmentOfMarker(int marker) const {
  if (marker < 0 || marker >= static_cast<int>(segmentOfMarker_.size())) return -1;
  return segmentOfMarker_[static_cast<size_t>(marker)];
}

QString Document::segmentNameOfMarker(int marker) const {
  const int segment = segmentOfMarker(marker);
  if (segment < 0 || segment >= static_cast<int>(segmentNames_.size())) return {};
  return segmentNames_[static_cast<size_t>(segment)];
}

int Document::assignedMarkerCount() const {
  return static_cast<int>(std::count_if(segmentOfMarker_.begin(), segmentOfMarker_.end(),
                                        [](int s) { return s >= 0; }));
}

int Document::segmentCount() const { return static_cast<int>(segmentNames_.size()); }

double Document::currentTime() const {
  if (!trial_ || trial_->rate() <= 0.0) return 0.0;
  return trial_->time(currentFrame_);
}

void Document::setCurrentFrame(int frame) {
  const int clamped = frameCount() > 0 ? std::clamp(frame, 0, frameCount() - 1) : 0;
  if (clamped == currentFrame_) return;
  currentFrame_ = clamped;
  emit currentFrameChanged(currentFrame_);
}

void Document::setSelectedMarker(int marker) {
  const int markers = trial_ ? trial_->markerCount() : 0;
  const int selection = marker >= 0 && marker < markers ? marker : -1;
  if (selection == selectedMarker_) return;
  selectedMarker_ = selection;
  emit selectedMarkerChanged(selectedMarker_);
}

void Document::setModified(bool modified) {
  if (modified == modified_) return;
  modified_ = modified;
  emit modifiedChanged(modified_);
}

QString Document::displayName() const {
  if (!projectPath_.isEmpty()) return QFileInfo(projectPath_).fileName();
  if (trialPath_.isEmpty()) return tr("Untitled");
  return QFileInfo(trialPath_).fileName();
}

// Fit results ------------------------------------------------------------------------------

void Document::setFitSolution(std::shared_ptr<const FitSolution> solution) {
  fit_ = std::move(solution);
  envelope_.reset();
  if (fit_) {
    motion_ = fit_->motion;
    results_ = fit_->results;
  } else {
    motion_.reset();
  }
  emit fitSolutionChanged();
  emit skeletonChanged();
  emit envelopeChanged();
  if (fit_) {
    emit resultsChanged();
    setModified(true);
  }
}

void Document::setResults(std::optional<ProjectResults> results) {
  results_ = std::move(results);
  emit resultsChanged();
}

void Document::setEnvelope(std::shared_ptr<const envelope::Envelope> envelope) {
  envelope_ = std::move(envelope);
  emit envelopeChanged();
}

}  // namespace skelfit::app
