#pragma once
// A marker's trajectory around a joint with the centre-of-rotation fit made of it (paper Fig. 6
// and 11): the path as a polyline, the fitted sphere (wireframe) or circle, its centre, and the
// joint centre, all given in lab coordinates.

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "skelfit/viz/Color.h"
#include "skelfit/viz/SceneObject.h"

namespace skelfit::viz {

/// What the fit drawn is.
enum class FitShape { kNone, kSphere, kCircle };

class RotationFitActor : public SceneObject {
 public:
  RotationFitActor();
  ~RotationFitActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  void setVisible(bool visible) override;
  bool isVisible() const override;

  /// The path, lab mm; the line breaks at NaN points. Empty hides it.
  void setPath(const std::vector<Eigen::Vector3d>& points);
  /// The known points of the path as drawn (in order).
  std::vector<Eigen::Vector3d> pathPoints() const;
  void setPathColor(const Color& color);

  /// A wireframe sphere.
  void setSphere(const Eigen::Vector3d& centre, double radius);
  /// A circle of centre `centre` in the plane of normal `axis`.
  void setCircle(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis, double radius);
  /// No sphere or circle (and no fit centre).
  void clearFit();
  FitShape fitShape() const;
  const Eigen::Vector3d& fitCentre() const;
  const Eigen::Vector3d& fitAxis() const;
  double fitRadius() const;

  /// The joint centre drawn as a small sphere; nothing hides it.
  void setJoint(const std::optional<Eigen::Vector3d>& joint);
  const std::optional<Eigen::Vector3d>& joint() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
