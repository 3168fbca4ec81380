#include "skelfit/app/view/TimelineWidget.h"

#include <QComboBox>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QSignalBlocker>
#include <QSlider>
#include <QSpinBox>
#include <QStringList>
#include <QStyle>
#include <QTimer>
#include <QToolButton>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/view/MissingStrip.h"

namespace skelfit::app {

namespace {

QToolButton* makeButton(QWidget* parent, QStyle::StandardPixmap icon, const QString& tip,
                        const QString& name) {
  auto* button = new QToolButton(parent);
  button->setIcon(parent->style()->standardIcon(icon));
  button->setToolTip(tip);
  button->setObjectName(name);
  button->setAutoRaise(true);
  return button;
}

}  // namespace

TimelineWidget::TimelineWidget(QWidget* parent) : QWidget(parent) {
  firstButton_ =
      makeButton(this, QStyle::SP_MediaSkipBackward, tr("First frame (Home)"), "firstButton");
  previousButton_ =
      makeButton(this, QStyle::SP_MediaSeekBackward, tr("Previous frame (Left)"), "previousButton");
  playButton_ = makeButton(this, QStyle::SP_MediaPlay, tr("Play / pause (Space)"), "playButton");
  playButton_->setCheckable(true);
  nextButton_ =
      makeButton(this, QStyle::SP_MediaSeekForward, tr("Next frame (Right)"), "nextButton");
  lastButton_ = makeButton(this, QStyle::SP_MediaSkipForward, tr("Last frame (End)"), "lastButton");

  slider_ = new QSlider(Qt::Horizontal, this);
  slider_->setObjectName("frameSlider");
  slider_->setToolTip(tr("Scrub through the trial"));
  slider_->setRange(0, 0);
  slider_->setPageStep(10);

  frameSpin_ = new QSpinBox(this);
  frameSpin_->setObjectName("frameSpinBox");
  frameSpin_->setToolTip(tr("Frame number, as counted in the file"));
  frameSpin_->setPrefix(tr("Frame "));
  frameSpin_->setKeyboardTracking(false);
  frameSpin_->setRange(0, 0);
  frameSpin_->setMinimumWidth(110);

  timeLabel_ = new QLabel(this);
  timeLabel_->setObjectName("timeLabel");
  timeLabel_->setMinimumWidth(150);
  timeLabel_->setTextInteractionFlags(Qt::TextSelectableByMouse);

  speedBox_ = new QComboBox(this);
  speedBox_->setObjectName("speedBox");
  speedBox_->setToolTip(tr("Playback speed"));
  for (double speed : {0.1, 0.25, 0.5, 1.0, 2.0}) {
    speedBox_->addItem(QStringLiteral("%1\u00d7").arg(speed), speed);
  }
  speedBox_->setCurrentIndex(3);

  strip_ = new MissingStrip(this);
  strip_->setObjectName("missingStrip");
  // The slider's handle centre never reaches its ends: inset the strip by half a handle so that
  // a frame sits under the same x in both.
  const int inset = slider_->style()->pixelMetric(QStyle::PM_SliderLength, nullptr, slider_) / 2;
  strip_->setContentsMargins(inset, 0, inset, 0);
  gapLabel_ = new QLabel(this);
  gapLabel_->setObjectName("gapLabel");

  auto* buttons = new QHBoxLayout;
  buttons->setSpacing(0);
  for (QToolButton* button :
       {firstButton_, previousButton_, playButton_, nextButton_, lastButton_}) {
    buttons->addWidget(button);
  }
  auto* readout = new QHBoxLayout;
  readout->addWidget(frameSpin_);
  readout->addWidget(timeLabel_);
  readout->addWidget(speedBox_);

  auto* layout = new QGridLayout(this);
  layout->setContentsMargins(6, 4, 6, 4);
  layout->setVerticalSpacing(2);
  layout->addLayout(buttons, 0, 0);
  layout->addWidget(slider_, 0, 1);
  layout->addLayout(readout, 0, 2);
  layout->addWidget(strip_, 1, 1);
  layout->addWidget(gapLabel_, 1, 2);
  layout->setColumnStretch(1, 1);

  timer_ = new QTimer(this);
  timer_->setInterval(15);
  timer_->setTimerType(Qt::PreciseTimer);
  connect(timer_, &QTimer::timeout, this, &TimelineWidget::onTick);

  connect(firstButton_, &QToolButton::clicked, this, &TimelineWidget::goToFirst);
  connect(previousButton_, &QToolButton::clicked, this, &TimelineWidget::stepBackward);
  connect(nextButton_, &QToolButton::clicked, this, &TimelineWidget::stepForward);
  connect(lastButton_, &QToolButton::clicked, this, &TimelineWidget::goToLast);
  connect(playButton_, &QToolButton::clicked, this, [this](bool checked) {
    if (checked) {
      play();
    } else {
      pause();
    }
  });
  connect(slider_, &QSlider::valueChanged, this, [this](int value) {
    if (document_ && !updating_) document_->setCurrentFrame(value);
  });
  connect(frameSpin_, qOverload<int>(&QSpinBox::valueChanged), this, [this](int value) {
    if (document_ && document_->hasTrial() && !updating_) {
      document_->setCurrentFrame(value - document_->trial()->firstFrame());
    }
  });
  connect(strip_, &MissingStrip::frameRequested, this, [this](int frame) {
    if (document_) document_->setCurrentFrame(frame);
  });
  connect(speedBox_, qOverload<int>(&QComboBox::currentIndexChanged), this,
          [this](int index) { setPlaybackSpeed(speedBox_->itemData(index).toDouble()); });

  onTrialChanged();
}

TimelineWidget::~TimelineWidget() = default;

void TimelineWidget::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::trialChanged, this, &TimelineWidget::onTrialChanged);
    connect(document_, &Document::currentFrameChanged, this, &TimelineWidget::onFrameChanged);
    connect(document_, &Document::selectedMarkerChanged, this, &TimelineWidget::onSelectionChanged);
    connect(document_, &Document::fitSolutionChanged, this, &TimelineWidget::onFitChanged);
    connect(document_, &QObject::destroyed, this, [this] { document_ = nullptr; });
  }
  onTrialChanged();
}

