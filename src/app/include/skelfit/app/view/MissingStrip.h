#pragma once
// A strip along the timeline showing where one marker is missing.

#include <QWidget>
#include <memory>
#include <utility>
#include <vector>

#include "skelfit/core/MarkerTrial.h"

namespace skelfit::app {

/// Runs of consecutive frames [first, last] (inclusive, 0-based) in which a marker is missing.
std::vector<std::pair<int, int>> missingRuns(const MarkerTrial& trial, int marker);

/// Paints the frames of a trial left to right: seen frames of the marker in a calm colour,
/// missing runs in red, the current frame as a cursor. Clicking or dragging asks for a frame.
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
};

}  // namespace skelfit::app
