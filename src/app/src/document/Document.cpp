#include "skelfit/app/document/Document.h"

#include <QFileInfo>
#include <QUndoStack>
#include <algorithm>

#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/Partition.h"

namespace skelfit::app {

Document::Document(QObject* parent) : QObject(parent), undoStack_(new QUndoStack(this)) {
  connect(undoStack_, &QUndoStack::cleanChanged, this, &Document::reportModified);
}
Document::~Document() = default;

void Document::setTrial(std::shared_ptr<const MarkerTrial> trial, const QString& path) {
  const bool wasViewing = gymView_.has_value();
  gymView_.reset();
  viewedTrial_.clear();
  if (wasViewing) emit viewedTrialChanged();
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
  // Edits of the previous trial cannot be undone on this one.
  undoStack_->clear();
  partition_ = {};
  associations_.clear();
  project_ = {};
  solverSettings_ = {};
  updateAssignment();
  emit trialChanged();
  emit partitionChanged();
  emit associationsChanged();
  emit sessionTrialsChanged();
  emit solverSettingsChanged();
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
  rigidSetSegments_.reset();
  segmentOfMarker_.clear();
  segmentNames_.clear();
  entryOfMarker_.clear();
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
  entryOfMarker_ = match.entryOfMarker;
  entryOfMarker_.resize(segmentOfMarker_.size(), -1);
  for (size_t m = 0; m < segmentOfMarker_.size(); ++m) {
    const MarkerAssociation* association = associationOfMarker(static_cast<int>(m));
    const int entry = entryOfMarker_[m];
    if (!association && entry < 0) continue;
    const std::string& segment = association
                                     ? association->segment
                                     : markerSet_->entries()[static_cast<size_t>(entry)].segment;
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

QString Document::segmentByRigidSetOfMarker(int marker) const {
  if (!trial_ || marker < 0 || marker >= trial_->markerCount()) return {};
  if (!rigidSetSegments_) {
    std::vector<QString> segments(static_cast<size_t>(trial_->markerCount()));
    // What the next fit does: assignMarkers on the sets, with the associations as overrides.
    std::vector<MarkerAssignment> assignments;
    const SkeletonTemplate* skeleton = template_ ? &*template_ : nullptr;
    if (!partition_.sets.empty() && markerSet_ && skeleton) {
      PartitionResult sets;
      sets.threshold = partition_.threshold;
      for (const RigidSetRecord& record : partition_.sets) {
        std::vector<int> members;
        for (const std::string& label : record.labels) {
          const int m = markerOfLabel(label);
          if (m >= 0) members.push_back(m);
        }
        std::sort(members.begin(), members.end());
        members.erase(std::unique(members.begin(), members.end()), members.end());
        if (!members.empty()) sets.sets.push_back(std::move(members));
      }
      const LocalSettings next = effectiveLocalSettings(LocalSettings{}, partition_, associations_);
      assignments = assignMarkers(*trial_, *markerSet_, *skeleton, sets, next.overrides, nullptr,
                                  solverSettings_.local.fitExtras);
    } else if (fit_ && !fit_->restored &&
               static_cast<int>(fit_->local.assignments.size()) == trial_->markerCount()) {
      assignments = fit_->local.assignments;
      skeleton = &fit_->skeleton();
    }
    for (size_t m = 0; m < assignments.size() && m < segments.size(); ++m) {
      const MarkerAssignment& assignment = assignments[m];
      if (assignment.source != "partition" || segmentOfMarker(static_cast<int>(m)) >= 0 ||
          assignment.segment < 0 || assignment.segment >= skeleton->articulationCount()) {
        continue;
      }
      segments[m] = QString::fromStdString(skeleton->articulation(assignment.segment).name);
    }
    rigidSetSegments_ = std::move(segments);
  }
  return (*rigidSetSegments_)[static_cast<size_t>(marker)];
}

bool Document::isDerivedPoint(int marker) const {
  return trial_ && markerSet_ && marker >= 0 && marker < trial_->markerCount() &&
         markerSet_->isDerivedPoint(trial_->labels()[static_cast<size_t>(marker)]);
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

bool Document::isModified() const { return modified_ || !undoStack_->isClean(); }

void Document::setModified(bool modified) {
  modified_ = modified;
  if (!modified) undoStack_->setClean();
  reportModified();
}

void Document::reportModified() {
  const bool modified = isModified();
  if (modified == wasModified_) return;
  wasModified_ = modified;
  emit modifiedChanged(modified);
}

void Document::setPartition(PartitionRecord partition) {
  partition_ = std::move(partition);
  rigidSetSegments_.reset();
  emit partitionChanged();
}

int Document::markerOfLabel(const std::string& label) const {
  if (!trial_) return -1;
  const std::string wanted = MarkerSet::stripSubject(label);
  const std::vector<std::string>& labels = trial_->labels();
  for (size_t m = 0; m < labels.size(); ++m) {
    if (MarkerSet::stripSubject(labels[m]) == wanted) return static_cast<int>(m);
  }
  return -1;
}

std::vector<int> Document::rigidSetsOfMarker(int marker) const {
  std::vector<int> sets;
  if (!trial_ || marker < 0 || marker >= trial_->markerCount()) return sets;
  const std::string label = MarkerSet::stripSubject(trial_->labels()[static_cast<size_t>(marker)]);
  for (size_t s = 0; s < partition_.sets.size(); ++s) {
    for (const std::string& member : partition_.sets[s].labels) {
      if (MarkerSet::stripSubject(member) == label) {
        sets.push_back(static_cast<int>(s));
        break;
      }
    }
  }
  return sets;
}

void Document::setAssociations(std::vector<MarkerAssociation> associations) {
  associations_ = std::move(associations);
  updateAssignment();
  emit associationsChanged();
  emit assignmentChanged();
}

const MarkerAssociation* Document::associationOfMarker(int marker) const {
  if (!trial_ || marker < 0 || marker >= trial_->markerCount()) return nullptr;
  const std::string label = MarkerSet::stripSubject(trial_->labels()[static_cast<size_t>(marker)]);
  for (const MarkerAssociation& association : associations_) {
    if (association.label == label) return &association;
  }
  return nullptr;
}

const MarkerSetEntry* Document::markerSetEntryOfMarker(int marker) const {
  if (!markerSet_ || marker < 0 || marker >= static_cast<int>(entryOfMarker_.size())) {
    return nullptr;
  }
  const int entry = entryOfMarker_[static_cast<size_t>(marker)];
  return entry >= 0 ? &markerSet_->entries()[static_cast<size_t>(entry)] : nullptr;
}

double Document::weightOfMarker(int marker) const {
  const MarkerAssociation* association = associationOfMarker(marker);
  if (association && association->weight) return *association->weight;
  const MarkerSetEntry* entry = markerSetEntryOfMarker(marker);
  return entry ? entry->weight : 1.0;
}

bool Document::isMarkerNoisy(int marker) const {
  const MarkerAssociation* association = associationOfMarker(marker);
  if (association && association->noisy) return *association->noisy;
  const MarkerSetEntry* entry = markerSetEntryOfMarker(marker);
  return entry && entry->noisy;
}

void Document::setProjectRecord(Project project) {
  project_ = std::move(project);
  emit sessionTrialsChanged();
}

void Document::setGymReference(TrialReference reference) {
  project_.gym = std::move(reference);
  setModified(true);
}

void Document::recordMarkerSetFile(const std::filesystem::path& file) {
  if (!markerSet_) return;
  ProjectResource<MarkerSet> resource;
  resource.origin = ResourceOrigin::kFile;
  resource.file = std::filesystem::absolute(file);
  resource.value = *markerSet_;
  project_.markerSet = std::move(resource);
}

namespace {

// Puts the document's template or marker set into the project's resource. The recorded origin is
// kept while the resource still has the name it came with; another one is recorded as embedded.
template <class Resource>
void storeResource(const std::optional<Resource>& value,
                   std::optional<ProjectResource<Resource>>* resource) {
  if (!value) {
    resource->reset();
    return;
  }
  if (!*resource || (*resource)->value.name() != value->name()) {
    *resource = ProjectResource<Resource>{};
  }
  (*resource)->value = *value;
}

}  // namespace

Project Document::projectForSaving() const {
  Project project = project_;
  project.file = projectPath_.toStdString();
  storeResource(template_, &project.skeletonTemplate);
  storeResource(markerSet_, &project.markerSet);
  project.partition = partition_;
  project.associations = associations_;
  // A fit run in the studio replaces the results.
  if (results_) project.results = results_;
  // The settings the next fit runs with, which are the last fit's unless edited since.
  storeSolverSettings(effectiveLocalSettings(solverSettings_.local, partition_, associations_),
                      solverSettings_.global, solverSettings_.quality, &project);
  return project;
}

QString Document::displayName() const {
  if (!projectPath_.isEmpty()) return QFileInfo(projectPath_).fileName();
  if (trialPath_.isEmpty()) return tr("Untitled");
  return QFileInfo(trialPath_).fileName();
}

// Fit results ------------------------------------------------------------------------------

void Document::setFitSolution(std::shared_ptr<const FitSolution> solution) {
  // A fit is the gym's.
  viewGym();
  fit_ = std::move(solution);
  rigidSetSegments_.reset();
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

void Document::restoreFitSolution(std::shared_ptr<const FitSolution> solution) {
  viewGym();
  fit_ = std::move(solution);
  rigidSetSegments_.reset();
  envelope_.reset();
  if (fit_) motion_ = fit_->motion;
  emit fitSolutionChanged();
  emit skeletonChanged();
  emit envelopeChanged();
}

void Document::setResults(std::optional<ProjectResults> results) {
  results_ = std::move(results);
  emit resultsChanged();
}

// Session trials ---------------------------------------------------------------------------

void Document::setSessionTrials(std::vector<SessionTrial> trials) {
  project_.trials = std::move(trials);
  emit sessionTrialsChanged();
}

bool Document::setSessionTrialSolve(const std::string& id, TrialSolveState state) {
  SessionTrial* trial = project_.findTrial(id);
  if (!trial) return false;
  trial->solve = std::move(state);
  emit sessionTrialsChanged();
  setModified(true);
  return true;
}

const SkeletonTemplate* Document::fittedSkeleton() const {
  return results_ && results_->skeleton ? &*results_->skeleton : nullptr;
}

TrialState Document::sessionTrialState(const SessionTrial& trial) const {
  Project current;
  current.results = results_;
  return trialState(current, trial);
}

void Document::viewSessionTrial(const std::string& id, std::shared_ptr<const MarkerTrial> trial,
                                std::shared_ptr<const SkeletonMotion> motion, const QString& path) {
  if (!trial || id.empty()) return;
  if (!gymView_) {
    gymView_ =
        GymView{trial_, trialPath_, motion_, fit_, envelope_, currentFrame_, selectedMarker_};
  }
  viewedTrial_ = id;
  showView(GymView{std::move(trial), path, std::move(motion), nullptr, nullptr, 0, -1});
}

void Document::viewGym() {
  if (!gymView_) return;
  GymView gym = std::move(*gymView_);
  gymView_.reset();
  viewedTrial_.clear();
  showView(std::move(gym));
}

void Document::showView(GymView view) {
  const int oldFrame = currentFrame_;
  const int oldSelection = selectedMarker_;
  trial_ = std::move(view.trial);
  trialPath_ = view.path;
  motion_ = std::move(view.motion);
  fit_ = std::move(view.fit);
  envelope_ = std::move(view.envelope);
  currentFrame_ = trial_ ? std::clamp(view.frame, 0, std::max(0, trial_->frameCount() - 1)) : 0;
  selectedMarker_ =
      trial_ && view.selectedMarker < trial_->markerCount() ? view.selectedMarker : -1;
  updateAssignment();
  emit trialChanged();
  emit skeletonChanged();
  emit fitSolutionChanged();
  emit envelopeChanged();
  emit viewedTrialChanged();
  if (oldFrame != currentFrame_) emit currentFrameChanged(currentFrame_);
  if (oldSelection != selectedMarker_) emit selectedMarkerChanged(selectedMarker_);
}

void Document::setEnvelope(std::shared_ptr<const envelope::Envelope> envelope) {
  envelope_ = std::move(envelope);
  emit envelopeChanged();
}

// Solver settings --------------------------------------------------------------------------

void Document::setSolverSettings(SolverSettings settings) {
  const bool extrasChanged = settings.local.fitExtras != solverSettings_.local.fitExtras;
  solverSettings_ = std::move(settings);
  emit solverSettingsChanged();
  if (extrasChanged) {
    // Which markers the next fit puts on a segment by their rigid sets.
    rigidSetSegments_.reset();
    emit assignmentChanged();
  }
}

void Document::loadSolverSettings(const Project& project) {
  setSolverSettings(solverSettingsOf(project));
}

}  // namespace skelfit::app
