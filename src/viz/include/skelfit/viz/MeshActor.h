#pragma once
// A triangle mesh whose vertices move (a skinned envelope following the motion).

#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

#include "skelfit/viz/Color.h"
#include "skelfit/viz/SceneObject.h"

class vtkActor;

namespace skelfit::viz {

/// Draws a triangle mesh with smooth shading (vertex normals recomputed whenever the vertices
/// move), in one colour with an adjustable opacity.
class MeshActor : public SceneObject {
 public:
  MeshActor();
  ~MeshActor() override;

  void addTo(vtkRenderer* renderer) override;
  void removeFrom(vtkRenderer* renderer) override;
  /// Shows or hides the mesh; an empty mesh is never shown.
  void setVisible(bool visible) override;
  bool isVisible() const override;

  /// Sets the mesh. Throws std::invalid_argument for a triangle indexing past the vertices.
  void setMesh(const std::vector<Eigen::Vector3f>& vertices,
               const std::vector<std::array<int, 3>>& triangles);
  /// Moves the vertices (same count as setMesh). Throws std::invalid_argument otherwise.
  void setVertexPositions(const std::vector<Eigen::Vector3f>& vertices);
  /// The vertex positions given to VTK.
  std::vector<Eigen::Vector3f> vertexPositions() const;
  /// Removes the mesh.
  void clear();

  void setColor(const Color& color);
  /// Opacity in [0, 1] (clamped).
  void setOpacity(double opacity);
  double opacity() const;

  int vertexCount() const;
  int triangleCount() const;
  vtkActor* actor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skelfit::viz