void TimelineWidget::setPlaybackSpeed(double speed) {
  if (!(speed > 0.0)) return;
  speed_ = speed;
  const int index = speedBox_->findData(speed);
  if (index >= 0 && index != speedBox_->currentIndex()) {
    const QSignalBlocker blocker(speedBox_);
    speedBox_->setCurrentIndex(index);
  }
  restartClock();
}

void TimelineWidget::onTrialChanged() {
  pause();
  const bool hasTrial = document_ && document_->hasTrial();
  const int frames = hasTrial ? document_->frameCount() : 0;
  const int first = hasTrial ? document_->trial()->firstFrame() : 0;
  updating_ = true;
  slider_->setRange(0, std::max(0, frames - 1));
  slider_->setPageStep(hasTrial ? std::max(1, static_cast<int>(document_->trial()->rate())) : 10);
  frameSpin_->setRange(first, first + std::max(0, frames - 1));
  updating_ = false;
  strip_->setTrial(hasTrial ? document_->trial() : nullptr);
  onFitChanged();
  for (QWidget* widget :
       std::initializer_list<QWidget*>{firstButton_, previousButton_, playButton_, nextButton_,
                                       lastButton_, slider_, frameSpin_, speedBox_, strip_}) {
    widget->setEnabled(hasTrial && (frames > 1 || widget == frameSpin_));
  }
  onSelectionChanged(document_ ? document_->selectedMarker() : -1);
  onFrameChanged(document_ ? document_->currentFrame() : 0);
}

void TimelineWidget::onFitChanged() {
  // The fit's faults belong to the gym it fitted: none while a session trial is shown (the
  // document has no fit then).
  const std::shared_ptr<const FitSolution> fit =
      document_ && document_->hasTrial() ? document_->fitSolution() : nullptr;
  strip_->setFaults(fit ? std::shared_ptr<const FaultReport>(fit, &fit->faults) : nullptr);
  onSelectionChanged(document_ ? document_->selectedMarker() : -1);
}

void TimelineWidget::onFrameChanged(int frame) {
  updating_ = true;
  slider_->setValue(frame);
  if (document_ && document_->hasTrial()) {
    frameSpin_->setValue(document_->trial()->firstFrame() + frame);
  }
  updating_ = false;
  strip_->setCurrentFrame(frame);
  // A jump made elsewhere (slider, keys, strip) while playing continues from there.
  if (playing_ && frame != lastPlayedFrame_) restartClock();
  updateReadout();
}

void TimelineWidget::onSelectionChanged(int marker) {
  strip_->setMarker(marker);
  if (!document_ || !document_->hasTrial() || marker < 0) {
    gapLabel_->setText(tr("No marker selected"));
    return;
  }
  const MarkerTrial& trial = *document_->trial();
  int missing = 0;
  for (const auto& [first, last] : strip_->runs()) missing += last - first + 1;
  const double share = trial.frameCount() > 0 ? 100.0 * missing / trial.frameCount() : 0.0;
  const QString label = QString::fromStdString(trial.labels()[marker]);
  const int gaps = static_cast<int>(strip_->runs().size());
  QString text;
  if (gaps == 0) {
    text = tr("%1: seen in every frame").arg(label);
  } else {
    const QString count = gaps == 1 ? tr("1 gap") : tr("%1 gaps").arg(gaps);
    text = tr("%1: %2, %3% missing").arg(label, count).arg(share, 0, 'f', 1);
  }
  int faulted = 0, swapped = 0;
  QStringList kinds, partners;
  for (const FaultRun& run : strip_->faultRuns()) {
    const bool swap = run.kind == FaultKind::kSwap;
    (swap ? swapped : faulted) += run.last - run.first + 1;
    const QString kind = QString::fromLatin1(faultKindName(run.kind));
    if (!swap && !kinds.contains(kind)) kinds << kind;
    if (swap && !partners.contains(run.partner)) partners << run.partner;
  }
  if (faulted > 0) {
    text += tr("; %1 frames faulted (%2), left out of the fit").arg(faulted).arg(kinds.join(", "));
  }
  if (swapped > 0) {
    text += tr("; %1 frames swapped, samples given to %2").arg(swapped).arg(partners.join(", "));
  }
  gapLabel_->setText(text);
}

