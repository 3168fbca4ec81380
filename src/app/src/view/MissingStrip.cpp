#include "skelfit/app/view/MissingStrip.h"

#include <QHelpEvent>
#include <QMouseEvent>
#include <QPainter>
#include <QToolTip>
#include <algorithm>
#include <cmath>

namespace skelfit::app {

std::vector<std::pair<int, int>> missingRuns(const MarkerTrial& trial, int marker) {
  std::vector<std::pair<int, int>> runs;
  if (marker < 0 || marker >= trial.markerCount()) return runs;
  int start = -1;
  for (int f = 0; f < trial.frameCount(); ++f) {
    const bool missing = trial.isMissing(f, marker);
    if (missing && start < 0) start = f;
    if (!missing && start >= 0) {
      runs.emplace_back(start, f - 1);
      start = -1;
    }
  }
  if (start >= 0) runs.emplace_back(start, trial.frameCount() - 1);
  return runs;
}

QColor faultColor(FaultKind kind) {
  switch (kind) {
    case FaultKind::kSwap: return QColor(150, 90, 230);
    case FaultKind::kGhost: return QColor(240, 180, 40);
    case FaultKind::kDetached: return QColor(230, 60, 200);
    case FaultKind::kGap: return QColor(220, 70, 60);
  }
  return QColor(220, 70, 60);
}

MissingStrip::MissingStrip(QWidget* parent) : QWidget(parent) {
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
  setMouseTracking(false);
  setToolTip(tr("Where the selected marker is missing (red) or faulted (swapped label violet, "
                "ghost amber, came off magenta)"));
}

MissingStrip::~MissingStrip() = default;

void MissingStrip::setTrial(std::shared_ptr<const MarkerTrial> trial) {
  trial_ = std::move(trial);
  currentFrame_ = 0;
  updateRuns();
}

void MissingStrip::setMarker(int marker) {
  marker_ = marker;
  updateRuns();
}

void MissingStrip::setCurrentFrame(int frame) {
  if (frame == currentFrame_) return;
  currentFrame_ = frame;
  update();
}

void MissingStrip::setFaults(std::shared_ptr<const FaultReport> faults) {
  faults_ = std::move(faults);
  updateRuns();
}

void MissingStrip::updateRuns() {
  runs_ = trial_ ? missingRuns(*trial_, marker_) : std::vector<std::pair<int, int>>();
  faultRuns_.clear();
  if (trial_ && faults_ && marker_ >= 0 && marker_ < trial_->markerCount()) {
    for (const MarkerFault& fault : faults_->faults) {
      if (fault.marker != marker_ || fault.kind == FaultKind::kGap) continue;
      // Only faults of this trial's marker: the report must be of a trial with its labels.
      if (fault.label != trial_->labels()[marker_]) continue;
      for (const FrameRange& r : fault.frames) {
        if (r.first < 0 || r.last >= trial_->frameCount()) continue;
        faultRuns_.push_back({r.first, r.last, fault.kind, QString::fromStdString(fault.partner)});
      }
    }
    std::sort(faultRuns_.begin(), faultRuns_.end(),
              [](const FaultRun& a, const FaultRun& b) { return a.first < b.first; });
  }
  update();
}

int MissingStrip::frameCount() const { return trial_ ? trial_->frameCount() : 0; }

int MissingStrip::frameAt(int x) const {
  const int frames = frameCount();
  const QRect area = contentsRect();
  if (frames <= 0 || area.width() <= 0) return 0;
  const int frame =
      static_cast<int>(std::floor(static_cast<double>(x - area.left()) * frames / area.width()));
  return std::clamp(frame, 0, frames - 1);
}

int MissingStrip::positionOf(int frame) const {
  const int frames = frameCount();
  const QRect area = contentsRect();
  if (frames <= 0) return area.left();
  return area.left() + static_cast<int>(std::lround((frame + 0.5) * area.width() / frames));
}

QSize MissingStrip::sizeHint() const { return {400, 10}; }
QSize MissingStrip::minimumSizeHint() const { return {50, 10}; }

void MissingStrip::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  // The contents rectangle lines up with the timeline slider's groove (see TimelineWidget).
  const QRect area = contentsRect();
  painter.fillRect(area, QColor(38, 41, 48));
  const int frames = frameCount();
  if (frames <= 0) return;
  const double pixelsPerFrame = static_cast<double>(area.width()) / frames;
  if (marker_ >= 0 && marker_ < trial_->markerCount()) {
    painter.fillRect(area.adjusted(0, 2, 0, -2), QColor(70, 120, 90));
    for (const auto& [first, last] : runs_) {
      const int left = area.left() + static_cast<int>(std::floor(first * pixelsPerFrame));
      // At least one pixel, so that a one-frame gap in a long trial still shows.
      const int right = std::max(
          left + 1, area.left() + static_cast<int>(std::ceil((last + 1) * pixelsPerFrame)));
      painter.fillRect(QRect(QPoint(left, area.top()), QPoint(right - 1, area.bottom())),
                       QColor(220, 70, 60));
    }
    // Faulted stretches over the lower half: the samples are there but the fit left them out.
    const int middle = area.top() + area.height() / 2;
    for (const FaultRun& run : faultRuns_) {
      const int left = area.left() + static_cast<int>(std::floor(run.first * pixelsPerFrame));
      const int right = std::max(
          left + 1, area.left() + static_cast<int>(std::ceil((run.last + 1) * pixelsPerFrame)));
      painter.fillRect(QRect(QPoint(left, middle), QPoint(right - 1, area.bottom())),
                       faultColor(run.kind));
    }
  }
  const int cursor = positionOf(currentFrame_);
  painter.setPen(QPen(QColor(240, 240, 240), 2));
  painter.drawLine(cursor, area.top(), cursor, area.bottom());
}

