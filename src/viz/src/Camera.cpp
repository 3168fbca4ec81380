#include "skelfit/viz/Camera.h"

#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace skelfit::viz {

Eigen::AlignedBox3d frameBounds(const MarkerTrial& trial, int frame) {
  Eigen::AlignedBox3d box;
  if (frame < 0 || frame >= trial.frameCount()) return box;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (!trial.isMissing(frame, m)) box.extend(trial.position(frame, m));
  }
  return box;
}

namespace {

// Frames to look at: all of a short trial, or `maxFrames` evenly spread over a long one.
std::vector<int> sampledFrames(const MarkerTrial& trial, int maxFrames) {
  std::vector<int> frames;
  const int count = trial.frameCount();
  if (count <= 0) return frames;
  const int wanted = std::max(2, maxFrames);
  if (count <= wanted) {
    for (int f = 0; f < count; ++f) frames.push_back(f);
    return frames;
  }
  for (int i = 0; i < wanted; ++i) {
    frames.push_back(
        static_cast<int>(std::llround(static_cast<double>(i) * (count - 1) / (wanted - 1))));
  }
  return frames;
}

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace

Eigen::AlignedBox3d trialBounds(const MarkerTrial& trial, int maxFrames) {
  Eigen::AlignedBox3d box;
  for (int f : sampledFrames(trial, maxFrames)) box.extend(frameBounds(trial, f));
  return box;
}

std::vector<Eigen::Vector3d> trialSamplePoints(const MarkerTrial& trial, int maxFrames) {
  std::vector<Eigen::Vector3d> points;
  for (int f : sampledFrames(trial, maxFrames)) {
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (!trial.isMissing(f, m)) points.push_back(trial.position(f, m));
    }
  }
  return points;
}

Eigen::AlignedBox3d defaultBounds(UpAxis up) {
  const Eigen::Vector3d horizontal = Eigen::Vector3d::Ones() - upVector(up);
  return Eigen::AlignedBox3d(-500.0 * horizontal, 500.0 * horizontal + 1800.0 * upVector(up));
}

UpAxis guessUpAxis(const MarkerTrial& trial) {
  // For each candidate, the typical per-frame extent of the body along it and the typical
  // height of its lowest marker. Upright bodies are about 1.7 m tall and rarely as deep; the
  // lowest markers (feet) sit a few centimetres above a floor at 0.
  std::vector<double> extentY, extentZ, lowestY, lowestZ;
  for (int f : sampledFrames(trial, 200)) {
    const Eigen::AlignedBox3d box = frameBounds(trial, f);
    if (box.isEmpty()) continue;
    extentY.push_back(box.sizes().y());
    extentZ.push_back(box.sizes().z());
    lowestY.push_back(box.min().y());
    lowestZ.push_back(box.min().z());
  }
  if (extentY.empty()) return UpAxis::kZ;
  const auto score = [](double extent, double lowest) {
    const bool nearFloor = lowest > -150.0 && lowest < 400.0;
    return extent * (nearFloor ? 1.0 : 0.5);
  };
  const double y = score(median(extentY), median(lowestY));
  const double z = score(median(extentZ), median(lowestZ));
  return y > 1.15 * z ? UpAxis::kY : UpAxis::kZ;
}

namespace {

std::vector<Eigen::Vector3d> cornersOf(const Eigen::AlignedBox3d& bounds) {
  const Eigen::AlignedBox3d box = bounds.isEmpty()
                                      ? Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1000.0),
                                                            Eigen::Vector3d::Constant(1000.0))
                                      : bounds;
  std::vector<Eigen::Vector3d> corners;
  for (int corner = 0; corner < 8; ++corner) {
    corners.push_back(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)));
  }
  return corners;
}

