#pragma once
// A strip along the timeline showing where one marker is missing, and where the fit found it
// faulted (a swapped label, a ghost, a marker that came off).

#include <QWidget>
#include <memory>
#include <utility>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/solver/Faults.h"

namespace skelfit::app {

/// Runs of consecutive frames [first, last] (inclusive, 0-based) in which a marker is missing.
std::vector<std::pair<int, int>> missingRuns(const MarkerTrial& trial, int marker);

/// A stretch of frames [first, last] (inclusive, 0-based) in which a marker is faulted.
struct FaultRun {
  int first = 0;
  int last = 0;
  FaultKind kind = FaultKind::kGhost;
  QString partner;  ///< a swap's other label
};

/// The colour a fault of that kind is painted in: swaps violet, ghosts amber, detached markers
/// magenta (gaps are painted as missing, red).
QColor faultColor(FaultKind kind);

/// Paints the frames of a trial left to right: seen frames of the marker in a calm colour,
/// missing runs in red, its faulted runs (setFaults) in their kind's colour over the lower half,
/// the current frame as a cursor. Clicking or dragging asks for a frame.
class MissingStrip : public QWidget {
  Q_OBJECT

 public:
  explicit MissingStrip(QWidget* parent = nullptr);
  ~MissingStrip() override;

  void setTrial(std::shared_ptr<const MarkerTrial> trial);
  /// Marker whose gaps are shown, or -1 (then the strip is blank).
  void setMarker(int marker);
  int marker() const { return marker_; }
  void setCurrentFrame(int frame);
  /// The capture faults of the trial shown (the fit's, FitSolution::faults), or null.
  void setFaults(std::shared_ptr<const FaultReport> faults);

  /// The selected marker's faulted runs (swaps, ghosts, detached; its long gaps are among the
  /// missing runs), in frame order.
  const std::vector<FaultRun>& faultRuns() const { return faultRuns_; }
  /// The missing runs shown (empty without a marker).
  const std::vector<std::pair<int, int>>& runs() const { return runs_; }
  /// Frame under a horizontal position in the widget.
  int frameAt(int x) const;
  /// Horizontal position of the centre of a frame.
  int positionOf(int frame) const;

  QSize sizeHint() const override;
  QSize minimumSizeHint() const override;

 signals:
  void frameRequested(int frame);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  bool event(QEvent* event) override;

 private:
  void updateRuns();
  int frameCount() const;

  std::shared_ptr<const MarkerTrial> trial_;
  int marker_ = -1;
  int currentFrame_ = 0;
  std::vector<std::pair<int, int>> runs_;
  std::shared_ptr<const FaultReport> faults_;
  std::vector<FaultRun> faultRuns_;
};

}  // namespace skelfit::app