void TimelineWidget::updateReadout() {
  if (!document_ || !document_->hasTrial()) {
    timeLabel_->setText(tr("No trial"));
    return;
  }
  const MarkerTrial& trial = *document_->trial();
  const double end = trial.rate() > 0.0 ? trial.time(std::max(0, trial.frameCount() - 1)) : 0.0;
  timeLabel_->setText(
      tr("%1 s / %2 s").arg(document_->currentTime(), 0, 'f', 3).arg(end, 0, 'f', 3));
}

void TimelineWidget::play() {
  if (playing_ || !document_ || document_->frameCount() < 2) {
    playButton_->setChecked(playing_);
    return;
  }
  playing_ = true;
  playButton_->setChecked(true);
  playButton_->setIcon(style()->standardIcon(QStyle::SP_MediaPause));
  // Playing from the last frame starts over.
  if (document_->currentFrame() >= document_->frameCount() - 1) document_->setCurrentFrame(0);
  restartClock();
  timer_->start();
  emit playingChanged(true);
}

void TimelineWidget::pause() {
  timer_->stop();
  playButton_->setChecked(false);
  playButton_->setIcon(style()->standardIcon(QStyle::SP_MediaPlay));
  if (!playing_) return;
  playing_ = false;
  emit playingChanged(false);
}

void TimelineWidget::togglePlay() {
  if (playing_) {
    pause();
  } else {
    play();
  }
}

void TimelineWidget::restartClock() {
  clock_.restart();
  clockStartFrame_ = document_ ? document_->currentFrame() : 0;
  lastPlayedFrame_ = clockStartFrame_;
}

void TimelineWidget::onTick() {
  if (!document_ || !document_->hasTrial() || document_->frameCount() < 2) {
    pause();
    return;
  }
  const double rate = document_->trial()->rate() > 0.0 ? document_->trial()->rate() : 100.0;
  const double elapsed = clock_.nsecsElapsed() * 1e-9;
  const int frames = document_->frameCount();
  int target = clockStartFrame_ + static_cast<int>(std::floor(elapsed * rate * speed_));
  if (target >= frames) {
    // Loop: start over from the first frame.
    target = 0;
    clock_.restart();
    clockStartFrame_ = 0;
  }
  lastPlayedFrame_ = target;
  document_->setCurrentFrame(target);
}

void TimelineWidget::stepForward() {
  if (document_) document_->setCurrentFrame(document_->currentFrame() + 1);
}

void TimelineWidget::stepBackward() {
  if (document_) document_->setCurrentFrame(document_->currentFrame() - 1);
}

void TimelineWidget::goToFirst() {
  if (document_) document_->setCurrentFrame(0);
}

void TimelineWidget::goToLast() {
  if (document_) document_->setCurrentFrame(document_->frameCount() - 1);
}

}  // namespace skelfit::app

namespace skelfit::app {

namespace {

// First frame of the gap starting at or after `from` (step +1) or before it (step -1), or -1.
int gapStart(const MarkerTrial& trial, int marker, int from, int step) {
  for (int f = from; f >= 0 && f < trial.frameCount(); f += step) {
    if (trial.isMissing(f, marker) && (f == 0 || !trial.isMissing(f - 1, marker))) return f;
  }
  return -1;
}

}  // namespace

bool TimelineWidget::goToNextGap() {
  if (!document_ || !document_->hasTrial() || document_->selectedMarker() < 0) return false;
  const int frame = gapStart(*document_->trial(), document_->selectedMarker(),
                             document_->currentFrame() + 1, +1);
  if (frame < 0) return false;
  pause();
  document_->setCurrentFrame(frame);
  return true;
}

bool TimelineWidget::goToPreviousGap() {
  if (!document_ || !document_->hasTrial() || document_->selectedMarker() < 0) return false;
  const MarkerTrial& trial = *document_->trial();
  const int marker = document_->selectedMarker();
  // Inside a gap, the previous gap start is the start of that gap.
  const int frame = gapStart(trial, marker, document_->currentFrame() - 1, -1);
  if (frame < 0) return false;
  pause();
  document_->setCurrentFrame(frame);
  return true;
}

}  // namespace skelfit::app
