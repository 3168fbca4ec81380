#pragma once
// The path of one marker over a range of frames.

#include <memory>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/viz/Color.h"
#include "skelfit/viz/SceneObject.h"

class vtkActor;

namespace skelfit::viz {

/// Draws the trajectory of one marker as a polyline over frames [begin, end). The line breaks
/// where the marker is missing, so gaps show as gaps rather than as straight jumps.
class TrajectoryActor : public SceneObject {
 public:
  TrajectoryActor();
  ~TrajectoryActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  void setVisible(bool visible) override;
  bool isVisible() const override;

  void setTrial(std::shared_ptr<const MarkerTrial> trial);
  /// Marker whose path is drawn, or -1 for none.
  void setMarker(int marker);
  int marker() const;
  /// Frames drawn, [begin, end), clamped to the trial.
  void setFrameRange(int begin, int end);
  int beginFrame() const;
  int endFrame() const;

  void setColor(const Color& color);
  /// Line width in pixels (default 2).
  void setLineWidth(double width);

  /// Number of polyline pieces drawn (one per run of seen samples).
  int pieceCount() const;
  /// Number of samples drawn.
  int sampleCount() const;

  vtkActor* actor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
