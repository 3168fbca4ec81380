#pragma once
// Common interface of the things the studio draws in its 3D view.

class vtkRenderer;

namespace skelfit::viz {

/// A domain object drawn by one or a few VTK props. The object owns its props; adding it to a
/// renderer makes the renderer hold references too, so it must be removed before it is dropped
/// if the renderer lives on.
class SceneObject {
 public:
  SceneObject() = default;
  SceneObject(const SceneObject&) = delete;
  SceneObject& operator=(const SceneObject&) = delete;
  virtual ~SceneObject() = default;

  /// Adds the object's props to the renderer.
  virtual void addTo(vtkRenderer* renderer) = 0;
  /// Removes the object's props from the renderer.
  virtual void removeFrom(vtkRenderer* renderer) = 0;

  /// Shows or hides all the object's props.
  virtual void setVisible(bool visible) = 0;
  virtual bool isVisible() const = 0;
};

}  // namespace skelfit::viz
