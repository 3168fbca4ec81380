#pragma once
// A posed skeleton: joints and the bones between them.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "skelfit/viz/Color.h"
#include "skelfit/viz/SceneObject.h"

class vtkActor;

namespace skelfit::viz {

/// Draws joints as spheres and bones as tubes from joint positions and parent indices (the
/// layout of SkeletonTemplate: parent[i] < i, -1 for the root). Joints with a non-finite
/// position are skipped, with their bones.
class SkeletonActor : public SceneObject {
 public:
  SkeletonActor();
  ~SkeletonActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  void setVisible(bool visible) override;
  bool isVisible() const override;

  /// Sets the pose to draw. `parents` has one entry per joint; entries out of range or not below
  /// their own index are treated as roots. Throws std::invalid_argument on a size mismatch.
  void setSkeleton(const std::vector<Eigen::Vector3d>& joints, const std::vector<int>& parents);
  /// Moves the joints without changing the tree (same joint count as setSkeleton).
  void setJointPositions(const std::vector<Eigen::Vector3d>& joints);

  /// One colour per joint (its sphere and the bone to its parent); default: segmentColor(i).
  void setJointColors(std::vector<Color> colors);
  /// Uses one colour for the whole skeleton.
  void setUniformColor(const Color& color);

  /// Joint sphere radius in mm (default 18); bone tube radius in mm (default 7).
  void setJointRadius(double radius);
  double jointRadius() const;
  void setBoneRadius(double radius);
  /// Draws bones as thin lines instead of tubes.
  void setBonesAsLines(bool lines);

  int jointCount() const;
  /// Number of bones drawn (pairs of finite joints).
  int boneCount() const;

  vtkActor* jointActor() const;
  vtkActor* boneActor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