// Moves the camera along its current direction so that the points, seen in perspective, fill
// the viewport with a margin. Unlike vtkRenderer::ResetCamera (which fits the bounding sphere)
// this frames a tall, thin body tightly and respects the viewport's aspect ratio.
void framePoints(vtkRenderer* renderer, const std::vector<Eigen::Vector3d>& points, double margin,
                 double aspectRatio) {
  if (points.empty()) {
    framePoints(renderer, cornersOf(Eigen::AlignedBox3d()), margin, aspectRatio);
    return;
  }
  vtkCamera* camera = renderer->GetActiveCamera();
  Eigen::Vector3d position, focal, viewUp;
  camera->GetPosition(position.data());
  camera->GetFocalPoint(focal.data());
  camera->GetViewUp(viewUp.data());
  Eigen::Vector3d toCamera = position - focal;
  if (toCamera.norm() < 1e-9) toCamera = Eigen::Vector3d::UnitZ();
  toCamera.normalize();
  Eigen::Vector3d right = viewUp.cross(toCamera);
  if (right.norm() < 1e-9) right = toCamera.unitOrthogonal();
  right.normalize();
  const Eigen::Vector3d up = toCamera.cross(right);

  // Extents in the camera's axes; the focal point goes to the middle of the right/up ranges.
  Eigen::AlignedBox3d extents;
  for (const Eigen::Vector3d& p : points) {
    extents.extend(Eigen::Vector3d(p.dot(right), p.dot(up), p.dot(toCamera)));
  }
  const Eigen::Vector3d middle = extents.center();
  const Eigen::Vector3d center = middle.x() * right + middle.y() * up + middle.z() * toCamera;

  const double aspect =
      std::max(0.1, aspectRatio > 0.0 ? aspectRatio : renderer->GetTiledAspectRatio());
  const double tangentVertical = std::tan(camera->GetViewAngle() * M_PI / 360.0);
  const double tangentHorizontal = aspect * tangentVertical;
  // A point at depth d towards the camera is seen from distance D - d: it fits when its offset
  // from the view axis is within (D - d) * tangent / margin.
  double distance = 1.0;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d offset = p - center;
    const double depth = offset.dot(toCamera);
    const double x = std::abs(offset.dot(right));
    const double y = std::abs(offset.dot(up));
    // A little more room vertically, for the text overlays at the top and bottom of a view.
    distance = std::max(
        distance, depth + margin * std::max(x / tangentHorizontal, 1.1 * y / tangentVertical));
    distance = std::max(distance, depth + 100.0);  // keep the camera in front of every point
  }
  const Eigen::Vector3d eye = center + distance * toCamera;
  camera->SetFocalPoint(center.x(), center.y(), center.z());
  camera->SetPosition(eye.x(), eye.y(), eye.z());
  camera->SetViewUp(up.x(), up.y(), up.z());
  renderer->ResetCameraClippingRange();
}

constexpr double kMargin = 1.12;

}  // namespace

void applyCameraPreset(vtkRenderer* renderer, CameraPreset preset, UpAxis up,
                       const std::vector<Eigen::Vector3d>& points, double aspect) {
  const Eigen::Vector3d upward = upVector(up);
  const Eigen::Vector3d forward = forwardVector(up);
  const Eigen::Vector3d left = leftVector(up);
  Eigen::Vector3d toCamera = forward;
  Eigen::Vector3d viewUp = upward;
  switch (preset) {
    case CameraPreset::kFront:
      toCamera = forward;
      break;
    case CameraPreset::kSide:
      toCamera = left;
      break;
    case CameraPreset::kTop:
      toCamera = upward;
      viewUp = forward;
      break;
    case CameraPreset::kPerspective:
      toCamera = (forward + 0.8 * left + 0.45 * upward).normalized();
      break;
  }
  vtkCamera* camera = renderer->GetActiveCamera();
  camera->SetFocalPoint(0.0, 0.0, 0.0);
  camera->SetPosition(toCamera.x(), toCamera.y(), toCamera.z());
  camera->SetViewUp(viewUp.x(), viewUp.y(), viewUp.z());
  framePoints(renderer, points, kMargin, aspect);
}

void applyCameraPreset(vtkRenderer* renderer, CameraPreset preset, UpAxis up,
                       const Eigen::AlignedBox3d& bounds, double aspect) {
  applyCameraPreset(renderer, preset, up, cornersOf(bounds), aspect);
}

void fitCamera(vtkRenderer* renderer, const std::vector<Eigen::Vector3d>& points, double aspect) {
  framePoints(renderer, points, kMargin, aspect);
}

void fitCamera(vtkRenderer* renderer, const Eigen::AlignedBox3d& bounds, double aspect) {
  framePoints(renderer, cornersOf(bounds), kMargin, aspect);
}

}  // namespace skelfit::viz
