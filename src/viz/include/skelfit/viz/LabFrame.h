#pragma once
// The lab's floor grid and coordinate axes, and which lab axis points up.

#include <Eigen/Core>
#include <memory>

#include "skelfit/viz/SceneObject.h"

namespace skelfit::viz {

/// The vertical axis of a lab (C3D labs are mostly Z up; the skeleton templates are Y up).
enum class UpAxis { kY, kZ };

/// Unit vector of the up axis.
Eigen::Vector3d upVector(UpAxis up);
/// Unit vector a standing actor is assumed to face: +Z when Y is up (the templates' convention),
/// +X when Z is up (the usual walkway direction).
Eigen::Vector3d forwardVector(UpAxis up);
/// Unit vector to the actor's left: up x forward.
Eigen::Vector3d leftVector(UpAxis up);

/// Draws the floor as a square grid of lines through the origin of the up axis (minor lines
/// every `spacing`, major ones every ten), and the lab axes at the origin (X red, Y green,
/// Z blue, labelled).
class LabFrameActor : public SceneObject {
 public:
  LabFrameActor();
  ~LabFrameActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  void setVisible(bool visible) override;
  bool isVisible() const override;

  void setUpAxis(UpAxis up);
  UpAxis upAxis() const;

  /// The grid covers a square of side `size` mm centred on `center` (projected on the floor),
  /// with lines every `spacing` mm. The square is snapped to whole multiples of the major
  /// spacing so that lines stay at round lab coordinates.
  void setGrid(const Eigen::Vector3d& center, double size, double spacing);
  double gridSize() const;
  double gridSpacing() const;

  /// Length of the lab axes arrows in mm (default 300).
  void setAxesLength(double length);

  void setGridVisible(bool visible);
  void setAxesVisible(bool visible);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
