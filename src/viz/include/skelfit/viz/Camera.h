#pragma once
// Framing the 3D view: bounds of trial data, a guess of the lab's up axis, camera presets.

#include <Eigen/Geometry>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/viz/LabFrame.h"

class vtkRenderer;

namespace skelfit::viz {

/// Standard viewpoints, named from the actor's point of view (see forwardVector()).
enum class CameraPreset {
  kFront,        ///< looking at the actor's front, horizontal
  kSide,         ///< from the actor's left, horizontal
  kTop,          ///< from above, the actor's front towards the top of the screen
  kPerspective,  ///< three-quarter view from the front-left, slightly above
};

/// Bounds of the seen samples of one frame (an empty box when none is seen).
Eigen::AlignedBox3d frameBounds(const MarkerTrial& trial, int frame);

/// Bounds of the seen samples over the trial. Long trials are sampled (at most `maxFrames`
/// frames, evenly spread, first and last included). Empty when nothing is seen.
Eigen::AlignedBox3d trialBounds(const MarkerTrial& trial, int maxFrames = 600);

/// Seen marker positions over the trial, from at most `maxFrames` evenly spread frames: what the
/// camera frames.
std::vector<Eigen::Vector3d> trialSamplePoints(const MarkerTrial& trial, int maxFrames = 60);

/// The volume of a standing adult around the lab origin, for views without data.
Eigen::AlignedBox3d defaultBounds(UpAxis up);

/// Guesses which lab axis is vertical from the data: the body is taller than it is deep, and
/// the lowest markers (the feet) stay near the floor. Returns Z when there is no evidence.
UpAxis guessUpAxis(const MarkerTrial& trial);

/// Points the renderer's active camera along a preset and frames the points: seen in
/// perspective, they fill the view with a small margin. `aspect` is the viewport's
/// width / height; 0 takes the renderer's current one (only right once the window has its final
/// size). No points frame a 2 m cube at the origin.
void applyCameraPreset(vtkRenderer* renderer, CameraPreset preset, UpAxis up,
                       const std::vector<Eigen::Vector3d>& points, double aspect = 0.0);
/// The same, framing the corners of a box.
void applyCameraPreset(vtkRenderer* renderer, CameraPreset preset, UpAxis up,
                       const Eigen::AlignedBox3d& bounds, double aspect = 0.0);

/// Keeps the camera direction and moves it so that the points fill the view (as above).
void fitCamera(vtkRenderer* renderer, const std::vector<Eigen::Vector3d>& points,
               double aspect = 0.0);
void fitCamera(vtkRenderer* renderer, const Eigen::AlignedBox3d& bounds, double aspect = 0.0);

}  // namespace skelfit::viz
