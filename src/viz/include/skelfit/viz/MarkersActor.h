#pragma once
// The markers of one frame of a trial: a sphere per seen marker, coloured per marker, and
// optional labels.

#include <memory>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/viz/Color.h"
#include "skelfit/viz/SceneObject.h"

class vtkActor;
class vtkActor2D;

namespace skelfit::viz {

/// Draws the markers of the current frame of a MarkerTrial as glyph spheres.
///
/// Missing samples are not drawn. Each marker has its own colour (setMarkerColors); the selected
/// marker is drawn larger, in selectionColor(). Labels are placed by VTK's label
/// placement so that they do not overlap; the selected marker's label has the highest priority.
class MarkersActor : public SceneObject {
 public:
  MarkersActor();
  ~MarkersActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  void setVisible(bool visible) override;
  bool isVisible() const override;

  /// The trial to draw (shared, read only); null draws nothing. Resets colours to unassigned
  /// when the marker count changes.
  void setTrial(std::shared_ptr<const MarkerTrial> trial);
  const std::shared_ptr<const MarkerTrial>& trial() const;

  /// Frame index (0-based) to draw; out-of-range frames draw nothing.
  void setFrame(int frame);
  int frame() const;

  /// One colour per marker of the trial; missing entries are drawn unassignedColor().
  void setMarkerColors(std::vector<Color> colors);
  const std::vector<Color>& markerColors() const;

  /// Marker to highlight, or -1.
  void setSelectedMarker(int marker);
  int selectedMarker() const;

  /// Sphere radius in mm (default 15: a little larger than real markers, to be seen from afar).
  void setRadius(double radius);
  double radius() const;

  /// Shows the marker labels (hidden by default).
  void setLabelsVisible(bool visible);
  bool labelsVisible() const;
  /// Label font size in points (default 13).
  void setLabelFontSize(int size);

  /// Number of markers drawn in the current frame (the seen ones).
  int drawnCount() const;

  /// Marker drawn nearest to a display position (VTK display coordinates: pixels, origin at the
  /// bottom left) within `tolerance` pixels of its centre, or -1. The renderer must have been
  /// rendered with this actor.
  int pick(vtkRenderer* renderer, double displayX, double displayY, double tolerance) const;

  /// The sphere actor and the label overlay, for tests and custom pipelines.
  vtkActor* sphereActor() const;
  vtkActor2D* labelActor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
