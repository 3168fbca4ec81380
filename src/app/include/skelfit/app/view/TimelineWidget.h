#pragma once
// Playback controls: play/pause, step, a scrub slider, frame and time readouts, and a strip of
// the selected marker's gaps and of the capture faults the last fit found on it.

#include <QElapsedTimer>
#include <QWidget>

class QComboBox;
class QLabel;
class QSlider;
class QSpinBox;
class QTimer;
class QToolButton;

namespace skelfit::app {

class Document;
class MissingStrip;

/// Drives a Document's current frame. Playback runs in real time at the trial's rate (times the
/// chosen speed), dropping frames when drawing is slower, and loops at the end.
class TimelineWidget : public QWidget {
  Q_OBJECT

 public:
  explicit TimelineWidget(QWidget* parent = nullptr);
  ~TimelineWidget() override;

  /// The document to drive (not owned; may be null).
  void setDocument(Document* document);

  bool isPlaying() const { return playing_; }
  /// Playback speed relative to real time (default 1).
  double playbackSpeed() const { return speed_; }
  void setPlaybackSpeed(double speed);

  QSlider* slider() const { return slider_; }
  QToolButton* playButton() const { return playButton_; }
  QSpinBox* frameSpinBox() const { return frameSpin_; }
  QLabel* timeLabel() const { return timeLabel_; }
  QLabel* gapLabel() const { return gapLabel_; }
  MissingStrip* missingStrip() const { return strip_; }

 public slots:
  void play();
  void pause();
  void togglePlay();
  void stepForward();
  void stepBackward();
  void goToFirst();
  void goToLast();
  /// Moves to the first frame of the selected marker's next gap after the current frame (or of
  /// its previous gap before it); false, staying put, when there is none or no marker is
  /// selected.
  bool goToNextGap();
  bool goToPreviousGap();

 signals:
  void playingChanged(bool playing);

 private:
  void onTrialChanged();
  void onFrameChanged(int frame);
  void onSelectionChanged(int marker);
  void onFitChanged();
  void onTick();
  void restartClock();
  void updateReadout();

  Document* document_ = nullptr;
  QToolButton* firstButton_ = nullptr;
  QToolButton* previousButton_ = nullptr;
  QToolButton* playButton_ = nullptr;
  QToolButton* nextButton_ = nullptr;
  QToolButton* lastButton_ = nullptr;
  QSlider* slider_ = nullptr;
  QSpinBox* frameSpin_ = nullptr;
  QLabel* timeLabel_ = nullptr;
  QComboBox* speedBox_ = nullptr;
  MissingStrip* strip_ = nullptr;
  QLabel* gapLabel_ = nullptr;
  QTimer* timer_ = nullptr;
  QElapsedTimer clock_;
  bool playing_ = false;
  double speed_ = 1.0;
  int clockStartFrame_ = 0;
  int lastPlayedFrame_ = -1;
  bool updating_ = false;
};

}  // namespace skelfit::app