void MissingStrip::mousePressEvent(QMouseEvent* event) {
  if (event->button() == Qt::LeftButton && frameCount() > 0) {
    emit frameRequested(frameAt(event->pos().x()));
  }
}

void MissingStrip::mouseMoveEvent(QMouseEvent* event) {
  if ((event->buttons() & Qt::LeftButton) && frameCount() > 0) {
    emit frameRequested(frameAt(event->pos().x()));
  }
}

bool MissingStrip::event(QEvent* event) {
  if (event->type() == QEvent::ToolTip && trial_) {
    const auto* help = static_cast<QHelpEvent*>(event);
    const int frame = frameAt(help->pos().x());
    QString text = tr("Frame %1").arg(trial_->firstFrame() + frame);
    for (const auto& [first, last] : runs_) {
      if (frame >= first && frame <= last) {
        text += tr(": missing in frames %1-%2 (%3 frames)")
                    .arg(trial_->firstFrame() + first)
                    .arg(trial_->firstFrame() + last)
                    .arg(last - first + 1);
        break;
      }
    }
    for (const FaultRun& run : faultRuns_) {
      if (frame < run.first || frame > run.last) continue;
      const QString frames = run.first == run.last
                                 ? tr("frame %1").arg(trial_->firstFrame() + run.first)
                                 : tr("frames %1-%2")
                                       .arg(trial_->firstFrame() + run.first)
                                       .arg(trial_->firstFrame() + run.last);
      switch (run.kind) {
        case FaultKind::kSwap:
          text +=
              tr(": label swapped with %1 in %2 (samples given to %1)").arg(run.partner, frames);
          break;
        case FaultKind::kGhost:
          text += tr(": ghost in %1 (left out of the fit)").arg(frames);
          break;
        case FaultKind::kDetached:
          text += tr(": came off its segment in %1 (left out of the fit)").arg(frames);
          break;
        case FaultKind::kGap:
          break;
      }
      break;
    }
    QToolTip::showText(help->globalPos(), text, this);
    return true;
  }
  return QWidget::event(event);
}

}  // namespace skelfit::app
