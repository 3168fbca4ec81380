#include "skelfit/app/jobs/EnvelopeBuilder.h"

#include <QCoreApplication>
#include <QFutureWatcher>
#include <QtConcurrent/QtConcurrentRun>
#include <chrono>
#include <exception>
#include <new>

#include "detail/ViewSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"

namespace skelfit::app {

EnvelopeBuilder::EnvelopeBuilder(Document* document, QObject* parent)
    : QObject(parent), document_(document), watcher_(new QFutureWatcher<Outcome>(this)) {
  connect(watcher_, &QFutureWatcher<Outcome>::finished, this, &EnvelopeBuilder::onFinished);
}

EnvelopeBuilder::~EnvelopeBuilder() { watcher_->waitForFinished(); }

bool EnvelopeBuilder::build() {
  const std::shared_ptr<const FitSolution> solution =
      document_ ? document_->fitSolution() : nullptr;
  if (!solution) return false;
  if (watcher_->isRunning()) {
    pending_ = solution;
    return true;
  }
  start(solution);
  return true;
}

void EnvelopeBuilder::start(std::shared_ptr<const FitSolution> solution) {
  pending_.reset();
  const envelope::EnvelopeSettings settings = settings_;
  watcher_->setFuture(QtConcurrent::run([solution, settings]() {
    Outcome outcome;
    outcome.solution = solution;
    const auto start = std::chrono::steady_clock::now();
    try {
      outcome.envelope = std::make_shared<const envelope::Envelope>(
          envelope::buildEnvelope(solution->skeleton(), settings));
    } catch (const std::bad_alloc&) {
      outcome.error = QCoreApplication::translate("EnvelopeBuilder", "not enough memory");
    } catch (const std::exception& error) {
      outcome.error = QString::fromLocal8Bit(error.what());
    }
    outcome.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return outcome;
  }));
  if (!busy_) {
    busy_ = true;
    emit busyChanged(true);
  }
}

void EnvelopeBuilder::waitForFinished() { detail::waitForReport(watcher_, busy_); }

void EnvelopeBuilder::onFinished() {
  const Outcome outcome = watcher_->result();
  if (pending_) {
    start(pending_);
    return;
  }
  busy_ = false;
  emit busyChanged(false);
  if (!outcome.envelope) {
    emit finished(false, tr("The envelope could not be built: %1").arg(outcome.error));
    return;
  }
  if (!document_ || document_->fitSolution() != outcome.solution) {
    emit finished(false, tr("The fit changed while its envelope was built; it was dropped"));
    return;
  }
  document_->setEnvelope(outcome.envelope);
  emit finished(true, tr("Envelope built in %1 s: %2 triangles, %3 vertices")
                          .arg(outcome.seconds, 0, 'f', 2)
                          .arg(outcome.envelope->triangles.size())
                          .arg(outcome.envelope->vertices.size()));
}

}  // namespace skelfit::app
