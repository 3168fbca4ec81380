#include "skelfit/app/jobs/JointPreview.h"

#include <QFutureWatcher>
#include <QtConcurrent/QtConcurrentRun>
#include <algorithm>
#include <exception>

#include "detail/ViewSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"

namespace skelfit::app {

JointPreview::JointPreview(QObject* parent)
    : QObject(parent), watcher_(new QFutureWatcher<std::vector<JointEstimate>>(this)) {
  connect(watcher_, &QFutureWatcher<std::vector<JointEstimate>>::finished, this,
          &JointPreview::onFinished);
}

JointPreview::~JointPreview() { watcher_->waitForFinished(); }

void JointPreview::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::associationsChanged, this, &JointPreview::schedule);
    connect(document_, &Document::fitSolutionChanged, this, &JointPreview::drop);
    connect(document_, &Document::trialChanged, this, &JointPreview::drop);
    connect(document_, &QObject::destroyed, this, [this] { document_ = nullptr; });
  }
  drop();
}

std::vector<MarkerAssignment> JointPreview::previewAssignments(const Document& document) {
  const std::shared_ptr<const FitSolution>& fit = document.fitSolution();
  if (!fit || !document.hasTrial()) return {};
  std::vector<MarkerAssignment> assignments = fit->local.assignments;
  if (static_cast<int>(assignments.size()) != document.trial()->markerCount()) return {};
  for (size_t m = 0; m < assignments.size(); ++m) {
    assignments[m].weight = document.weightOfMarker(static_cast<int>(m));
    assignments[m].noisy = document.isMarkerNoisy(static_cast<int>(m));
  }
  return assignments;
}

void JointPreview::drop() {
  pending_ = false;
  const bool had = joints_ != nullptr;
  joints_.reset();
  affected_.clear();
  if (had) emit previewChanged();
}

void JointPreview::schedule() {
  if (running_) {
    pending_ = true;
    return;
  }
  start();
}

void JointPreview::start() {
  pending_ = false;
  if (!document_ || !document_->fitSolution() || !document_->skeletonTemplate()) return;
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  // A template edited since the fit has other joints: the fit cannot be previewed on it.
  if (static_cast<int>(fit->local.joints.size()) !=
      document_->skeletonTemplate()->articulationCount()) {
    return;
  }
  std::vector<MarkerAssignment> assignments = previewAssignments(*document_);
  if (assignments.empty()) return;

  // The joints whose centre fits use a marker whose weight or flag is not the fit's.
  std::vector<int> changed;
  for (size_t m = 0; m < assignments.size(); ++m) {
    const MarkerAssignment& before = fit->local.assignments[m];
    if (assignments[m].weight != before.weight || assignments[m].noisy != before.noisy) {
      changed.push_back(static_cast<int>(m));
    }
  }
  if (changed.empty()) {
    drop();
    return;
  }
  std::vector<int> affected;
  for (const JointEstimate& joint : fit->local.joints) {
    bool uses = false;
    for (const JointDirection& direction : joint.directions) {
      for (const CentreFit& centre : direction.fits) {
        uses = uses || std::find(changed.begin(), changed.end(), centre.marker) != changed.end();
      }
    }
    if (uses) affected.push_back(joint.articulation);
  }

  fit_ = fit;
  runningAffected_ = std::move(affected);
  running_ = true;
  watcher_->setFuture(
      QtConcurrent::run([trial = document_->trial(), skeleton = *document_->skeletonTemplate(),
                         assignments = std::move(assignments), settings = fit->request.local]() {
        // A failed estimate (weights the stage refuses, no memory) shows no preview.
        try {
          return estimateJoints(*trial, skeleton, assignments, settings, nullptr);
        } catch (const std::exception&) {
          return std::vector<JointEstimate>();
        }
      }));
}

void JointPreview::onFinished() {
  std::vector<JointEstimate> joints = watcher_->result();
  running_ = false;
  const bool current = fit_ && document_ && document_->fitSolution() == fit_;
  fit_.reset();
  if (current && !joints.empty()) {
    joints_ = std::make_shared<const std::vector<JointEstimate>>(std::move(joints));
    affected_ = runningAffected_;
    emit previewChanged();
  } else if (current && joints_) {
    joints_.reset();
    affected_.clear();
    emit previewChanged();
  }
  if (pending_) start();
}

void JointPreview::waitForFinished() { detail::waitForReport(watcher_, running_); }

}  // namespace skelfit::app
